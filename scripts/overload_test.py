#!/usr/bin/python3
"""Three times the saturating load for 30 s (docs/reliability.md, issue 7).

    /usr/bin/python3 scripts/overload_test.py [--build build] [--seconds 30] [--doc docs/reliability.md]

The server runs with an admission bound of 64 requests (--max-in-flight 64, below its default of
256 so that 6 clients of 32 overload it while each stays under the per-client bound of 64); it is
saturated when that bound is full: 64 requests outstanding. The test offers three times that, 192 outstanding 1024-row
requests from 6 reward_load processes (32 each), for --seconds, and measures:
  - before: rows/s and latency at 4 outstanding requests (the machine's 2 cores are busy);
  - during: the server's resident memory (VmRSS, sampled every 0.25 s), replies answered OK and
    their latency, REJECTED_OVERLOADED answers, client failures (deadline passed);
  - after: the same as before, started the moment the overload stops (recovery).
Writes the table between <!-- overload:begin --> and <!-- overload:end --> in --doc.
"""
import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import threading
import time

from doc_blocks import update_doc_block

PORT = 47200
ADMITTED = 64  # the server's --max-in-flight for this test


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--build", default="build")
    p.add_argument("--data", default="data")
    p.add_argument("--seconds", type=float, default=30.0)
    p.add_argument("--doc", default="docs/reliability.md")
    a = p.parse_args()
    tool = lambda *parts: os.path.join(a.build, "bin", parts[-1])  # noqa: E731  (every program is in bin/)
    url = f"udpm://239.255.76.67:{PORT}?ttl=0&recv_buf_size=4194304"
    obs = os.path.join(a.data, "Hopper-v2.observations.npy")
    act = os.path.join(a.data, "Hopper-v2.actions.npy")
    with tempfile.TemporaryDirectory() as tmp:
        model = os.path.join(tmp, "hopper.model")
        subprocess.run([tool("tools", "reward_fit"), "--estimator", "evb", "--obs", obs, "--act", act, "--traj-len",
                        "1000", "--out", model, "--quiet"], check=True, capture_output=True)
        log = open(os.path.join(tmp, "server.log"), "w")
        server = subprocess.Popen([tool("server", "reward_server"), "--model", "h=" + model, "--lcm-url", url,
                                   "--max-in-flight", str(ADMITTED)],
                                  stdout=log, stderr=log)
        time.sleep(0.7)

        def load(concurrency, seconds, processes=1):
            procs = [subprocess.Popen([tool("tools", "reward_load"), "--model", "h", "--obs", obs, "--act", act,
                                       "--batch-rows", "1024", "--concurrency", str(concurrency), "--max-in-flight",
                                       str(concurrency), "--seconds", str(seconds), "--warmup-ms", "0",
                                       "--lcm-url", url, "--json", "--seed", str(k + 1)],
                                      stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
                     for k in range(processes)]
            return [json.loads(pr.communicate()[0]) for pr in procs]

        def rss_kb():
            with open(f"/proc/{server.pid}/status") as f:
                return int(re.search(r"VmRSS:\s+(\d+)", f.read()).group(1))

        print("overload_test: before", flush=True)
        before = load(4, 5)[0]
        rss_before = rss_kb()
        samples, stop = [], threading.Event()

        statuses = []

        def sample():
            last_status = time.time()
            while not stop.is_set():
                samples.append(rss_kb())
                if time.time() - last_status > 3:  # the server's own latency of admitted requests
                    last_status = time.time()
                    out = subprocess.run([tool("tools", "reward_status"), "--lcm-url", url, "--json"],
                                         capture_output=True, text=True).stdout
                    if out.strip():
                        statuses.append(json.loads(out))
                time.sleep(0.25)

        print(f"overload_test: 3x the admission bound for {a.seconds:.0f} s", flush=True)
        sampler = threading.Thread(target=sample)
        sampler.start()
        during = load(32, a.seconds, processes=6)
        stop.set()
        sampler.join()
        print("overload_test: after", flush=True)
        after = load(4, 5)[0]
        status = subprocess.run([tool("tools", "reward_status"), "--lcm-url", url, "--json"], capture_output=True,
                                text=True).stdout
        server.terminate()
        server.wait(timeout=20)
    st = json.loads(status) if status.strip() else {}
    ok = sum(d["requests"] for d in during)
    overloaded = sum(d["overloaded"] for d in during)
    failures = sum(d["failures"] for d in during)
    p99 = max(d["latency_p99_ms"] for d in during)
    p50 = sorted(d["latency_p50_ms"] for d in during)[len(during) // 2]
    server_p99 = max(x["latency_p99_us"] for x in statuses) / 1000 if statuses else float("nan")
    server_max = max(x["latency_max_us"] for x in statuses) / 1000 if statuses else float("nan")
    rows = [
        "| phase | outstanding requests (1024 rows) | rows/s answered OK | client latency of OK replies p50 / p99 "
        "(ms, retries after overload answers included) | REJECTED_OVERLOADED answers | client failures (deadline) "
        "| server RSS (MB) |",
        "|---|---|---|---|---|---|---|",
        f"| before | 4 | {before['rows_per_s']:.3g} | {before['latency_p50_ms']:.1f} / {before['latency_p99_ms']:.1f} "
        f"| {before['overloaded']} | {before['failures']} | {rss_before / 1024:.1f} |",
        f"| overload, {a.seconds:.0f} s | 192 (6 x 32; the admission bound is {ADMITTED}) | "
        f"{sum(d['rows_per_s'] for d in during):.3g} | {p50:.1f} (median of 6) / {p99:.1f} (worst of 6) | "
        f"{overloaded} | {failures} | max {max(samples) / 1024:.1f} over {len(samples)} samples |",
        f"| after (at once) | 4 | {after['rows_per_s']:.3g} | {after['latency_p50_ms']:.1f} / "
        f"{after['latency_p99_ms']:.1f} | {after['overloaded']} | {after['failures']} | {rss_kb_str(samples)} |",
    ]
    table = "\n".join(rows) + (
        f"\n\nThe server's own latency of admitted requests (receipt to reply, its status every ~3 s during the "
        f"overload, {len(statuses)} samples): p99 at most {server_p99:.0f} ms, max {server_max:.0f} ms. Server "
        f"counters at the end: {st.get('requests', '?')} requests, {st.get('replies_ok', '?')} answered OK, "
        f"{st.get('rejected_overloaded', '?')} rejected as overloaded; the overload clients counted {ok} OK replies.")
    print(table)
    update_doc_block(a.doc, "overload", table)
    print(f"overload_test: wrote the table to {a.doc}")
    return 0


def rss_kb_str(samples):
    return f"{samples[-1] / 1024:.1f} (last overload sample)" if samples else "-"


if __name__ == "__main__":
    sys.exit(main())
