#!/usr/bin/python3
"""The imitation-learning report: tables and figures of docs/results.md from the grid's CSVs.

    /usr/bin/python3 scripts/imitation_report.py [--summary results/imitation/summary.csv]
        [--runs results/imitation/runs] [--paper-curves data/seed-results]
        [--doc docs/results.md] [--figures docs/results] [--prefix P] [--cells M1,M2]

Reads the summary (one row per run, written by scripts/imitation_grid.py) and every run's
progress.csv, and writes, between the markers of --doc (created with just the generated parts
when it does not exist):
  <!-- table -->    per environment and method: final return (mean of the training episodes in
                    the last 5% of steps) and evaluation return (10 mean-action episodes),
                    mean +- std over seeds, as a fraction of the expert's return, the seed std as
                    a fraction of the mean, wall time and steps/s per run, and the paper's number
  <!-- targets -->  EVB against the targets (>= 90% of the expert, seed std < 10% of the mean)
  <!-- figures -->  the figure list
  <!-- cells -->    with --cells M1,M2: one line per run of those methods, with the peak of its
                    training return (a running mean of 20 iterations, the curve of the figure),
                    its mean episode length and learned reward a step over the last 50 iterations
(with --prefix P the blocks are P-table, P-targets and P-figures), and the PNGs in --figures:
learning_curves.png (true return against steps, mean and std band over seeds, one row for the
methods trained from scratch with the paper's curves dashed, one for those with BC pre-training
with BC alone's evaluation as a line), final_returns.png (every seed's return, as a fraction of
the expert's), wall_time.png (wall seconds per run and steps/s, by method).
"""
import argparse
import csv
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from doc_blocks import replace_block, write_atomically  # noqa: E402

ENVS = ["Hopper", "HalfCheetah", "Walker2d"]
# The paper's final returns are computed here from its own learning curves (data/seed-results:
# 5 seeds x 1000 TRPO iterations), with the measure and the seed std of our runs: the mean of the
# last 50 iterations per seed, then mean and sample std (ddof=1) over seeds. The paper's table
# prints the same means with the population std (ddof=0), e.g. Hopper RED 2176 +- 1072 where the
# sample std is 1198.
PAPER_TAIL_ITERATIONS = 50
# the paper's learning-curve files for our method names
PAPER_CURVES = {"red": "red", "evb-linear": "evb_linear", "kde-pca": "pca_kde"}
PAPER_STEPS_PER_ITERATION = 1024
EVB_METHODS = "evb"  # the target applies to every method whose label starts with this
TARGET_FRACTION, TARGET_STD = 0.90, 0.10


