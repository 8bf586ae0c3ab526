#!/usr/bin/env python3
"""The Python package against the C++ code it wraps (issue 17, item 9):

- the reward client: one closed-loop caller (one request in flight) scoring Hopper rows through a
  reward_server, evb.RewardClient.score from Python against reward_load's C++ RewardClient
  (--processes 1 --concurrency 1), at 64 and 4096 rows per request: rows/s, the mean time of a
  call (rows / rows/s: the caller's whole cycle, its own work included) and median latency; the
  difference of the mean call times is what Python adds per request (the C++ client's latency
  samples start after it has encoded the request, Python's timing is the whole call);
- the environments: Hopper steps/s of evb.envs.make (one environment, one step per call) and of
  evb.envs.make_vec (n environments per call, C++ threads), with zero actions, against the same
  vector stepped in a C++ loop with no Python between steps (VecEnv._time_zero_action_steps).

    /usr/bin/python3 bench/python_bench.py [--build build] [--out results/bench] [--seconds 3]

Prints markdown tables and writes OUT/python.jsonl atomically (records "kind" python_client and
python_env, and one python_run with the time and load average); bench/report.py renders it in
bench/RESULTS.md. Needs reward_server, reward_load in BUILD/bin, BUILD/python, UDP multicast.
"""
import argparse
import json
import os
import pathlib
import random
import subprocess
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]


def request_windows(obs, act, rows, rng, count=16):
    """`count` (obs, act) pairs of `rows` rows: windows of the demonstrations (wrapping around) with
    seeded noise on the actions, C-contiguous, as a caller would send them."""
    windows = []
    for _ in range(count):
        start = int(rng.integers(0, len(obs) - rows)) if rows < len(obs) else 0
        o = np.resize(obs[start:], (rows, obs.shape[1]))
        a = np.resize(act[start:], (rows, act.shape[1])) + rng.normal(0, 0.1 * act.std(0), (rows, act.shape[1]))
        windows.append((np.ascontiguousarray(o), np.ascontiguousarray(a)))
    return windows


def python_client(evb, url, obs, act, rows, seconds, rng):
    """Closed loop: rows/s and mean latency (us) of client.score over `seconds` after a warm-up."""
    with evb.RewardClient(url, deadline_ms=10000) as client:
        windows = request_windows(obs, act, rows, rng)
        for o, a in windows:  # warm-up
            client.score("hopper", o, a)
        latencies = []
        begin = time.perf_counter()
        k = 0
        while time.perf_counter() - begin < seconds:
            o, a = windows[k % len(windows)]
            t0 = time.perf_counter()
            client.score("hopper", o, a)
            latencies.append(time.perf_counter() - t0)
            k += 1
        elapsed = time.perf_counter() - begin
    return k * rows / elapsed, 1e6 * float(np.mean(latencies)), 1e6 * float(np.median(latencies))


