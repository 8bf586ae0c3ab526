#!/usr/bin/python3
"""The from-scratch tuning runs (results/imitation/scratch/tuning/ENV/VARIANT/seedS, written by
train_sac or imitate --algo sac) as Markdown: one row per run with the mean-action evaluation
return (the progress log's eval_return, 5 episodes every 10 iterations) at every --every steps,
the final evaluation (final.json, 10 episodes), the mean training return (the progress log's
mean_true_return, the stochastic policy's finished episodes) over the run's last --window steps
with its percentage of the expert's return (from the imitation summary's expert_return) and,
over the last 10 iterations, the mean episode length and the learned reward per step.

    scripts/sac_tuning_table.py [--root results/imitation/scratch/tuning] [--every 50000]
        [--window 50000] [--experts results/imitation/summary.csv]
"""
import argparse
import csv
import glob
import json
import math
import os
import sys

import tuning_runs


def window_return(rows, window):
    """The mean of mean_true_return over the iterations of the last `window` steps (those whose
    total_steps is above the last row's minus the window), the 'nan' rows (no finished episode)
    left out; nan when none is left."""
    last = int(rows[-1]["total_steps"])
    values = [float(r["mean_true_return"]) for r in rows
              if int(r["total_steps"]) > last - window and r["mean_true_return"] != "nan"]
    return sum(values) / len(values) if values else math.nan


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--root", default="results/imitation/scratch/tuning")
    p.add_argument("--every", type=int, default=50000)
    p.add_argument("--window", type=int, default=50000,
                   help="the training-return column averages the run's last WINDOW steps")
    p.add_argument("--experts", default="results/imitation/summary.csv",
                   help="an imitation summary whose expert_return gives the percentages")
    a = p.parse_args()
    if a.every <= 0 or a.window <= 0:
        sys.exit("sac_tuning_table: --every and --window must be positive")
    experts = tuning_runs.expert_returns(a.experts)
    runs = sorted(glob.glob(os.path.join(a.root, "*", "*", "seed*", "progress.csv")))
    longest = 0
    table = []
    for path in runs:
        rows = list(csv.DictReader(open(path)))
        if not rows:
            continue
        run = os.path.relpath(os.path.dirname(path), a.root)
        marks = {}
        for r in rows:
            steps = int(r["total_steps"])
            if steps % a.every == 0 and r["eval_return"] != "nan":
                marks[steps] = float(r["eval_return"])
        longest = max(longest, int(rows[-1]["total_steps"]))
        tail = rows[-10:]
        lengths = [float(r["mean_episode_length"]) for r in tail if r["mean_episode_length"] != "nan"]
        learned = sum(float(r["mean_learned_reward"]) for r in tail) / len(tail)
        final = os.path.join(os.path.dirname(path), "final.json")
        final_eval = json.load(open(final))["eval_return"] if os.path.exists(final) else math.nan
        train = window_return(rows, a.window)
        expert = experts.get(run.split(os.sep)[0])
        share = f"{train:.0f} ({100 * train / expert:.0f}%)" if expert and not math.isnan(train) else f"{train:.0f}"
        table.append((run, marks, final_eval, share, int(rows[-1]["total_steps"]),
                      sum(lengths) / len(lengths) if lengths else math.nan, learned))
    columns = list(range(a.every, longest + 1, a.every))
    print("| run | " + " | ".join(f"{c // 1000}k" for c in columns) +
          f" | final eval | train return, last {a.window // 1000}k (of expert) | steps | episode length |"
          " learned r/step |")
    print("|---|" + "---|" * (len(columns) + 6))
    for run, marks, final_eval, share, steps, length, learned in table:
        cells = [f"{marks[c]:.0f}" if c in marks else "" for c in columns]
        print(f"| {run} | " + " | ".join(cells) +
              f" | {final_eval:.0f} | {share} | {steps // 1000}k | {length:.0f} | {learned:.3f} |")


if __name__ == "__main__":
    main()
