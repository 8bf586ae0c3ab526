#!/usr/bin/python3
"""The from-scratch tuning runs (results/imitation/scratch/tuning/ENV/VARIANT/seedS, written by
train_sac or imitate --algo sac) as Markdown: one row per run with the mean-action evaluation
return (the progress log's eval_return, 5 episodes every 10 iterations) at every --every steps,
the final evaluation (final.json, 10 episodes) and, over the last 10 iterations, the mean
episode length and the learned reward per step.

    scripts/sac_tuning_table.py [--root results/imitation/scratch/tuning] [--every 50000]
"""
import argparse
import csv
import glob
import json
import math
import os


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--root", default="results/imitation/scratch/tuning")
    p.add_argument("--every", type=int, default=50000)
    a = p.parse_args()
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
        table.append((run, marks, final_eval, sum(lengths) / len(lengths) if lengths else math.nan, learned))
    columns = list(range(a.every, longest + 1, a.every))
    print("| run | " + " | ".join(f"{c // 1000}k" for c in columns) + " | final eval | episode length | learned r/step |")
    print("|---|" + "---|" * (len(columns) + 3))
    for run, marks, final_eval, length, learned in table:
        cells = [f"{marks[c]:.0f}" if c in marks else "" for c in columns]
        print(f"| {run} | " + " | ".join(cells) + f" | {final_eval:.0f} | {length:.0f} | {learned:.3f} |")


if __name__ == "__main__":
    main()
