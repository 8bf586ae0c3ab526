#!/usr/bin/python3
"""Mixed tenants on one reward_server: is every client's service predictable beside the others?

    /usr/bin/python3 bench/tenants.py [--build build] [--out results/bench] [--seconds 5] [--smoke]

One reward_server (EVB rff on the bundled Hopper demonstrations, a port of its own, host-only),
driven by reward_load processes, each its own client id (so its own queue and share):

1. greedy and polite alone: a greedy bulk client keeping 32 requests of 4096 rows in flight,
   and a polite one sending one 64-row request at a time.
   Then one client of one 1-row request at a time, alone (issue 16's idle-server p99 < 0.5 ms).
2. greedy + polite at once: each client's p50/p99 latency and rows/s; the targets are the polite
   client's p99 <= 10 ms and the greedy client's rows/s >= 80% of alone.
3. eight clients of batch sizes 1, 4, 16, 64, 256, 1024, 2048, 4096 rows (16384 / batch requests
   in flight, between 4 and 32), first each alone (its demand), then all at once. Jain's fairness index is taken over
   x_i = achieved_i / fair_i, fair_i the max-min fair share of the mixed run's total rows/s given
   the demands (a client that wants less than an equal share is owed only its demand), so 1.0
   means every client got its fair share whatever its batch size; the target is >= 0.95.

Every run also reports lost requests and retries (0 lost is a target in every scenario), each
client's CPU seconds (user + system, from wait4) and the server's per scenario (from /proc), in
all and by thread name (server_threads_cpu_s).
--client-args adds reward_load flags to every client (e.g. '--reply-port 0': every client on the
shared reply URL, against the default of a reply port each; recorded), --client-nice N runs every
client under `nice -n N` (-10 as root: the clients get the CPU before the server, as if they had
cores of their own; recorded), --tag names the output
(tenants-TAG.jsonl). Writes OUT/tenants.jsonl atomically (one record per client and scenario, "kind" tenant, and one
"kind" tenants_summary per scenario); bench/report.py renders it in bench/RESULTS.md.
"""
import argparse
import json
import os
import random
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MIXED_BATCHES = [1, 4, 16, 64, 256, 1024, 2048, 4096]


def max_min_fair(total, demands):
    """Water-filling: the max-min fair allocation of `total` to clients with these demands."""
    fair = [0.0] * len(demands)
    left, open_ = total, set(range(len(demands)))
    while open_ and left > 1e-9:
        share = left / len(open_)
        done = {i for i in open_ if demands[i] - fair[i] <= share}
        if not done:
            for i in open_:
                fair[i] += share
            break
        for i in done:
            left -= demands[i] - fair[i]
            fair[i] = demands[i]
        open_ -= done
    return fair


def jain(xs):
    s, sq = sum(xs), sum(x * x for x in xs)
    return s * s / (len(xs) * sq) if sq > 0 else 0.0


