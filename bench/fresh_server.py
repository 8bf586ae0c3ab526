#!/usr/bin/env python3
"""One Python caller on a fresh reward_server: what the first client of a server sees.

    /usr/bin/python3 bench/fresh_server.py [--build build] [--rows 4096] [--seconds 3] [--server-bin PATH]

Fits EVB rff on the bundled Hopper demonstrations (reward_fit), starts one reward_server (a port of its own,
host-only, its Prometheus endpoint on a free port) and, before any other client has used it,
scores `--rows`-row requests from Python (`evb.RewardClient.score`, one request in flight; 16
windows of the demonstrations with noisy actions, made as python_bench.py makes them) for
`--seconds` after a warm-up call of each. Prints the median call time, the Python process's CPU per
call (user + system, getrusage) and the server's Score calls per request (evb_batches_total over
evb_requests_total from /metrics): how the server cut the requests (docs/server.md "Bounded
batches, sliced requests") and what a call costs its caller (docs/protocol.md "Client memory").
`--server-bin` runs another reward_server build against the same client.
"""
import argparse
import os
import pathlib
import random
import re
import resource
import subprocess
import sys
import time
import urllib.request

import numpy as np

import python_bench  # (this directory: request_windows)

ROOT = pathlib.Path(__file__).resolve().parents[1]


def metric(text, name):
    m = re.search(rf"^{name} ([0-9.e+]+)$", text, re.M)
    return float(m.group(1)) if m else float("nan")


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--build", default=str(ROOT / "build"))
    p.add_argument("--rows", type=int, default=4096)
    p.add_argument("--seconds", type=float, default=3.0)
    p.add_argument("--server-bin", default=None, help="the reward_server to run (default: BUILD/bin/reward_server)")
    a = p.parse_args()
    build = pathlib.Path(a.build)
    sys.path.insert(0, str(build / "python"))
    import evb

    obs = np.load(ROOT / "data/Hopper-v2.observations.npy")
    act = np.load(ROOT / "data/Hopper-v2.actions.npy")
    # fitted by reward_fit, not evb.fit: a fit in this process would leave its heap as a scoring-only
    # caller's is not (glibc's thresholds raised by the fit's large blocks; docs/protocol.md
    # "Client memory")
    model_path = build / f"fresh_server_{os.getpid()}.evbm"
    subprocess.run([str(build / "bin" / "reward_fit"), "--estimator", "evb", "--obs", str(ROOT / "data/Hopper-v2.observations.npy"),
                    "--act", str(ROOT / "data/Hopper-v2.actions.npy"), "--traj-len", "1000", "--out", str(model_path),
                    "--quiet"], check=True, stdout=subprocess.DEVNULL)
    port = random.Random(os.getpid()).randrange(30000, 62000, 4)
    url = f"udpm://239.255.76.67:{port}?ttl=0&recv_buf_size=4194304"
    log_path = build / f"fresh_server_{os.getpid()}.log"
    log = open(log_path, "w")
    server = subprocess.Popen([a.server_bin or str(build / "bin" / "reward_server"), "--model",
                               f"hopper={model_path}", "--lcm-url", url, "--metrics-port", "0"], stdout=log, stderr=log)
    try:
        evb.status(url, timeout_ms=10000)
        metrics_port = None
        for _ in range(200):
            found = re.search(r"event=metrics url=http://127\.0\.0\.1:(\d+)", log_path.read_text())
            if found:
                metrics_port = int(found.group(1))
                break
            time.sleep(0.05)
        if metrics_port is None:
            sys.exit("fresh_server: the server printed no metrics URL")
        # the callers' rows as python_bench.py makes them (a caller that has made and dropped large
        # arrays, as programs do)
        windows = python_bench.request_windows(obs, act, a.rows, np.random.default_rng(0))
        with evb.RewardClient(url, deadline_ms=10000) as client:
            for o, x in windows:
                client.score("hopper", o, x)
            before = resource.getrusage(resource.RUSAGE_SELF)
            calls = []
            begin = time.perf_counter()
            while time.perf_counter() - begin < a.seconds:
                o, x = windows[len(calls) % len(windows)]
                t0 = time.perf_counter()
                client.score("hopper", o, x)
                calls.append(time.perf_counter() - t0)
            after = resource.getrusage(resource.RUSAGE_SELF)
        text = urllib.request.urlopen(f"http://127.0.0.1:{metrics_port}/metrics", timeout=10).read().decode()
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        batches, requests = metric(text, "evb_batches_total"), metric(text, "evb_requests_total")
        print(f"fresh_server: {a.rows} rows, {len(calls)} calls: median call {1e6 * np.median(calls):.0f} us, "
              f"Python CPU {1e6 * cpu / len(calls):.0f} us a call, "
              f"{batches / requests:.2f} Score calls a request ({batches:.0f} / {requests:.0f})")
    finally:
        server.terminate()
        server.wait(timeout=10)
        log.close()
        model_path.unlink(missing_ok=True)
        log_path.unlink(missing_ok=True)


if __name__ == "__main__":
    main()
