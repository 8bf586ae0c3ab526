#!/usr/bin/python3
"""Rewrites the measured table in docs/estimators.md from results/estimators/separation.jsonl.

Usage: estimator_table.py SEPARATION.jsonl DOC.md
The table goes between the markers <!-- table:begin --> and <!-- table:end -->.
"""
import json
import sys

ENVS = ["Hopper", "Walker2d", "HalfCheetah"]


def main():
    log, doc = sys.argv[1], sys.argv[2]
    runs = {}
    order = []
    for line in open(log):
        line = line.strip()
        if not line:
            continue
        r = json.loads(line)
        env, label = r["label"].split(" ", 1)
        runs[(env, label)] = r
        if label not in order:
            order.append(label)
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
    text = open(doc).read()
    begin, end = "<!-- table:begin -->", "<!-- table:end -->"
    if begin not in text or end not in text:
        sys.exit(f"{doc}: missing the {begin} / {end} markers")
    head, rest = text.split(begin, 1)
    _, tail = rest.split(end, 1)
    open(doc + ".tmp", "w").write(head + begin + "\n" + table + "\n" + end + tail)
    import os
    os.replace(doc + ".tmp", doc)
    print(table)


if __name__ == "__main__":
    main()
