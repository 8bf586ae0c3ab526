#!/usr/bin/python3
"""Runs a grid of imitation-learning runs (environments x methods x seeds) with `imitate`.

Unattended and restartable: a cell whose directory holds final.json is skipped, an unfinished
cell is resumed by imitate from its checkpoint, a cell that fails with a collection error (exit 3)
is retried, one with bad options (exit 2) is reported and left. A config's optional
"method_envs" ({"method": ["Walker2d"]}) limits a method to some of the environments, and
"method_seeds" ({"method": [1, 2, 3]}) to some of the seeds. After
every cell the grid's summary CSV is rewritten (atomically) from the finished cells' final.json
files, one row per run.

    /usr/bin/python3 scripts/imitation_grid.py experiments/imitation/grid.json [--parallel K]
        [--envs Hopper,Walker2d] [--methods red,evb-linear] [--seeds 1,2] [--dry-run]

Progress goes to stdout: a line per cell started and finished (with its returns and wall time),
a line per running cell every --progress-seconds (steps done of the budget, steps/s), and an ETA.
"""
import argparse
import csv
import json
import math
import os
import signal
import subprocess
import sys
import time

SUMMARY_COLUMNS = ["env", "method", "learner", "seed", "env_steps", "final_return", "eval_return",
                   "expert_return", "wall_seconds"]
EXTRA_COLUMNS = ["eval_return_std", "tau", "fit_seconds", "train_seconds", "steps_per_second",
                 "bc_epochs", "iterations"]
RETRIES = 2  # collection failures (exit 3) resumed again per cell
# the experiments run from a build tree of their own, so rebuilding build/ during a grid never
# swaps binaries (or wire types) under running cells; AVX2 (EVB_AVX512=OFF), the arithmetic every
# committed cell of the grids ran with, so that cells of one grid stay comparable
BUILD_EXP = ("cmake -S . -B build-exp -DCMAKE_BUILD_TYPE=Release -DEVB_BUILD_TESTS=OFF -DEVB_BUILD_BENCH=OFF "
             "-DEVB_AVX512=OFF && "
             "make -C build-exp -j2 imitate reward_server rollout_worker")


def load_config(path):
    with open(path) as f:
        config = json.load(f)
    for key in ("out", "summary", "envs", "seeds", "learner", "env_steps", "workers", "methods"):
        if key not in config:
            sys.exit(f"imitation_grid: error: {path} has no '{key}'")
    for name in config["methods"]:
        if "/" in name or "," in name or not name:
            sys.exit(f"imitation_grid: error: method name '{name}' must be a plain label")
    for name, envs in config.get("method_envs", {}).items():
        if name not in config["methods"]:
            sys.exit(f"imitation_grid: error: {path}: method_envs names '{name}', which is not a method")
        unknown = [e for e in envs if e not in config["envs"]]
        if not isinstance(envs, list) or not envs or unknown:
            sys.exit(f"imitation_grid: error: {path}: method_envs['{name}'] must be a non-empty list of the "
                     f"config's environments {config['envs']}" + (f" (not: {unknown})" if unknown else ""))
    for name, seeds in config.get("method_seeds", {}).items():
        if name not in config["methods"]:
            sys.exit(f"imitation_grid: error: {path}: method_seeds names '{name}', which is not a method")
        unknown = [x for x in seeds if x not in config["seeds"]] if isinstance(seeds, list) else []
        if not isinstance(seeds, list) or not seeds or unknown:
            sys.exit(f"imitation_grid: error: {path}: method_seeds['{name}'] must be a non-empty list of the "
                     f"config's seeds {config['seeds']}" + (f" (not: {unknown})" if unknown else ""))
    return config


def cells(config, envs, methods, seeds):
    # seed-major: after the first pass every (env, method) has one seed; a method listed in
    # method_envs runs only on those environments, one in method_seeds only with those seeds
    only = config.get("method_envs", {})
    only_seeds = config.get("method_seeds", {})
    for seed in seeds:
        for env in envs:
            for method in methods:
                if (method not in only or env in only[method]) and (method not in only_seeds or seed in only_seeds[method]):
                    yield env, method, seed


def cell_dir(config, env, method, seed):
    return os.path.join(config["out"], env, method, f"seed{seed}")