def read_summary(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    need = ["env", "method", "learner", "seed", "env_steps", "final_return", "eval_return", "expert_return",
            "wall_seconds"]
    if rows and any(k not in rows[0] for k in need):
        sys.exit(f"imitation_report: error: {path} lacks columns {[k for k in need if k not in rows[0]]}")
    for r in rows:
        for k in r:
            if k not in ("env", "method", "learner"):
                try:
                    r[k] = float(r[k])
                except (TypeError, ValueError):
                    r[k] = float("nan")
    return rows


def method_order(rows):
    order = []
    for r in rows:
        if r["method"] not in order:
            order.append(r["method"])
    return order


def mean_std(values):
    v = np.array([x for x in values if not math.isnan(x)], dtype=float)
    if len(v) == 0:
        return float("nan"), float("nan"), 0
    return float(v.mean()), float(v.std(ddof=1)) if len(v) > 1 else 0.0, len(v)


def fmt_ms(m, s, n):
    if n == 0:
        return "-"
    return f"{m:.0f} +- {s:.0f}" + ("" if n >= 5 else f" (n={n})")


def pct(x):
    return "-" if math.isnan(x) else f"{100 * x:.0f}%"


def paper_final(paper_dir, env, method):
    """(mean, sample std) over the paper's seeds of the mean of its last PAPER_TAIL_ITERATIONS
    iterations, or None where the paper has no curves for the method."""
    name = PAPER_CURVES.get(method)
    path = os.path.join(paper_dir, f"{env}-v2.{name}.npy") if name and paper_dir else None
    if path is None or not os.path.exists(path):
        return None
    curves = np.load(path)
    m, sd, _ = mean_std(curves[:, -PAPER_TAIL_ITERATIONS:].mean(axis=1))
    return m, sd


def table(rows, envs, methods, paper_dir):
    lines = ["| env | method | seeds | final return | % expert | seed std / mean | eval return (mean action) "
             "| % expert | paper (same measure as final) | wall s per run | steps/s |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for env in envs:
        for method in methods:
            sel = [r for r in rows if r["env"] == env and r["method"] == method]
            if not sel:
                continue
            expert = np.nanmean([r["expert_return"] for r in sel])
            fm, fs, n = mean_std([r["final_return"] for r in sel])
            em, es, en = mean_std([r["eval_return"] for r in sel])
            wm, _, _ = mean_std([r["wall_seconds"] for r in sel])
            steps = [r.get("steps_per_second", float("nan")) for r in sel]
            sm, _, _ = mean_std(steps)
            paper = paper_final(paper_dir, env, method)
            paper_text = "-" if paper is None else f"{paper[0]:.0f} +- {paper[1]:.0f} ({pct(paper[0] / expert)})"
            cv = fs / abs(fm) if n > 1 and fm != 0 else float("nan")
            lines.append(f"| {env} | {method} | {len(sel)} | {fmt_ms(fm, fs, n)} | {pct(fm / expert)} | {pct(cv)} | "
                         f"{fmt_ms(em, es, en)} | {pct(em / expert)} | {paper_text} | {wm:.0f} | "
                         + ("-" if math.isnan(sm) else f"{sm:.0f}") + " |")
    return "\n".join(lines)


def targets(rows, envs):
    lines = []
    for method in [m for m in method_order(rows) if m.startswith(EVB_METHODS)]:
        for env in envs:
            sel = [r for r in rows if r["env"] == env and r["method"] == method]
            if not sel:
                continue
            expert = np.nanmean([r["expert_return"] for r in sel])
            fm, fs, n = mean_std([r["final_return"] for r in sel])
            frac = fm / expert
            cv = fs / abs(fm) if fm != 0 else float("nan")
            ok_frac, ok_std = frac >= TARGET_FRACTION, (cv < TARGET_STD) if n > 1 else True
            verdict = "met" if ok_frac and ok_std else "missed"
            if n < 2:
                verdict += " so far (one seed: the seed std is not known yet)"
            why = []
            if not ok_frac:
                why.append(f"return {pct(frac)} of the expert, {pct(TARGET_FRACTION - frac)} short of 90%")
            if not ok_std:
                why.append(f"seed std {pct(cv)} of the mean (target < 10%)")
            lines.append(f"- {method} on {env} ({n} seed{'s' if n != 1 else ''}): {verdict}: {fm:.0f} +- {fs:.0f}, {pct(frac)} of the "
                         f"expert's {expert:.0f}" + (f"; {'; '.join(why)}" if why else ""))
    return "\n".join(lines) if lines else "- no EVB runs finished yet"


def cells(rows, runs, envs, methods, tail=50, window=20):
    """One line per run of `methods`: its final and evaluation return, the peak of its training
    return (the largest running mean over `window` iterations of progress.csv's mean_true_return,
    at the total_steps of the iteration it ends at), and over the last `tail` iterations its mean
    episode length and learned reward a step."""
    lines = ["| env | method | seed | final return | % expert | eval return | % expert | training peak, running mean "
             f"of {window} (at step) "
             f"| % expert | last {tail} iterations: episode length | learned reward a step |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for env in envs:
        for method in methods:
            for r in sorted((r for r in rows if r["env"] == env and r["method"] == method), key=lambda r: r["seed"]):
                expert = r["expert_return"]
                peak, length, learned = "-", "-", "-"
                path = os.path.join(runs, env, method, f"seed{int(r['seed'])}", "progress.csv")
                if os.path.exists(path):
                    with open(path) as f:
                        prog = list(csv.DictReader(f))
                    # the curve of learning_curves.png: a running mean of `window` iterations (one
                    # iteration's mean can be a single episode)
                    ret = smooth(np.array([float(x["mean_true_return"]) for x in prog]), window)
                    if len(ret) and not np.all(np.isnan(ret)):
                        i = int(np.nanargmax(ret))
                        peak = f"{ret[i]:.0f} ({int(float(prog[i]['total_steps'])):,}) | {pct(ret[i] / expert)}"
                    lens = np.array([float(x["mean_episode_length"]) for x in prog[-tail:]])
                    if len(lens) and not np.all(np.isnan(lens)):
                        length = f"{np.nanmean(lens):.0f}"
                    rew = np.array([float(x["mean_learned_reward"]) for x in prog[-tail:]])
                    if len(rew) and not np.all(np.isnan(rew)):
                        learned = f"{np.nanmean(rew):.3g}"
                if peak == "-":
                    peak = "- | -"
                lines.append(f"| {env} | {method} | {int(r['seed'])} | {r['final_return']:.0f} | "
                             f"{pct(r['final_return'] / expert)} | {r['eval_return']:.0f} | "
                             f"{pct(r['eval_return'] / expert)} | {peak} | {length} | {learned} |")
    return "\n".join(lines)


def read_curve(runs, env, method, seed):
    path = os.path.join(runs, env, method, f"seed{int(seed)}", "progress.csv")
    if not os.path.exists(path):
        return None
    with open(path) as f:
        rows = list(csv.DictReader(f))
    steps = np.array([float(r["total_steps"]) for r in rows])
    ret = np.array([float(r["mean_true_return"]) for r in rows])
    return steps, ret


def smooth(y, window):
    # running mean over the last `window` finite values (iterations without a finished episode skipped)
    out = np.full_like(y, np.nan)
    for i in range(len(y)):
        w = y[max(0, i - window + 1):i + 1]
        w = w[~np.isnan(w)]
        if len(w):
            out[i] = w.mean()
    return out


def curve_groups(methods, learners=()):
    """The learning-curve rows: methods trained from scratch and methods with behaviour-cloning
    pre-training ("-bc"); methods without RL (bc-only) draw no curve. From scratch is the paper's
    protocol with its on-policy learner; with SAC (the summary's learner column) it is not."""
    scratch = [m for m in methods if not m.endswith("-bc") and m != "bc-only"]
    cloned = [m for m in methods if m.endswith("-bc")]
    off_policy = set(learners) == {"sac"}
    scratch_title = ("from scratch (SAC, demonstration replay)" if off_policy
                     else "from scratch (the paper's protocol)")
    return [(title, ms) for title, ms in [(scratch_title, scratch),
                                          ("with behaviour-cloning pre-training", cloned)] if ms]


def estimator_colors(methods):
    """One colour per estimator (the label without "-bc"), the same in every row."""
    bases = list(dict.fromkeys(m.removesuffix("-bc") for m in methods))
    palette = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    if len(bases) > len(palette):
        palette = [plt.get_cmap("tab20")(i % 20) for i in range(len(bases))]
    return {m: palette[bases.index(m.removesuffix("-bc")) % len(palette)] for m in methods}


def draw_method(ax, rows, runs, paper_dir, env, method, color, window):
    """One method's mean curve and std band over its seeds on ax, and the paper's curve dashed;
    returns how many seeds it drew."""
    seeds = sorted({r["seed"] for r in rows if r["env"] == env and r["method"] == method})
    curves = [c for c in (read_curve(runs, env, method, s) for s in seeds) if c is not None]
    if curves:
        grid = np.linspace(0, min(c[0][-1] for c in curves), 200)
        ys = np.array([np.interp(grid, c[0], smooth(c[1], window)) for c in curves])
        m = np.nanmean(ys, 0)
        ax.plot(grid, m, color=color, label=method)
        if len(curves) > 1:  # the band is the sample std over seeds, as in the tables
            sd = np.nanstd(ys, 0, ddof=1)
            ax.fill_between(grid, m - sd, m + sd, color=color, alpha=0.2)
    pf = PAPER_CURVES.get(method)
    p = os.path.join(paper_dir, f"{env}-v2.{pf}.npy") if pf and paper_dir else None
    if p and os.path.exists(p):
        a = np.load(p)
        x = np.arange(1, a.shape[1] + 1) * PAPER_STEPS_PER_ITERATION
        ys = np.array([smooth(row, window) for row in a])
        ax.plot(x, np.nanmean(ys, 0), color=color, ls="--", lw=1, label=f"{method}, paper")
    return len(curves)


def learning_curves(rows, runs, paper_dir, envs, methods, path, window=20):
    groups = curve_groups(methods, {r.get("learner") for r in rows if r.get("learner")})
    colors = estimator_colors(methods)
    fig, axes = plt.subplots(len(groups), len(envs), figsize=(6 * len(envs) + 3, 4.2 * len(groups) + 0.8),
                             squeeze=False)
    for gi, (title, group) in enumerate(groups):
        handles, labels = [], []
        for ax, env in zip(axes[gi], envs):
            expert = np.nanmean([r["expert_return"] for r in rows if r["env"] == env] or [np.nan])
            counts = [n for n in (draw_method(ax, rows, runs, paper_dir, env, m, colors[m], window)
                                  for m in group) if n > 0]
            bc = [r["eval_return"] for r in rows if r["env"] == env and r["method"] == "bc-only"]
            if gi > 0 and bc and np.any(~np.isnan(bc)):  # where the pre-trained policies start from
                ax.axhline(np.nanmean(bc), color="0.4", lw=0.8, ls="-.", label="bc-only (evaluation)")
            if not math.isnan(expert):
                ax.axhline(expert, color="k", lw=0.8, ls=":", label="expert demonstrations")
            n = "" if not counts else f", n={min(counts)}" if min(counts) == max(counts) else \
                f", n={min(counts)}-{max(counts)}"
            ax.set_title(f"{env}: {title}{n}", fontsize=10)
            ax.set_xlabel("environment steps")
            ax.set_ylabel("true episodic return")
            for h, lab in zip(*ax.get_legend_handles_labels()):
                if lab not in labels:
                    handles.append(h)
                    labels.append(lab)
        # one legend per row, right of its last panel (the seed count n is in each panel's title)
        axes[gi][-1].legend(handles, labels, loc="center left", bbox_to_anchor=(1.02, 0.5), fontsize=7)
    fig.suptitle(f"True return: mean +- std over seeds, running mean of {window} iterations; "
                 "dashed: the paper's own curves (same method, 1024 steps per iteration)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def final_returns(rows, envs, methods, path):
    fig, axes = plt.subplots(1, len(envs), figsize=(max(6, 0.6 * len(methods)) * len(envs), 4.2), squeeze=False)
    for ax, env in zip(axes[0], envs):
        for mi, method in enumerate(methods):
            sel = [r for r in rows if r["env"] == env and r["method"] == method]
            if not sel:
                continue
            frac = np.array([r["final_return"] / r["expert_return"] for r in sel])
            ev = np.array([r["eval_return"] / r["expert_return"] for r in sel])
            ax.scatter([mi] * len(frac), frac, s=18, color="C0", label="final return" if mi == 0 else None)
            ax.scatter([mi + 0.15] * len(ev), ev, s=18, facecolors="none", edgecolors="C1",
                       label="evaluation (mean action)" if mi == 0 else None)
            if np.any(~np.isnan(frac)):
                ax.hlines(np.nanmean(frac), mi - 0.3, mi + 0.3, color="k")
        ax.axhline(TARGET_FRACTION, color="r", lw=0.8, ls=":", label="90% of expert")
        ax.set_xticks(range(len(methods)))
        ax.set_xticklabels(methods, rotation=30, ha="right", fontsize=8)
        ax.set_title(env)
        ax.set_ylabel("final return / expert return")
        ax.legend(fontsize=7)
    fig.suptitle("Every seed's final return (filled; bar: mean) and evaluation return (hollow), as a fraction of "
                 "the expert's", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def wall_time(rows, envs, methods, path):
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 4))
    width = 0.8 / max(1, len(envs))
    for ei, env in enumerate(envs):
        w, s = [], []
        for method in methods:
            sel = [r for r in rows if r["env"] == env and r["method"] == method]
            w.append(mean_std([r["wall_seconds"] for r in sel])[0] if sel else np.nan)
            s.append(mean_std([r.get("steps_per_second", np.nan) for r in sel])[0] if sel else np.nan)
        x = np.arange(len(methods)) + ei * width
        a1.bar(x, w, width, label=env)
        a2.bar(x, s, width, label=env)
    for ax, label in ((a1, "wall seconds per run (fit + training)"), (a2, "environment steps per second")):
        ax.set_xticks(np.arange(len(methods)) + width * (len(envs) - 1) / 2)
        ax.set_xticklabels(methods, rotation=30, ha="right", fontsize=8)
        ax.set_ylabel(label)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--summary", default="results/imitation/summary.csv")
    p.add_argument("--runs", default="results/imitation/runs")
    p.add_argument("--paper-curves", default="data/seed-results")
    p.add_argument("--doc", default="docs/results.md")
    p.add_argument("--figures", default="docs/results")
    p.add_argument("--prefix", default="", help="block names NAME become PREFIX-NAME (e.g. a tuning grid's "
                   "blocks beside the reported grid's in one doc)")
    p.add_argument("--cells", default="", help="comma-separated methods: also write block (PREFIX-)cells, one "
                   "line per run of these methods with its training peak and late episode length")
    a = p.parse_args()
    block = (lambda n: f"{a.prefix}-{n}") if a.prefix else (lambda n: n)
    if not os.path.exists(a.summary):
        sys.exit(f"imitation_report: error: no summary at {a.summary} (run scripts/imitation_grid.py first)")
    rows = read_summary(a.summary)
    if not rows:
        sys.exit(f"imitation_report: error: {a.summary} has no runs yet")
    envs = [e for e in ENVS if any(r["env"] == e for r in rows)] + \
        sorted({r["env"] for r in rows} - set(ENVS))
    methods = method_order(rows)
    cell_methods = [m for m in a.cells.split(",") if m]
    unknown = [m for m in cell_methods if m not in methods]
    if unknown:
        sys.exit(f"imitation_report: error: --cells names methods with no runs in {a.summary}: {unknown}")
    os.makedirs(a.figures, exist_ok=True)
    figs = {"learning_curves.png": "learning curves (paper Figs. 5-9)",
            "final_returns.png": "every seed's final return as a fraction of the expert's",
            "wall_time.png": "wall time per run and steps/s by method"}
    learning_curves(rows, a.runs, a.paper_curves, envs, methods, os.path.join(a.figures, "learning_curves.png"))
    final_returns(rows, envs, methods, os.path.join(a.figures, "final_returns.png"))
    wall_time(rows, envs, methods, os.path.join(a.figures, "wall_time.png"))

    text = open(a.doc).read() if os.path.exists(a.doc) else "# Imitation results\n"
    rel = os.path.relpath(a.figures, os.path.dirname(os.path.abspath(a.doc)) or ".")
    text = replace_block(text, block("table"), table(rows, envs, methods, a.paper_curves))
    text = replace_block(text, block("targets"), targets(rows, envs))
    text = replace_block(text, block("figures"), "\n".join(f"![{d}]({rel}/{f})" for f, d in figs.items()))
    if a.cells:
        text = replace_block(text, block("cells"), cells(rows, a.runs, envs, cell_methods))
    write_atomically(a.doc, text)
    print(f"imitation_report: {len(rows)} runs ({len(envs)} environments, {len(methods)} methods); wrote {a.doc} "
          f"and {', '.join(os.path.join(a.figures, f) for f in figs)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
