#!/usr/bin/python3
"""End-to-end benchmark of reward_server (issue 6, part 4), side by side in one run.

    /usr/bin/python3 bench/e2e.py [--build build] [--out results/bench] [--smoke]
        [--clients 1,2,4,8,16,32] [--batches 1,64,256,1024,4096] [--seconds 3] [--open-seconds 10]
        [--estimator evb] [--half-repeats 3]
        [--server-args '...'] [--server-prefix '...']

1. Fits the model (default: EVB rff on the bundled Hopper demonstrations) and starts one
   reward_server on a port of its own (host-only), sampling its resident memory (VmRSS) every
   0.1 s.
2. Closed loop: for every W clients x B rows, `reward_load --processes W --concurrency 2` (each
   process keeps 2 requests in flight) for --seconds: achieved rows/s and requests/s, latency
   percentiles split into server queue, compute and transport, retries, rejections, losses, and
   the server's peak memory during the point.
3. In process: the same batches scored by `reward_load --in-process` (what reward_score does) at
   1 and all threads: the transport's efficiency is server rows/s over in-process rows/s.
4. Latency against load: 64-row requests from 8 processes, open loop (`--rate`) at fractions of
   the closed-loop saturation rate measured in step 2, --open-seconds each (10: at half load the
   p99 is then the 870th slowest of 87,000 requests, where one stall of a few ms could move a
   3-second point's p99 by itself); the half-load point --half-repeats times (3), one after
   another, since its p99 moves between runs of the same binary.
5. Rollout throughput: `rollout_bench` (the bundled Hopper expert's policy, 4096 steps a round)
   with rewards from the server and scored locally.
Writes OUT/e2e.jsonl (one record per point, "kind" closed / inprocess / open / rollout / server),
atomically. bench/report.py turns it into bench/RESULTS.md tables and plots.
"""
import argparse
import json
import os
import random
import re
import shlex
import subprocess
import sys
import tempfile
import threading
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


class RssSampler:
    """Peak VmRSS (MB) of a process since the last reset, sampled every 0.1 s."""

    def __init__(self, pid):
        self.pid, self.peak, self.running = pid, 0.0, True
        self.lock = threading.Lock()
        self.thread = threading.Thread(target=self.run, daemon=True)
        self.thread.start()

    def sample(self):
        try:
            with open(f"/proc/{self.pid}/status") as f:
                return int(re.search(r"VmRSS:\s+(\d+)", f.read()).group(1)) / 1024.0
        except (OSError, AttributeError):
            return 0.0

    def run(self):
        while self.running:
            mb = self.sample()
            with self.lock:
                self.peak = max(self.peak, mb)
            time.sleep(0.1)

    def take_peak(self):
        with self.lock:
            peak, self.peak = self.peak, self.sample()
        return peak

    def stop(self):
        self.running = False
        self.thread.join()


