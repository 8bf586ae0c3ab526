#!/usr/bin/python3
"""The verdict of a soak run (scripts/soak.sh): reads RUN/samples.jsonl (the server's RSS and open
descriptors each minute) and RUN/clients.jsonl (each client's 60 s report each minute), writes
RUN/summary.json (atomically) and RUN/soak.png, and prints the summary.

    /usr/bin/python3 scripts/soak_summary.py results/soak/RUN

Against issue 20's targets:
- memory: the server's RSS growth from the first minute's sample to the last, under 5%; besides,
  the growth from the end of the first window (below) to the last minute: a leak keeps growing,
  a one-time high-water mark of the allocator's arenas does not;
- latency: the drift of the clients' p99 between the first and the last window of minutes (the
  median over the clients and minutes of each window; a window is a fifth of the run, 1 to 5
  minutes, because one minute's p99 moves by tens of percent on its own), under 20% either way;
- 0 requests lost or failed in all.
"""
import json
import os
import statistics
import sys


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    run = sys.argv[1]
    samples = [json.loads(line) for line in open(os.path.join(run, "samples.jsonl"))]
    clients = [json.loads(line) for line in open(os.path.join(run, "clients.jsonl"))]
    if not samples or not clients:
        sys.exit(f"soak_summary: error: {run} has no samples or no client reports")
    minutes = samples[-1]["minute"]
    window = max(1, min(5, minutes // 5))

    def p99_of(ms):
        return statistics.median(c["latency_p99_ms"] for c in clients if c["minute"] in ms)

    first, last = samples[0], samples[-1]
    mark = samples[window - 1]
    s = {"minutes": minutes, "rss_kb_first": first["rss_kb"], "rss_kb_last": last["rss_kb"],
         "rss_growth": last["rss_kb"] / first["rss_kb"] - 1,
         "rss_kb_after_first_window": mark["rss_kb"], "rss_growth_after_first_window": last["rss_kb"] / mark["rss_kb"] - 1,
         "fds_first": first["fds"], "fds_last": last["fds"], "window_minutes": window,
         "p99_ms_first": p99_of(range(1, window + 1)), "p99_ms_last": p99_of(range(minutes - window + 1, minutes + 1)),
         "retries": sum(c["retries"] for c in clients), "lost": sum(c["lost"] + c["failures"] for c in clients),
         "rows": sum(c["rows"] for c in clients)}
    s["p99_drift"] = s["p99_ms_last"] / s["p99_ms_first"] - 1
    s["targets"] = {"rss_growth_below_5pct": s["rss_growth"] < 0.05, "p99_drift_below_20pct": abs(s["p99_drift"]) < 0.2,
                    "zero_lost": s["lost"] == 0}
    tmp = os.path.join(run, "summary.json.tmp")
    with open(tmp, "w") as f:
        f.write(json.dumps(s, indent=1) + "\n")
    os.replace(tmp, os.path.join(run, "summary.json"))
    print("soak_summary: " + json.dumps(s))

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    ms = [x["minute"] for x in samples]
    fig, (a, b) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for q, style in (("latency_p50_ms", "-"), ("latency_p99_ms", "--")):
        a.plot(ms, [statistics.median(c[q] for c in clients if c["minute"] == m) for m in ms], style,
               label=q.split("_")[1] + " (median over the clients)")
    a.set_ylabel("latency, ms")
    a.legend()
    a.set_title(f"soak: {len({c['label'] for c in clients})} clients at half the saturating load, one server")
    b.plot(ms, [x["rss_kb"] / 1024 for x in samples], label="server RSS, MiB")
    b.plot(ms, [x["fds"] for x in samples], label="server open descriptors")
    b.set_xlabel("minute")
    b.legend()
    fig.tight_layout()
    tmp = os.path.join(run, "soak.tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, os.path.join(run, "soak.png"))


if __name__ == "__main__":
    main()