def imitate_args(config, imitate, env, method, seed):
    own = config["methods"][method]
    args = [imitate, "--env", env, "--method", method, "--seed", str(seed), "--algo", config["learner"],
            "--workers", str(config["workers"]), "--out", cell_dir(config, env, method, seed)]
    if "--env-steps" not in own:  # a method may set its own budget (e.g. 0: behaviour cloning alone)
        args += ["--env-steps", str(config["env_steps"])]
    args += config.get("common_args", [])
    args += config.get("env_args", {}).get(env, [])
    args += own
    return args


def read_final(directory):
    path = os.path.join(directory, "final.json")
    if not os.path.exists(path):
        return None
    with open(path) as f:
        return json.load(f)


def start_message(directory):
    """What starting a cell will do: resume from its checkpoint, or start (over)."""
    was = progress_of(directory)
    if was and os.path.exists(os.path.join(directory, "checkpoint")):
        return f"resuming at {was[0]} steps"
    if was:
        # progress.csv is committed, the checkpoint is not: a fresh checkout starts the cell again
        return f"starting over (progress.csv reached {was[0]} steps, but there is no checkpoint)"
    return "starting"


def progress_of(directory):
    """(steps, steps/s of the last rows) from a running cell's progress.csv, or None."""
    path = os.path.join(directory, "progress.csv")
    try:
        with open(path) as f:
            rows = [line.rstrip("\n").split(",") for line in f if line.endswith("\n")]
    except OSError:
        return None
    if len(rows) < 2:
        return None
    header = rows[0]
    steps_col, sps_col = header.index("total_steps"), header.index("steps_per_second")
    last = rows[-10:] if len(rows) > 10 else rows[1:]
    rate = sum(float(r[sps_col]) for r in last) / len(last)
    return int(rows[-1][steps_col]), rate


