#!/usr/bin/python3
"""scripts/soak_summary.py on a made-up 10-minute soak: a one-time RSS step then flat, p99 falling
in the last window, one lost request. Checks each figure and verdict of summary.json and that the
plot is written.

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
        rss = [1000, 1000, 1050, 1050, 1050, 1050, 1050, 1050, 1050, 1051]
        with open(os.path.join(run, "samples.jsonl"), "w") as f:
            for m, r in enumerate(rss, 1):
                f.write(json.dumps({"minute": m, "rss_kb": r, "fds": 38}) + "\n")
        with open(os.path.join(run, "clients.jsonl"), "w") as f:
            for m in range(1, 11):
                for k in range(3):
                    # p99 10, 11, 12 ms (median 11) in minutes 1-2; 5, 6, 7 (median 6) in 9-10
                    p99 = (10 + k) if m <= 2 else (5 + k) if m >= 9 else 8.0
                    f.write(json.dumps({"minute": m, "label": f"c{k}", "latency_p50_ms": 1.0, "latency_p99_ms": p99,
                                        "retries": 1, "lost": int(m == 4 and k == 0), "failures": 0,
                                        "rows": 100}) + "\n")
        out = subprocess.run(["/usr/bin/python3", os.path.join(src, "scripts", "soak_summary.py"), run],
                             capture_output=True, text=True)
        assert out.returncode == 0, out.stderr
        s = json.load(open(os.path.join(run, "summary.json")))
        assert s["minutes"] == 10 and s["window_minutes"] == 2, s
        assert abs(s["rss_growth"] - 0.051) < 1e-12, s
        assert s["rss_kb_after_first_window"] == 1000 and abs(s["rss_growth_after_first_window"] - 0.051) < 1e-12, s
        assert s["p99_ms_first"] == 11 and s["p99_ms_last"] == 6, s
        assert abs(s["p99_drift"] - (6 / 11 - 1)) < 1e-12, s
        assert s["retries"] == 30 and s["lost"] == 1 and s["rows"] == 3000, s
        assert s["targets"] == {"rss_growth_below_5pct": False, "p99_drift_below_20pct": False, "zero_lost": False}, s
        assert os.path.getsize(os.path.join(run, "soak.png")) > 1000
        assert not os.path.exists(os.path.join(run, "summary.json.tmp"))
    print("soak_summary_test: ok")


if __name__ == "__main__":
    main()