def cpp_client(build, url, rows, seconds):
    p = subprocess.run([str(build / "bin" / "reward_load"), "--model", "hopper", "--obs",
                        str(ROOT / "data/Hopper-v2.observations.npy"), "--act", str(ROOT / "data/Hopper-v2.actions.npy"),
                        "--batch-rows", str(rows), "--processes", "1", "--concurrency", "1", "--seconds", str(seconds),
                        "--lcm-url", url, "--json"], capture_output=True, text=True, timeout=120)
    if p.returncode != 0:
        sys.exit(f"reward_load failed: {p.stderr}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def env_rate(make_env, steps, n):
    env = make_env()
    env.reset(seed=0)
    vector = hasattr(env, "num_envs")
    zero = np.zeros((n, 3)) if vector else np.zeros(3)
    begin = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(zero)
        if not vector and (terminated or truncated):
            env.reset()
    return steps * n / (time.perf_counter() - begin)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--build", default=str(ROOT / "build"))
    p.add_argument("--out", default=str(ROOT / "results/bench"), help="directory of python.jsonl")
    p.add_argument("--seconds", type=float, default=3.0)
    p.add_argument("--env-steps", type=int, default=20000, help="environment steps per stepping measurement")
    args = p.parse_args()
    records = [{"kind": "python_run", "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                "loadavg_1min": os.getloadavg()[0], "seconds": args.seconds}]
    build = pathlib.Path(args.build)
    sys.path.insert(0, str(build / "python"))
    import evb

    obs = np.load(ROOT / "data/Hopper-v2.observations.npy")
    act = np.load(ROOT / "data/Hopper-v2.actions.npy")
    model_path = build / "python_bench_hopper.evbm"
    evb.fit("evb", obs, act, traj_len=1000, seed=0).save(str(model_path))
    port = random.Random(os.getpid()).randrange(30000, 62000, 4)
    url = f"udpm://239.255.76.67:{port}?ttl=0&recv_buf_size=4194304"
    server = subprocess.Popen([str(build / "bin" / "reward_server"), "--model", f"hopper={model_path}",
                               "--lcm-url", url], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        evb.status(url, timeout_ms=10000)
        rng = np.random.default_rng(0)
        print("| rows/request | C++ client rows/s | Python client rows/s | Python / C++ | C++ call us | Python call us "
              "| added us/request | C++ p50 latency us | Python p50 latency us |")
        print("|---|---|---|---|---|---|---|---|---|")
        for rows in (64, 4096):
            c = cpp_client(build, url, rows, args.seconds)
            c_rows, c_p50 = c["rows_per_s"], c["latency_p50_ms"] * 1e3
            py_rows, _, py_p50 = python_client(evb, url, obs, act, rows, args.seconds, rng)
            # like for like: a closed loop of one caller makes a call every rows / (rows/s) seconds,
            # all of its work included (checks, copy, encoding, waiting, the reply's arrays); the
            # C++ client's latency samples start after its encoding (RewardClient's first send),
            # Python's timing is the whole call, so their medians differ by the encoding too
            c_call, py_call = 1e6 * rows / c_rows, 1e6 * rows / py_rows
            print(f"| {rows} | {c_rows:.0f} | {py_rows:.0f} | {py_rows / c_rows:.1%} | {c_call:.0f} | {py_call:.0f} "
                  f"| {py_call - c_call:+.0f} | {c_p50:.0f} | {py_p50:.0f} |")
            records.append({"kind": "python_client", "rows": rows, "cpp_rows_per_s": c_rows,
                            "python_rows_per_s": py_rows, "cpp_p50_us": c_p50, "python_p50_us": py_p50,
                            "cpp_call_us": c_call, "python_call_us": py_call})
    finally:
        server.terminate()
        server.wait(timeout=10)
        model_path.unlink(missing_ok=True)

    print()
    print("| Hopper, zero actions | Python steps/s | the same stepped from C++ alone | Python / C++ |")
    print("|---|---|---|---|")
    steps = args.env_steps
    single = env_rate(lambda: evb.envs.make("Hopper"), steps, 1)
    for n in (1, 8):
        rate = env_rate(lambda: evb.envs.make_vec("Hopper", n), steps // n, n)
        vec = evb.envs.make_vec("Hopper", n)
        vec.reset(seed=0)
        cpp = (steps // n) * n / vec._env._time_zero_action_steps(steps // n)
        if n == 1:
            print(f"| evb.envs.make (one environment) | {single:.0f} | {cpp:.0f} | {single / cpp:.1%} |")
            records.append({"kind": "python_env", "what": "evb.envs.make", "n": 1, "python_steps_per_s": single,
                            "cpp_steps_per_s": cpp})
        print(f"| evb.envs.make_vec, n = {n} | {rate:.0f} | {cpp:.0f} | {rate / cpp:.1%} |")
        records.append({"kind": "python_env", "what": "evb.envs.make_vec", "n": n, "python_steps_per_s": rate,
                        "cpp_steps_per_s": cpp})
    os.makedirs(args.out, exist_ok=True)
    path = os.path.join(args.out, "python.jsonl")
    with open(path + ".tmp", "w") as f:
        for r in records:
            f.write(json.dumps(r) + "\n")
    os.replace(path + ".tmp", path)
    print(f"python_bench: wrote {path}")


if __name__ == "__main__":
    main()
