#!/usr/bin/python3
"""Rewrites the measured tables in docs/estimators.md from results/estimators/separation.jsonl.

Usage: estimator_table.py SEPARATION.jsonl DOC.md
The separation table goes between the markers <!-- table:begin --> and <!-- table:end -->; the
runs labelled "... float32" (support_eval --precision float32, which also scores every fold's
model in float64) make the precision table between <!-- precision:begin --> and
<!-- precision:end -->.
"""
import json
import os
import sys

ENVS = ["Hopper", "Walker2d", "HalfCheetah"]


# the targets of issue 16: float32 keeps the AUC within 0.002 and the reward within 1e-3
AUC_TOLERANCE = 0.002
REWARD_TOLERANCE = 1e-3


def precision_table(runs, order):
    rows = ["| configuration | " + " | ".join(
        f"{e} AUC shuffled float32 / float64 | {e} reward rel. error max (p99) | {e} score rows/s"
        for e in ENVS) + " | meets both |",
        "|---|" + "---|---|---|" * len(ENVS) + "---|"]
    for label in order:
        cells, ok = [label], True
        for env in ENVS:
            r = runs.get((env, label))
            if r is None or "max_reward_rel_error" not in r:
                cells += ["-", "-", "-"]
                ok = False
                continue
            d_auc = max(abs(r["auc_shuffled"] - r["float64_auc_shuffled"]),
                        abs(r["auc_random"] - r["float64_auc_random"]))
            ok = ok and d_auc <= AUC_TOLERANCE and r["max_reward_rel_error"] <= REWARD_TOLERANCE
            cells.append(f"{r['auc_shuffled']:.4f} / {r['float64_auc_shuffled']:.4f}")
            cells.append(f"{r['max_reward_rel_error']:.2g} ({r['p99_reward_rel_error']:.2g})")
            cells.append(f"{r['score_rows_per_second']:.3g}")
        cells.append("yes" if ok else "no")
        rows.append("| " + " | ".join(cells) + " |")
    return "\n".join(rows)


def replace_between(text, doc, name, table):
    begin, end = f"<!-- {name}:begin -->", f"<!-- {name}:end -->"
    if begin not in text or end not in text:
        sys.exit(f"{doc}: missing the {begin} / {end} markers")
    head, rest = text.split(begin, 1)
    _, tail = rest.split(end, 1)
    return head + begin + "\n" + table + "\n" + end + tail


def main():
    log, doc = sys.argv[1], sys.argv[2]
    runs = {}
    order, float32_order = [], []
    for line in open(log):
        line = line.strip()
        if not line:
            continue
        r = json.loads(line)
        env, label = r["label"].split(" ", 1)
        runs[(env, label)] = r
        target = float32_order if label.endswith(" float32") else order
        if label not in target:
            target.append(label)
    rows = ["| configuration | " + " | ".join(
        f"{e} AUC shuffled / random | {e} fit s | {e} score rows/s" for e in ENVS) + " |",
        "|---|" + "---|---|---|" * len(ENVS)]
    for label in order:
        cells = [label]
        for env in ENVS:
            r = runs.get((env, label))
            if r is None:
                cells += ["-", "-", "-"]
                continue
            mark = "" if r["auc_shuffled"] >= 0.95 else " (below 0.95)"
            cells.append(f"{r['auc_shuffled']:.3f} / {r['auc_random']:.3f}{mark}")
            cells.append(f"{r['fit_seconds']:.3g}")
            cells.append(f"{r['score_rows_per_second']:.3g}")
        rows.append("| " + " | ".join(cells) + " |")
    table = "\n".join(rows)
    text = replace_between(open(doc).read(), doc, "table", table)
    if float32_order:
        text = replace_between(text, doc, "precision", precision_table(runs, float32_order))
    open(doc + ".tmp", "w").write(text)
    os.replace(doc + ".tmp", doc)
    print(table)


if __name__ == "__main__":
    main()
