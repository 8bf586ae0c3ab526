#!/usr/bin/python3
"""The verdict of a soak run (scripts/soak.sh): reads RUN/samples.jsonl (the server's RSS and open
descriptors each minute) and RUN/clients.jsonl (each client's 60 s report each minute), writes
RUN/summary.json (atomically) and RUN/soak.png, and prints the summary.

    /usr/bin/python3 scripts/soak_summary.py results/soak/RUN

Minutes numbered 0 and below are the warm-up (soak.sh --warmup-minutes): the memory and latency
figures are over the measured minutes (1 and up), the losses over every minute.

Against issue 20's targets:
- memory: the server's RSS growth from the first measured minute's sample to the last, under
  5%; besides, the growth from the end of the first window (below) to the last minute (a leak
  keeps growing, a one-time high-water mark of the allocator's arenas does not) and the growth
  from the first warm-up sample, for the record;
- latency: the drift of the clients' p99 over the measured minutes, under 20% either way: the
  least-squares line through each minute's p99 (the median over the clients), its value at the
  last minute against its value at the first. A line, not two windows of the run, because one
  minute's p99 moves by tens of percent on its own and a fifth of the run still by +-25% (the
  soak of 2026-12-22: the first window against the last gave -23%, the line -12%); the two
  windows' figures (the median over the clients and minutes of each window, a window a fifth of
  the run, 1 to 5 minutes) are kept as p99_window_drift, for the record;
- 0 requests lost or failed in all, warm-up included.
"""
import json
import os
import statistics
import sys


def p99_line(clients, minutes):
    """The least-squares line through each measured minute's p99 (the median over the clients):
    its values at minute 1 and at the last minute."""
    ms = sorted({c["minute"] for c in clients})
    ys = [statistics.median(c["latency_p99_ms"] for c in clients if c["minute"] == m) for m in ms]
    if len(ms) < 2:
        return ys[0], ys[0]
    mean_m, mean_y = sum(ms) / len(ms), sum(ys) / len(ys)
    slope = (sum((m - mean_m) * (y - mean_y) for m, y in zip(ms, ys)) /
             sum((m - mean_m) ** 2 for m in ms))
    return mean_y + slope * (1 - mean_m), mean_y + slope * (minutes - mean_m)


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    run = sys.argv[1]
    all_samples = [json.loads(line) for line in open(os.path.join(run, "samples.jsonl"))]
    all_clients = [json.loads(line) for line in open(os.path.join(run, "clients.jsonl"))]
    samples = [x for x in all_samples if x["minute"] >= 1]
    clients = [c for c in all_clients if c["minute"] >= 1]
    if not samples or not clients:
        sys.exit(f"soak_summary: error: {run} has no samples or no client reports of a measured minute")
    minutes = samples[-1]["minute"]
    warmup = [x for x in all_samples if x["minute"] <= 0]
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
         "warmup_minutes": len(warmup),
         "rss_kb_warmup_first": warmup[0]["rss_kb"] if warmup else None,
         "rss_growth_from_warmup_first": last["rss_kb"] / warmup[0]["rss_kb"] - 1 if warmup else None,
         "retries": sum(c["retries"] for c in all_clients),
         "lost": sum(c["lost"] + c["failures"] for c in all_clients),
         "rows": sum(c["rows"] for c in all_clients)}
    s["p99_window_drift"] = s["p99_ms_last"] / s["p99_ms_first"] - 1
    s["p99_ms_line_first"], s["p99_ms_line_last"] = p99_line(clients, minutes)
    s["p99_drift"] = s["p99_ms_line_last"] / s["p99_ms_line_first"] - 1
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
    ms = [x["minute"] for x in all_samples]
    fig, (a, b) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for q, style in (("latency_p50_ms", "-"), ("latency_p99_ms", "--")):
        a.plot(ms, [statistics.median(c[q] for c in all_clients if c["minute"] == m) for m in ms], style,
               label=q.split("_")[1] + " (median over the clients)")
    a.plot([1, minutes], [s["p99_ms_line_first"], s["p99_ms_line_last"]], ":", color="k",
           label=f"p99 line over the measured minutes ({100 * s['p99_drift']:+.0f}%)")
    a.set_ylabel("latency, ms")
    a.legend()
    a.set_title(f"soak: {len({c['label'] for c in all_clients})} clients at half the saturating load, one server")
    b.plot(ms, [x["rss_kb"] / 1024 for x in all_samples], label="server RSS, MiB")
    b.plot(ms, [x["fds"] for x in all_samples], label="server open descriptors")
    if warmup:
        for ax in (a, b):
            ax.axvspan(warmup[0]["minute"] - 0.5, 0.5, color="0.9", zorder=0)
        a.text(warmup[0]["minute"], a.get_ylim()[1] * 0.95, "warm-up", va="top", fontsize=8)
    b.set_xlabel("minute")
    b.legend()
    fig.tight_layout()
    tmp = os.path.join(run, "soak.tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, os.path.join(run, "soak.png"))


if __name__ == "__main__":
    main()
