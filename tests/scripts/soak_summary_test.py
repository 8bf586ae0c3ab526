#!/usr/bin/python3
"""scripts/soak_summary.py on made-up soaks. First 10 minutes without warm-up: a one-time RSS step
then flat, p99 falling over the run, one lost request. Then the same minutes after two warm-up
minutes (numbered -1 and 0) that have an RSS step, a p99 far off and a lost request of their
own: the memory and latency figures ignore them, the losses and rows do not. Then a p99 without
a trend whose first window is far above its last: the line's drift is within 20%, the windows'
is not. Checks each figure and verdict of summary.json and that the plot is written.

    /usr/bin/python3 tests/scripts/soak_summary_test.py SOURCE_DIR
"""
import json
import os
import subprocess
import sys
import tempfile


def main():
    src = sys.argv[1]
    with tempfile.TemporaryDirectory() as run:
        s = summarize(src, run, warmup=False)
        assert s["minutes"] == 10 and s["window_minutes"] == 2, s
        assert abs(s["rss_growth"] - 0.051) < 1e-12, s
        assert s["rss_kb_after_first_window"] == 1000 and abs(s["rss_growth_after_first_window"] - 0.051) < 1e-12, s
        assert s["p99_ms_first"] == 11 and s["p99_ms_last"] == 6, s
        assert abs(s["p99_window_drift"] - (6 / 11 - 1)) < 1e-12, s
        # minute medians 11 11 8 8 8 8 8 8 6 6: mean 8.2, slope -40 / 82.5 = -16/33 per minute
        line_first, line_last = 8.2 + 4.5 * 16 / 33, 8.2 - 4.5 * 16 / 33
        assert abs(s["p99_ms_line_first"] - line_first) < 1e-9 and abs(s["p99_ms_line_last"] - line_last) < 1e-9, s
        assert abs(s["p99_drift"] - (line_last / line_first - 1)) < 1e-9, s
        assert s["retries"] == 30 and s["lost"] == 1 and s["rows"] == 3000, s
        assert s["targets"] == {"rss_growth_below_5pct": False, "p99_drift_below_20pct": False, "zero_lost": False}, s
        assert os.path.getsize(os.path.join(run, "soak.png")) > 1000
        assert not os.path.exists(os.path.join(run, "summary.json.tmp"))
        assert s["warmup_minutes"] == 0 and s["rss_kb_warmup_first"] is None, s
    with tempfile.TemporaryDirectory() as run:
        s = summarize(src, run, warmup=True)
        assert s["minutes"] == 10 and s["window_minutes"] == 2 and s["warmup_minutes"] == 2, s
        assert s["rss_kb_first"] == 1000 and abs(s["rss_growth"] - 0.051) < 1e-12, s
        assert s["rss_kb_warmup_first"] == 500 and abs(s["rss_growth_from_warmup_first"] - (1051 / 500 - 1)) < 1e-12, s
        assert s["p99_ms_first"] == 11 and s["p99_ms_last"] == 6, s
        assert s["retries"] == 36 and s["lost"] == 2 and s["rows"] == 3600, s
        assert os.path.getsize(os.path.join(run, "soak.png")) > 1000
    with tempfile.TemporaryDirectory() as run:
        # minute medians 12 12 6 10 10 10 10 14 8 8: windows 12 -> 8 (-33%), but mean 10 and slope
        # -12 / 82.5 per minute: the line falls 10.65 -> 9.35 (-12%)
        s = summarize(src, run, warmup=False, p99s=[12, 12, 6, 10, 10, 10, 10, 14, 8, 8])
        assert s["p99_ms_first"] == 12 and s["p99_ms_last"] == 8 and abs(s["p99_window_drift"] + 1 / 3) < 1e-12, s
        line_first, line_last = 10 + 4.5 * 12 / 82.5, 10 - 4.5 * 12 / 82.5
        assert abs(s["p99_drift"] - (line_last / line_first - 1)) < 1e-9, s
        assert s["targets"]["p99_drift_below_20pct"] is True, s
    print("soak_summary_test: ok")


def summarize(src, run, warmup, p99s=None):
    """Writes a made-up run into `run`, summarizes it, returns summary.json. p99s: each measured
    minute's median p99 (the three clients at it -1, +0, +1 ms), instead of the default's."""
    rss = [1000, 1000, 1050, 1050, 1050, 1050, 1050, 1050, 1050, 1051]
    first = -1 if warmup else 1
    with open(os.path.join(run, "samples.jsonl"), "w") as f:
        if warmup:  # an RSS step in the warm-up: not part of the growth
            f.write(json.dumps({"minute": -1, "rss_kb": 500, "fds": 30}) + "\n")
            f.write(json.dumps({"minute": 0, "rss_kb": 990, "fds": 38}) + "\n")
        for m, r in enumerate(rss, 1):
            f.write(json.dumps({"minute": m, "rss_kb": r, "fds": 38}) + "\n")
    with open(os.path.join(run, "clients.jsonl"), "w") as f:
        for m in range(first, 11):
            for k in range(3):
                # p99 10, 11, 12 ms (median 11) in minutes 1-2; 5, 6, 7 (median 6) in 9-10; 100
                # in the warm-up, which would move the first window if it were counted
                p99 = 100.0 if m <= 0 else (10 + k) if m <= 2 else (5 + k) if m >= 9 else 8.0
                if p99s is not None and m >= 1:
                    p99 = p99s[m - 1] - 1 + k
                lost = int((m == 4 or m == 0) and k == 0)
                f.write(json.dumps({"minute": m, "label": f"c{k}", "latency_p50_ms": 1.0, "latency_p99_ms": p99,
                                    "retries": 1, "lost": lost, "failures": 0, "rows": 100}) + "\n")
    out = subprocess.run(["/usr/bin/python3", os.path.join(src, "scripts", "soak_summary.py"), run],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return json.load(open(os.path.join(run, "summary.json")))


if __name__ == "__main__":
    main()
