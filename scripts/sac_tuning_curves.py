#!/usr/bin/python3
"""Learning curves of chosen from-scratch tuning runs, one panel per environment: the mean-action
evaluation return (the progress log's eval_return, every 10 iterations) against environment
steps, as a percentage of the expert's return, one line per variant, the 90% target dashed.

    scripts/sac_tuning_curves.py --variants evb-rff-demo,evb-rff-r05-smooth1-demo [--seed 101]
        [--root results/imitation/scratch/tuning] [--experts results/imitation/summary.csv]
        [--out docs/results/sac_tuning_curves.png]

A variant with no run for an environment is left out of that panel (said on stderr). Each
expert's return is the one imitate measured and wrote into the summary's expert_return column
(the demonstrations replayed with their actions as recorded). Writes the PNG atomically.
"""
import argparse
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import tuning_runs  # noqa: E402

ENVS = ["Hopper", "HalfCheetah", "Walker2d"]


def expert_returns(summary):
    """{env: expert_return} of an imitation summary; an environment without one is an error."""
    found = tuning_runs.expert_returns(summary)
    missing = [e for e in ENVS if e not in found]
    if missing:
        sys.exit(f"sac_tuning_curves: error: {summary} has no expert_return for {', '.join(missing)}")
    return found


def evaluations(path):
    """(steps, eval_return) of a progress log, the rows that were evaluated."""
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return [(int(r["total_steps"]), float(r["eval_return"])) for r in rows if r["eval_return"] not in ("", "nan")]


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--variants", required=True, help="comma-separated variant directories (labels as given)")
    p.add_argument("--seed", type=int, default=101)
    p.add_argument("--root", default="results/imitation/scratch/tuning")
    p.add_argument("--experts", default="results/imitation/summary.csv",
                   help="an imitation summary whose expert_return column gives each expert's return")
    p.add_argument("--out", default="docs/results/sac_tuning_curves.png")
    a = p.parse_args()
    experts = expert_returns(a.experts)
    variants = [v for v in a.variants.split(",") if v]
    if not variants:
        sys.exit("sac_tuning_curves: error: --variants names no variant")
    fig, axes = plt.subplots(1, len(ENVS), figsize=(15, 4.2), sharey=True)
    drawn = 0
    for ax, env in zip(axes, ENVS):
        expert = experts[env]
        for v in variants:
            path = os.path.join(a.root, env, v, f"seed{a.seed}", "progress.csv")
            if not os.path.exists(path):
                print(f"sac_tuning_curves: no run {env}/{v}/seed{a.seed}", file=sys.stderr)
                continue
            points = evaluations(path)
            if not points:
                print(f"sac_tuning_curves: {path} has no evaluation yet", file=sys.stderr)
                continue
            ax.plot([s / 1e6 for s, _ in points], [100 * r / expert for _, r in points], label=v, linewidth=1.2)
            drawn += 1
        ax.axhline(90, color="gray", linestyle="--", linewidth=0.8)
        ax.set_title(f"{env} (expert {expert:.0f})")
        ax.set_xlabel("environment steps (millions)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("mean-action evaluation, % of the expert")
    axes[0].legend(fontsize=8, loc="lower right")
    if drawn == 0:
        sys.exit("sac_tuning_curves: error: no run of the given variants has an evaluation")
    fig.suptitle(f"From-scratch tuning on seed {a.seed} (SAC, learned reward only; dashed: 90%)")
    fig.tight_layout()
    tmp = a.out + ".tmp.png"
    fig.savefig(tmp, dpi=110)
    os.replace(tmp, a.out)
    print(f"sac_tuning_curves: {drawn} curves in {a.out}")


if __name__ == "__main__":
    main()
