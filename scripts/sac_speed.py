#!/usr/bin/python3
"""The off-policy learner's speed on one core, for a few network widths, batch sizes and
update-to-data ratios: runs train_sac on the true reward (a learned reward's scoring is not in
these figures) pinned to one CPU, and prints a Markdown table row per setting with env steps and
gradient updates per second of CPU time (user + system of the process: the figure a core of its
own would give, whatever else the machine runs) and of wall time, and the minutes 1M environment
steps would take on a core of its own.

    scripts/sac_speed.py [--build build] [--cpu 0] [--envs Hopper,Walker2d,HalfCheetah] [--steps 8000]
"""
import argparse
import csv
import os
import resource
import subprocess
import sys
import tempfile

SETTINGS = [("64,64", 256, 1.0), ("128,128", 256, 0.5), ("128,128", 128, 1.0), ("128,128", 256, 1.0),
            ("256,256", 256, 1.0)]
RANDOM_STEPS = 1000  # updates start after these; the table counts every step and update


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--build", default="build")
    p.add_argument("--cpu", default="0")
    p.add_argument("--envs", default="Hopper")
    p.add_argument("--steps", type=int, default=8000)
    a = p.parse_args()
    binary = os.path.join(a.build, "bin", "train_sac")
    if not os.access(binary, os.X_OK):
        sys.exit(f"sac_speed: {binary} is not built (cmake --build {a.build} --target train_sac)")
    print("| env | hidden | batch | updates/step | env steps/s (CPU) | updates/s (CPU) | updates/s (wall) "
          "| 1M steps, one core (min) |")
    print("|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for env in a.envs.split(","):
            for hidden, batch, utd in SETTINGS:
                out = os.path.join(tmp, f"{env}-{hidden}-{batch}-{utd}")
                before = resource.getrusage(resource.RUSAGE_CHILDREN)
                subprocess.run(["taskset", "-c", a.cpu, binary, "--env", env, "--out", out, "--env-steps",
                                str(a.steps), "--random-steps", str(RANDOM_STEPS), "--eval-every", "0",
                                "--eval-episodes", "0", "--hidden", hidden, "--batch", str(batch),
                                "--updates-per-step", str(utd)], check=True, stdout=subprocess.DEVNULL)
                after = resource.getrusage(resource.RUSAGE_CHILDREN)
                cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
                rows = list(csv.DictReader(open(os.path.join(out, "progress.csv"))))
                steps = int(rows[-1]["total_steps"])
                updates = int(rows[-1]["updates"])
                wall = sum(float(r["seconds"]) for r in rows)
                print(f"| {env} | {hidden.replace(',', 'x')} | {batch} | {utd:g} | {steps / cpu:.0f} | "
                      f"{updates / cpu:.0f} | {updates / wall:.0f} | {1e6 / (steps / cpu) / 60:.0f} |", flush=True)


if __name__ == "__main__":
    main()