class Bench:
    def __init__(self, a):
        self.a = a
        self.bin = lambda name: os.path.join(a.build, "bin", name)  # noqa: E731
        for name in ("reward_fit", "reward_load", "reward_status", "reward_server"):
            if not os.access(self.bin(name), os.X_OK):
                sys.exit(f"bench/tenants: error: {self.bin(name)} is missing (build the project first)")
        data = os.path.join(ROOT, "data")
        self.obs, self.act = f"{data}/Hopper-v2.observations.npy", f"{data}/Hopper-v2.actions.npy"

    def load_cmd(self, url, label, rows, concurrency, seconds, seed):
        nice = ["nice", "-n", str(self.a.client_nice)] if self.a.client_nice else []
        return nice + [self.bin("reward_load"), "--model", "hopper", "--obs", self.obs, "--act", self.act, "--json",
                "--lcm-url", url, "--seconds", str(seconds), "--batch-rows", str(rows),
                "--concurrency", str(concurrency), "--label", label, "--seed", str(seed),
                "--client-id", f"{label}-{os.getpid()}"] + self.a.client_args.split()

    def run_clients(self, url, clients, seconds):
        """Starts every (label, rows, concurrency) client at once; returns their reports."""
        procs = []
        for k, (label, rows, conc) in enumerate(clients):
            procs.append((label, subprocess.Popen(self.load_cmd(url, label, rows, conc, seconds, 100 + k),
                                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)))
        out = []
        for label, p in procs:
            # the output is a line or two: read it whole, then reap the process with its rusage
            stdout, stderr = p.stdout.read(), p.stderr.read()
            _, status, usage = os.wait4(p.pid, 0)
            p.returncode = os.waitstatus_to_exitcode(status)
            if p.returncode != 0:
                sys.exit(f"bench/tenants: error: client {label} failed (exit {p.returncode}): {stderr.strip()}")
            report = json.loads([l for l in stdout.splitlines() if l.startswith("{")][-1])
            report["cpu_s"] = usage.ru_utime + usage.ru_stime
            out.append(report)
        return out

    def main(self):
        a = self.a
        seconds = a.seconds
        records = []
        with tempfile.TemporaryDirectory() as work:
            model = os.path.join(work, "hopper.model")
            subprocess.run([self.bin("reward_fit"), "--estimator", "evb", "--obs", self.obs, "--act", self.act,
                            "--traj-len", "1000", "--out", model, "--quiet"], check=True, stdout=subprocess.DEVNULL)
            port = random.Random(os.getpid() * 7).randrange(30000, 62000, 4)
            url = f"udpm://239.255.76.67:{port}?ttl=0&recv_buf_size=8388608"
            log = open(os.path.join(work, "server.log"), "w")
            server = subprocess.Popen([self.bin("reward_server"), "--model", f"hopper={model}", "--lcm-url", url]
                                      + a.server_args.split(), stdout=log, stderr=log)
            try:
                subprocess.run([self.bin("reward_status"), "--lcm-url", url, "--timeout-ms", "10000", "--json"],
                               check=True, stdout=subprocess.DEVNULL)
                greedy = ("greedy", 4096, 2 if a.smoke else 32)
                polite = ("polite", 64, 1)

                def server_cpu_s():
                    with open(f"/proc/{server.pid}/stat") as f:
                        fields = f.read().rsplit(")", 1)[1].split()
                    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")  # utime, stime

                def server_threads_cpu_s():
                    """CPU seconds by thread name (the server names its threads: docs/server.md
                    "Threads and priorities"; LCM's own keep the process's name)."""
                    by_name = {}
                    task_dir = f"/proc/{server.pid}/task"
                    for tid in os.listdir(task_dir):
                        try:
                            with open(f"{task_dir}/{tid}/stat") as f:
                                text = f.read()
                        except OSError:  # the thread ended between the listing and the read
                            continue
                        name = text[text.index("(") + 1:text.rindex(")")]
                        fields = text.rsplit(")", 1)[1].split()
                        by_name[name] = by_name.get(name, 0.0) + (int(fields[11]) + int(fields[12])) / os.sysconf(
                            "SC_CLK_TCK")
                    return by_name

                def scenario(name, clients):
                    print(f"== {name}: " + ", ".join(f"{l} {r} rows x {c}" for l, r, c in clients),
                          file=sys.stderr, flush=True)
                    before, threads_before = server_cpu_s(), server_threads_cpu_s()
                    reports = self.run_clients(url, clients, seconds)
                    used = server_cpu_s() - before
                    # threads that ended in between are not counted; TBB's workers do not end
                    threads = {k: round(v - threads_before.get(k, 0.0), 3) for k, v in server_threads_cpu_s().items()}
                    for r in reports:
                        r.update(kind="tenant", scenario=name, server_cpu_s=used, server_threads_cpu_s=threads,
                                 client_args=a.client_args, client_nice=a.client_nice)
                        records.append(r)
                    time.sleep(0.5)  # let the server drain before the next scenario
                    return {r["label"]: r for r in reports}

                alone_g = scenario("greedy alone", [greedy])["greedy"]
                alone_p = scenario("polite alone", [polite])["polite"]
                # one 1-row request at a time through the idle server: the small-request path's floor
                one = scenario("one row alone", [("one-row", 1, 1)])["one-row"]
                records.append(dict(kind="tenants_summary", scenario="one row alone",
                                    p50_ms=one["latency_p50_ms"], p99_ms=one["latency_p99_ms"], lost=one["lost"]))
                both = scenario("greedy + polite", [greedy, polite])
                records.append(dict(kind="tenants_summary", scenario="greedy + polite", server_args=a.server_args,
                                    polite_p99_ms=both["polite"]["latency_p99_ms"],
                                    polite_p99_alone_ms=alone_p["latency_p99_ms"],
                                    greedy_fraction_of_alone=both["greedy"]["rows_per_s"] / max(alone_g["rows_per_s"], 1e-9),
                                    lost=sum(r["lost"] for r in both.values())))

                batches = [1, 64, 4096] if a.smoke else MIXED_BATCHES
                # in flight: enough rows to keep a client busy where its batch size allows (up to 32)
                mixed = [(f"b{b}", b, min(32, max(4, 16384 // b))) for b in batches]
                demand = {}
                for c in mixed:
                    demand[c[0]] = scenario(f"{c[0]} alone", [c])[c[0]]["rows_per_s"]
                together = scenario("eight mixed", mixed)
                labels = [c[0] for c in mixed]
                total = sum(together[l]["rows_per_s"] for l in labels)
                fair = max_min_fair(total, [demand[l] for l in labels])
                xs = [together[l]["rows_per_s"] / f if f > 0 else 0.0 for l, f in zip(labels, fair)]
                for l, f, x in zip(labels, fair, xs):
                    together[l].update(demand_rows_per_s=demand[l], fair_rows_per_s=f, fair_fraction=x)
                records.append(dict(kind="tenants_summary", scenario="eight mixed", server_args=a.server_args,
                                    client_args=a.client_args, client_nice=a.client_nice, jain=jain(xs),
                                    jain_raw_rows=jain([together[l]["rows_per_s"] for l in labels]),
                                    total_rows_per_s=total, lost=sum(together[l]["lost"] for l in labels),
                                    clients_cpu_s=sum(together[l]["cpu_s"] for l in labels),
                                    server_cpu_s=together[labels[0]]["server_cpu_s"],
                                    server_threads_cpu_s=together[labels[0]]["server_threads_cpu_s"]))
                status = subprocess.run([self.bin("reward_status"), "--lcm-url", url, "--timeout-ms", "5000",
                                         "--json"], capture_output=True, text=True)
                if status.returncode == 0 and status.stdout.strip():
                    s = json.loads(status.stdout.splitlines()[-1])
                    s["kind"] = "tenants_server"
                    records.append(s)
            finally:
                server.terminate()
                server.wait(timeout=10)
                log.close()

        os.makedirs(a.out, exist_ok=True)
        path = os.path.join(a.out, f"tenants-{a.tag}.jsonl" if a.tag else "tenants.jsonl")
        with open(path + ".tmp", "w") as f:
            for r in records:
                r["cores"] = os.cpu_count()
                f.write(json.dumps(r) + "\n")
        os.replace(path + ".tmp", path)
        for r in records:
            if r["kind"] == "tenants_summary":
                print("bench/tenants: " + json.dumps(r), file=sys.stderr)
        print(f"bench/tenants: {len(records)} records in {path}")
        return 0


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--out", default=os.path.join(ROOT, "results", "bench"))
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--smoke", action="store_true", help="short runs, fewer clients (ctest); the numbers mean nothing")
    ap.add_argument("--server-args", default="", help="more reward_server flags, e.g. '--quantum-rows 64' (recorded)")
    ap.add_argument("--client-args", default="", help="more reward_load flags for every client, e.g. '--reply-port 0'")
    ap.add_argument("--client-nice", type=int, default=0,
                    help="run every client under nice -n N (negative, as root: the clients before the server, "
                         "as if they had cores of their own; recorded)")
    ap.add_argument("--tag", default="", help="write OUT/tenants-TAG.jsonl instead of OUT/tenants.jsonl")
    a = ap.parse_args()
    if a.smoke:
        a.seconds = 0.5
    return Bench(a).main()


if __name__ == "__main__":
    sys.exit(main())