def fmt(v):
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "nan"
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def write_summary(config, all_cells):
    rows = []
    for env, method, seed in all_cells:
        final = read_final(cell_dir(config, env, method, seed))
        if final is None:
            continue
        row = {"env": env, "method": method, "learner": final.get("learner"), "seed": seed,
               "env_steps": final.get("env_steps"), "final_return": final.get("final_return"),
               "eval_return": final.get("eval_return"), "expert_return": final.get("expert_return"),
               "wall_seconds": final.get("wall_seconds")}
        for key in EXTRA_COLUMNS:
            row[key] = final.get(key)
        rows.append(row)
    path = config["summary"]
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    tmp = f"{path}.{os.getpid()}.tmp"  # two runners of one grid (different --methods) never share it
    with open(tmp, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(SUMMARY_COLUMNS + EXTRA_COLUMNS)
        for row in rows:
            w.writerow([fmt(row[c]) for c in SUMMARY_COLUMNS + EXTRA_COLUMNS])
    os.replace(tmp, path)
    return len(rows)


class Running:
    def __init__(self, cell, args, directory):
        self.cell, self.args, self.directory = cell, args, directory
        self.attempts = 0
        self.start = time.time()
        self.proc = None
        self.launch()

    def launch(self):
        os.makedirs(self.directory, exist_ok=True)
        log = open(os.path.join(self.directory, "imitate.log"), "a")
        log.write(f"\n== {time.strftime('%Y-%m-%d %H:%M:%S')} attempt {self.attempts + 1}: {' '.join(self.args)}\n")
        log.flush()
        # own process group: a stop of the grid stops imitate and its server and workers
        self.proc = subprocess.Popen(self.args, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        log.close()
        self.attempts += 1

    def stop(self):
        if self.proc and self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("config")
    p.add_argument("--imitate", default="build-exp/bin/imitate",
                   help="the imitate program (default: the experiments' own build, " + BUILD_EXP + ")")
    p.add_argument("--parallel", type=int, default=1, help="cells run at once (default 1)")
    p.add_argument("--envs", default="", help="comma-separated subset of the config's environments")
    p.add_argument("--methods", default="", help="comma-separated subset of the config's methods")
    p.add_argument("--seeds", default="", help="comma-separated subset of the config's seeds")
    p.add_argument("--progress-seconds", type=float, default=60.0)
    p.add_argument("--dry-run", action="store_true", help="print the imitate commands, run nothing")
    a = p.parse_args()
    config = load_config(a.config)

    def subset(flag, full, kind, conv=str):
        if not flag:
            return list(full)
        chosen = [conv(x) for x in flag.split(",")]
        unknown = [x for x in chosen if x not in full]
        if unknown:
            sys.exit(f"imitation_grid: error: {kind} {unknown} not in {a.config} ({list(full)})")
        return chosen

    envs = subset(a.envs, config["envs"], "environments")
    methods = subset(a.methods, config["methods"].keys(), "methods")
    seeds = subset(a.seeds, config["seeds"], "seeds", int)
    todo = list(cells(config, envs, methods, seeds))
    everything = list(cells(config, config["envs"], config["methods"].keys(), config["seeds"]))
    if a.dry_run:
        for env, method, seed in todo:
            state = "done" if read_final(cell_dir(config, env, method, seed)) else "to run"
            print(f"[{state}] " + " ".join(imitate_args(config, a.imitate, env, method, seed)))
        return 0
    if not os.access(a.imitate, os.X_OK):
        sys.exit(f"imitation_grid: error: {a.imitate} is not an executable; build it with\n    {BUILD_EXP}\n"
                 "or pass --imitate")
    if a.parallel < 1:
        sys.exit("imitation_grid: error: --parallel must be >= 1")

    pending = [c for c in todo if read_final(cell_dir(config, *c)) is None]
    print(f"imitation_grid: {len(todo)} cells, {len(todo) - len(pending)} finished, {len(pending)} to run "
          f"({a.parallel} at a time); summary {config['summary']}", flush=True)
    running, failed, durations = [], [], []
    stopping = False

    def on_signal(signum, _frame):
        nonlocal stopping
        stopping = True
        print(f"imitation_grid: signal {signum}: stopping the running cells (they resume next time)", flush=True)
        for r in running:
            r.stop()
        sys.exit(130)

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    write_summary(config, everything)
    last_report = time.time()
    done_count = len(todo) - len(pending)
    while (pending or running) and not stopping:
        while pending and len(running) < a.parallel:
            env, method, seed = pending.pop(0)
            d = cell_dir(config, env, method, seed)
            print(f"[{done_count + len(running) + 1}/{len(todo)}] {env} {method} seed {seed}: "
                  + start_message(d), flush=True)
            running.append(Running((env, method, seed), imitate_args(config, a.imitate, env, method, seed), d))
        time.sleep(1.0)
        for r in list(running):
            code = r.proc.poll()
            if code is None:
                continue
            env, method, seed = r.cell
            if code == 3 and r.attempts <= RETRIES:
                print(f"    {env} {method} seed {seed}: collection failed (exit 3), resuming (attempt "
                      f"{r.attempts + 1}); see {r.directory}/imitate.log", flush=True)
                r.launch()
                continue
            running.remove(r)
            final = read_final(r.directory)
            if code == 0 and final is not None:
                took = time.time() - r.start
                durations.append(took)
                done_count += 1
                expert = final.get("expert_return") or float("nan")
                ev = final.get("eval_return")
                ev = float("nan") if ev is None else ev
                fr = final.get("final_return")
                fr = float("nan") if fr is None else fr
                print(f"    {env} {method} seed {seed}: done in {took:.0f} s, final return {fr:.1f}, "
                      f"evaluation {ev:.1f} ({100 * ev / expert:.1f}% of expert {expert:.1f})", flush=True)
            else:
                failed.append((r.cell, code))
                print(f"    {env} {method} seed {seed}: FAILED with exit code {code}; see "
                      f"{r.directory}/imitate.log", flush=True)
            n = write_summary(config, everything)
            if durations:
                left = len(pending) + len(running)
                # cells without RL (BC alone) take seconds: they would make the ETA far too short
                long_cells = [d for d in durations if d >= 30] or durations
                eta = left * (sum(long_cells) / len(long_cells)) / a.parallel
                print(f"    summary: {n} runs in {config['summary']}; {left} cells left, ETA "
                      f"{eta / 3600:.1f} h", flush=True)
        if time.time() - last_report >= a.progress_seconds:
            last_report = time.time()
            for r in running:
                pr = progress_of(r.directory)
                if pr:
                    print(f"    {' '.join(map(str, r.cell))}: {pr[0]} / {config['env_steps']} steps, "
                          f"{pr[1]:.0f} steps/s", flush=True)
    if failed:
        print(f"imitation_grid: {len(failed)} cells failed: " +
              ", ".join(f"{c[0]} {c[1]} seed {c[2]} (exit {code})" for c, code in failed), flush=True)
        return 1
    print(f"imitation_grid: all {len(todo)} cells finished; summary {config['summary']}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
