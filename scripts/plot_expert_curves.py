#!/usr/bin/python3
"""Expert training curves and summary from train_expert's run directories.

Usage: scripts/plot_expert_curves.py [RESULTS_DIR (default results/experts)]

When RESULTS_DIR is results/experts it also rewrites the table between <!-- summary:begin --> and
<!-- summary:end --> in docs/experts.md from the summary rows.

Reads RESULTS_DIR/<env>/progress.csv (one row per iteration) and, when the run is finished,
RESULTS_DIR/<env>/final.json, and the bundled demonstrations' true returns from
results/environments/fidelity.jsonl (scripts/env_fidelity.sh). Writes RESULTS_DIR/summary.csv
(one row per run; a run without a final.json for its last iteration is marked partial and
reports the mean training return of its last iterations instead of an evaluation) and
RESULTS_DIR/curves.png (mean true return of the episodes finished in each iteration against env
steps, faint, and its running mean over 25 iterations; the demonstrations' return dashed; each
expert's evaluation at the steps its policy comes from, and for a main run with model selection
its selection evaluations as dots).
Earlier runs kept as RESULTS_DIR/<env>.<tag>/ are drawn thinner and get their own summary rows
(run = tag; the current run is "main"). Needs Debian's python3-matplotlib.
"""
import argparse
import csv
import glob
import json
import math
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

ENVS = ["Hopper", "Walker2d", "HalfCheetah"]
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LAST_ROWS = 10  # partial runs: mean training return of the last iterations
SMOOTH = 25  # curves: running mean over this many iterations (the raw values drawn faintly)


def demo_returns():
    path = os.path.join(ROOT, "results", "environments", "fidelity.jsonl")
    out = {}
    with open(path) as f:
        for line in f:
            rec = json.loads(line)
            if rec.get("model") == "bundled" and rec.get("label") == rec.get("env"):
                out[rec["env"]] = sum(rec["returns"]) / len(rec["returns"])
    return out


def read_progress(path):
    rows = []
    if not os.path.exists(path):
        return rows
    with open(path) as f:
        for row in csv.DictReader(f):
            rows.append(row)
    return rows


def finite(x):
    return x is not None and not math.isnan(x)


