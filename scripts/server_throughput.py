"""Merges the reward_load runs of scripts/server_throughput.sh into one line per configuration,
a table in docs/server.md and a plot (rows/s and p99 latency against batch size)."""
import argparse
import glob
import json
import os
import re
import tempfile

import numpy as np


def atomic_write(path, text):
    fd, tmp = tempfile.mkstemp(dir=os.path.dirname(path) or ".", prefix=".tmp.")
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.replace(tmp, path)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--doc", required=True)
    ap.add_argument("--seconds", type=float, required=True)
    ap.add_argument("--estimator", required=True)
    ap.add_argument("--cpus", type=int, required=True)
    ap.add_argument("--load", required=True, help="1-minute load average before and after the runs")
    a = ap.parse_args()

    lines = []
    for row in open(a.runs):
        mode, batch, clients, prefix = row.split()
        runs = [json.load(open(f)) for f in sorted(glob.glob(prefix + "_*.json"))]
        lat = np.concatenate([np.load(f)[:, 0] for f in sorted(glob.glob(
            os.path.join(a.work, "lat_%s_%s_%s_*.npy" % ("server" if mode == "server" else "inproc", batch, clients))))])
        lines.append({
            "mode": mode, "estimator": a.estimator, "batch_rows": int(batch), "clients": int(clients),
            "seconds": a.seconds, "requests": int(sum(r["requests"] for r in runs)),
            "rows_per_s": float(sum(r["rows_per_s"] for r in runs)),
            "latency_p50_ms": float(np.percentile(lat, 50)), "latency_p99_ms": float(np.percentile(lat, 99)),
            "latency_max_ms": float(lat.max()),
            "retries": int(sum(r["retries"] for r in runs)), "failures": int(sum(r["failures"] for r in runs)),
            "cpus": a.cpus, "loadavg_before_after": [float(x) for x in a.load.split()],
        })
    atomic_write(os.path.join(a.out, "throughput.jsonl"), "".join(json.dumps(l) + "\n" for l in lines))

    # the table
    rows = ["| path | batch rows | client processes | rows/s | p50 latency (ms) | p99 latency (ms) | max (ms) | retries |",
            "|---|---|---|---|---|---|---|---|"]
    for l in lines:
        rows.append("| %s | %d | %s | %.3g | %.2f | %.2f | %.1f | %d |" % (
            l["mode"], l["batch_rows"], l["clients"] if l["mode"] == "server" else "- (1 thread)",
            l["rows_per_s"], l["latency_p50_ms"], l["latency_p99_ms"], l["latency_max_ms"], l["retries"]))
    before, after = a.load.split()
    rows.append("")
    rows.append("%d CPUs; 1-minute load average %s before the runs, %s after (the runs themselves add "
                "up to about %d); %.0f s per configuration." % (a.cpus, before, after, 1 + max(l["clients"] for l in lines),
                                                              a.seconds))
    table = "\n".join(rows)
    doc = open(a.doc).read()
    pat = re.compile(r"(<!-- throughput:begin -->\n).*?(<!-- throughput:end -->)", re.S)
    if not pat.search(doc):
        raise SystemExit("%s has no <!-- throughput:begin/end --> markers" % a.doc)
    atomic_write(a.doc, pat.sub(lambda m: m.group(1) + table + "\n" + m.group(2), doc))

    # the plot
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    groups = {}
    for l in lines:
        key = "in process" if l["mode"] == "in-process" else "server, %d client%s" % (l["clients"], "s" if l["clients"] > 1 else "")
        groups.setdefault(key, []).append(l)
    for key, ls in groups.items():
        ls.sort(key=lambda l: l["batch_rows"])
        style = "k--" if key == "in process" else "o-"
        ax1.plot([l["batch_rows"] for l in ls], [l["rows_per_s"] for l in ls], style, label=key)
        ax2.plot([l["batch_rows"] for l in ls], [l["latency_p99_ms"] for l in ls], style, label=key)
    for ax, title in ((ax1, "throughput (rows/s)"), (ax2, "p99 latency per request (ms)")):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("rows per request")
        ax.set_title(title)
        ax.grid(True, which="both", alpha=0.3)
    ax1.legend(fontsize=8)
    fig.suptitle("reward_server (%s on Hopper) vs in-process scoring, %d CPUs" % (a.estimator, a.cpus))
    fig.tight_layout()
    fd, tmp = tempfile.mkstemp(dir=a.out, prefix=".tmp.", suffix=".png")
    os.close(fd)
    fig.savefig(tmp, dpi=110)
    os.replace(tmp, os.path.join(a.out, "throughput.png"))
    print(table)


if __name__ == "__main__":
    main()