def run_json(cmd, what):
    """Runs a tool that prints JSON lines; returns them (exit with its stderr when it fails)."""
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"bench/e2e: error: {what} failed (exit {p.returncode}): {p.stderr.strip() or p.stdout.strip()}")
    return [json.loads(line) for line in p.stdout.splitlines() if line.startswith("{")]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--out", default=os.path.join(ROOT, "results", "bench"))
    ap.add_argument("--clients", default="1,2,4,8,16,32")
    ap.add_argument("--batches", default="1,64,256,1024,4096")
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--open-seconds", type=float, default=10.0,
                    help="seconds of each latency-against-load point (step 4): its p99 rests on 1%% of "
                         "rate x seconds requests")
    ap.add_argument("--half-repeats", type=int, default=3,
                    help="runs of the half-load open-loop point, one after another (the report takes their median "
                         "and shows the spread)")
    ap.add_argument("--estimator", default="evb")
    ap.add_argument("--server-args", default="",
                    help="more reward_server flags, one string (a variant of the server: e.g. '--scoring-nice 10')")
    ap.add_argument("--server-prefix", default="",
                    help="a command the server runs under, one string (e.g. 'nice -n -10': its threads "
                         "ahead of the clients'; recorded)")
    ap.add_argument("--smoke", action="store_true", help="tiny sweep (ctest); the numbers mean nothing")
    a = ap.parse_args()
    if a.smoke:
        a.clients, a.batches, a.seconds, a.open_seconds = "1,2", "16,64", 0.3, 0.3
    clients = [int(x) for x in a.clients.split(",")]
    batches = [int(x) for x in a.batches.split(",")]
    if a.smoke:
        a.half_repeats = min(a.half_repeats, 2)
    if a.half_repeats < 1:
        sys.exit(f"bench/e2e: error: --half-repeats must be at least 1, got {a.half_repeats}")
    if any(w < 1 or w > 64 for w in clients) or any(b < 1 for b in batches):
        sys.exit("bench/e2e: error: --clients must be in [1, 64] and --batches positive")
    tool = lambda sub, name: os.path.join(a.build, "bin", name)  # noqa: E731  (every program is in bin/)
    for sub, name in [("tools", "reward_fit"), ("tools", "reward_load"), ("tools", "reward_status"),
                      ("server", "reward_server"), ("bench", "rollout_bench")]:
        if not os.access(tool(sub, name), os.X_OK):
            sys.exit(f"bench/e2e: error: {tool(sub, name)} is missing (build the project first)")
    data = os.path.join(ROOT, "data")
    obs, act = f"{data}/Hopper-v2.observations.npy", f"{data}/Hopper-v2.actions.npy"
    actor = os.path.join(ROOT, "results", "experts", "Hopper", "expert.actor")
    os.makedirs(a.out, exist_ok=True)
    records = []

    with tempfile.TemporaryDirectory() as work:
        model = os.path.join(work, "hopper.model")
        subprocess.run([tool("tools", "reward_fit"), "--estimator", a.estimator, "--obs", obs, "--act", act,
                        "--traj-len", "1000", "--out", model, "--quiet"], check=True, stdout=subprocess.DEVNULL)
        port = random.Random(os.getpid()).randrange(30000, 62000, 2)
        url = f"udpm://239.255.76.67:{port}?ttl=0&recv_buf_size=8388608"
        log = open(os.path.join(work, "server.log"), "w")
        server = subprocess.Popen(shlex.split(a.server_prefix)
                                  + [tool("server", "reward_server"), "--model", f"hopper={model}", "--lcm-url", url]
                                  + shlex.split(a.server_args),
                                  stdout=log, stderr=log)
        rss = None
        try:
            run_json([tool("tools", "reward_status"), "--lcm-url", url, "--timeout-ms", "10000", "--json"],
                     "reward_status (is the server up?)")
            rss = RssSampler(server.pid)
            def load(seconds):
                return [tool("tools", "reward_load"), "--model", "hopper", "--obs", obs, "--act", act, "--json",
                        "--lcm-url", url, "--seconds", str(seconds), "--self", tool("tools", "reward_load")]
            cores = os.cpu_count() or 1
            # 2. closed loop
            for b in batches:
                for w in clients:
                    print(f"== closed loop: {w} processes x 2 in flight, {b} rows", file=sys.stderr, flush=True)
                    rss.take_peak()
                    r = run_json(load(a.seconds) + ["--batch-rows", str(b), "--processes", str(w),
                                                    "--concurrency", "2"], f"reward_load W={w} B={b}")[0]
                    r.update(kind="closed", server_rss_peak_mb=rss.take_peak())
                    records.append(r)
                # 3. in process, 1 and all threads (one caller thread per core)
                for t in sorted({1, cores}):
                    print(f"== in process: {b} rows, {t} thread(s)", file=sys.stderr, flush=True)
                    r = run_json([tool("tools", "reward_load"), "--in-process", model, "--obs", obs, "--act", act,
                                  "--json", "--seconds", str(a.seconds), "--batch-rows", str(b),
                                  "--concurrency", str(t), "--threads", str(t)], f"in-process B={b}")[0]
                    r.update(kind="inprocess", threads=t)
                    records.append(r)
            # 4. latency against load: 64-row requests, 8 processes (or the largest W swept)
            w = 8 if 8 in clients else max(clients)
            b = 64 if 64 in batches else batches[0]
            sat = [r for r in records if r["kind"] == "closed" and r["processes"] == w and r["batch_rows"] == b]
            if sat:
                saturation = sat[0]["requests_per_s"]
                # the half-load point --half-repeats times (its p99 moves between runs of one binary)
                points = [(f, k) for f in [0.1, 0.25, 0.5, 0.75, 1.0, 1.25]
                          for k in range(a.half_repeats if f == 0.5 else 1)]
                for f, repeat in points:
                    rate = max(1.0, f * saturation)
                    again = f", repeat {repeat + 1} of {a.half_repeats}" if f == 0.5 and a.half_repeats > 1 else ""
                    print(f"== open loop: {w} processes, {b} rows, {rate:.0f} requests/s ({f:.2f} x saturation"
                          f"{again})", file=sys.stderr, flush=True)
                    rss.take_peak()
                    r = run_json(load(a.open_seconds) + ["--batch-rows", str(b), "--processes", str(w),
                                                         "--concurrency", "4", "--rate", f"{rate:.3f}"],
                                 f"open loop at {rate:.0f}/s")[0]
                    r.update(kind="open", load_fraction=f, repeat=repeat, saturation_requests_per_s=saturation,
                             server_rss_peak_mb=rss.take_peak())
                    records.append(r)
            # 5. rollout throughput
            print("== rollout throughput, server against local rewards", file=sys.stderr, flush=True)
            steps, rounds = ("256", "1") if a.smoke else ("4096", "10")
            cmd = [tool("bench", "rollout_bench"), "--model-file", model, "--model", "hopper", "--lcm-url", url,
                   "--steps", steps, "--rounds", rounds]
            if os.path.exists(actor):
                cmd += ["--actor", actor]
            for r in run_json(cmd, "rollout_bench"):
                r.update(kind="rollout", actor="expert" if os.path.exists(actor) else "fresh")
                records.append(r)
            status = run_json([tool("tools", "reward_status"), "--lcm-url", url, "--timeout-ms", "5000", "--json"],
                              "reward_status")
            if status:
                s = status[0]
                s["kind"] = "server"
                s["server_args"] = a.server_args
                s["server_prefix"] = a.server_prefix
                s["rss_peak_mb"] = max([r.get("server_rss_peak_mb", 0) for r in records] + [0])
                records.append(s)
        finally:
            if rss:
                rss.stop()
            server.terminate()
            server.wait(timeout=10)
            log.close()

    path = os.path.join(a.out, "e2e.jsonl")
    with open(path + ".tmp", "w") as f:
        for r in records:
            r["cores"] = os.cpu_count()
            f.write(json.dumps(r) + "\n")
    os.replace(path + ".tmp", path)
    print(f"bench/e2e: {len(records)} records in {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