def run_row(env, run, run_dir, demo, ax, main_run):
    """Plots one run on ax and returns its summary row (None when it has no data)."""
    rows = read_progress(os.path.join(run_dir, "progress.csv"))
    final_path = os.path.join(run_dir, "final.json")
    final = None
    if os.path.exists(final_path):
        with open(final_path) as f:
            final = json.load(f)
    steps = [int(r["total_steps"]) for r in rows]
    returns = [float(r["mean_true_return"]) for r in rows]
    seconds = sum(float(r["seconds"]) for r in rows)
    if not rows and final is None:
        return None
    status = "final" if final is not None and steps and final["steps"] == steps[-1] else "partial"
    # the curve: training episodes' mean true return per iteration
    settings = open(os.path.join(run_dir, "settings.txt")).read().split("\n")
    algo = [line.split()[1] for line in settings if line.startswith("algo ")][0]
    pts = [(s, r) for s, r in zip(steps, returns) if finite(r)]
    label = "%s %s, training episodes, %d-iteration mean (%s)" % (algo, run, SMOOTH, status)
    if pts:
        xs, ys = [p[0] for p in pts], [p[1] for p in pts]
        line = ax.plot(xs, ys, lw=0.4, alpha=0.2)[0]
        smooth = [sum(ys[max(0, i - SMOOTH + 1):i + 1]) / len(ys[max(0, i - SMOOTH + 1):i + 1]) for i in range(len(ys))]
        ax.plot(xs, smooth, lw=1.4 if main_run else 0.9, color=line.get_color(), label=label)
    # the expert's evaluation, drawn where its policy comes from (the chosen iteration under selection)
    at = final["steps"] if final is not None else None
    best_path = os.path.join(run_dir, "best.json")
    if final is not None and final.get("selection", {}).get("chosen") and os.path.exists(best_path):
        with open(best_path) as f:
            at = json.load(f)["steps"]
        if main_run:  # the selection evaluations of the expert's run
            sel = read_progress(os.path.join(run_dir, "selection.csv"))
            ax.plot([int(r["steps"]) for r in sel], [float(r["mean"]) for r in sel], "k.", ms=3,
                    label="%s %s selection evaluations, mean action" % (algo, run))
    if final is not None:
        d = final["deterministic"]
        ax.errorbar([at], [d["mean"]], yerr=[d["std"]], fmt="o" if main_run else "x",
                    color="C3", label="%s %s expert eval, mean action (%.0f)" % (algo, run, d["mean"]))
    # the summary row
    if status == "final":
        mean, std = final["deterministic"]["mean"], final["deterministic"]["std"]
        smean, sstd = final["stochastic"]["mean"], final["stochastic"]["std"]
        total, secs, sps = final["steps"], final["train_seconds"], final["steps_per_second"]
    else:
        last = [r for r in returns[-LAST_ROWS:] if finite(r)]
        mean = sum(last) / len(last) if last else float("nan")
        std = math.sqrt(sum((x - mean) ** 2 for x in last) / len(last)) if last else float("nan")
        smean, sstd = float("nan"), float("nan")
        total, secs = steps[-1], seconds
        sps = total / secs if secs > 0 else float("nan")
    # with model selection (train_expert --select-every) the expert is the chosen iteration's policy
    sel = (final or {}).get("selection", {})
    chosen = "%d" % sel["iteration"] if status == "final" and sel.get("chosen") else ""
    return {
        "env": env, "run": run, "algo": algo, "status": status, "steps": total, "chosen_iteration": chosen,
        "wall_seconds": "%.1f" % secs, "steps_per_second": "%.0f" % sps,
        "mean_return": "%.1f" % mean, "std_return": "%.1f" % std,
        "stochastic_mean_return": "%.1f" % smean, "stochastic_std_return": "%.1f" % sstd,
        "demo_return": "%.1f" % demo, "ratio": "%.3f" % (mean / demo),
    }


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("results", nargs="?", default=os.path.join(ROOT, "results", "experts"),
                   help="the directory of train_expert's run directories (default results/experts)")
    results = p.parse_args().results
    demos = demo_returns()
    summary = []
    fig, axes = plt.subplots(1, len(ENVS), figsize=(6 * len(ENVS), 7))
    for ax, env in zip(axes, ENVS):
        demo = demos.get(env, float("nan"))
        runs = [("main", os.path.join(results, env))]
        runs += [(os.path.basename(d)[len(env) + 1:], d) for d in sorted(glob.glob(os.path.join(results, env + ".*")))]
        for run, run_dir in runs:
            if os.path.isdir(run_dir):
                row = run_row(env, run, run_dir, demo, ax, run == "main")
                if row is not None:
                    summary.append(row)
        if finite(demo):
            ax.axhline(demo, ls="--", color="k", lw=1, label="bundled demos (%.0f)" % demo)
        ax.set_title(env)
        ax.set_xlabel("env steps")
        ax.set_ylabel("mean true return")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6.5, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2)
    fig.tight_layout()
    fig.savefig(os.path.join(results, "curves.png"), dpi=100)
    columns = ["env", "run", "algo", "status", "steps", "chosen_iteration", "wall_seconds", "steps_per_second", "mean_return",
               "std_return", "stochastic_mean_return", "stochastic_std_return", "demo_return", "ratio"]
    tmp = os.path.join(results, "summary.csv.tmp")
    with open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=columns)
        w.writeheader()
        w.writerows(summary)
    os.replace(tmp, os.path.join(results, "summary.csv"))
    for row in summary:
        print(",".join(str(row[c]) for c in columns))
    if os.path.abspath(results) == os.path.join(ROOT, "results", "experts"):
        write_doc_table(summary)


def write_doc_table(summary):
    """Rewrites the summary table of docs/experts.md between its markers."""
    path = os.path.join(ROOT, "docs", "experts.md")
    if not os.path.exists(path):
        return
    text = open(path).read()
    begin, end = "<!-- summary:begin -->", "<!-- summary:end -->"
    if begin not in text or end not in text:
        return
    lines = ["| env | run | algo | status | env steps | chosen iteration | wall s | steps/s "
             "| return, mean action (10 ep.) | sampled actions | bundled demos | ratio |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in summary:
        partial = r["status"] == "partial"
        ret = ("%s +- %s (training, last %d iterations)" % (r["mean_return"], r["std_return"], LAST_ROWS)
               if partial else "%s +- %s" % (r["mean_return"], r["std_return"]))
        sampled = "-" if partial else "%s +- %s" % (r["stochastic_mean_return"], r["stochastic_std_return"])
        lines.append("| %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |" % (
            r["env"], r["run"], r["algo"], "**partial**" if partial else "final", r["steps"],
            r["chosen_iteration"] or "last", r["wall_seconds"],
            r["steps_per_second"], ret, sampled, r["demo_return"], r["ratio"]))
    head, rest = text.split(begin, 1)
    _, tail = rest.split(end, 1)
    with open(path + ".tmp", "w") as f:
        f.write(head + begin + "\n" + "\n".join(lines) + "\n" + end + tail)
    os.replace(path + ".tmp", path)


if __name__ == "__main__":
    main()
