#!/usr/bin/python3
"""Two of bench/report.py's derived figures on made-up inputs.

The half-load p99 on made-up bench/e2e.py records: a half-load point run three
times (p99 1.20, 0.80, 0.95 ms) beside a tenth-load point; then the same point run twice (0.90,
1.30) and once. Checks the median, the run the figure shows, the target row's text and verdict
(issue 16: < 1 ms) and that points of other shapes are not mixed in.

The KDE's bound by its exps: a float64 kernel at 3e5 rows/s on 1 thread and 5e5 on 2 against
FastExp at 2.4e9 values/s a thread over 4000 expert rows (bounds 6e5 and 1.2e6 rows/s: 50% and
42%, 0.83 and 1.0 ns a term); the 20x target over a 5e4 rows/s brute force is 1e6 rows/s, 83% of
the 2-thread bound. No float32 exp rate: no float32 rows.

    /usr/bin/python3 tests/bench/report_half_load_test.py SOURCE_DIR
"""
import importlib.util
import os
import sys


def load_report(src):
    spec = importlib.util.spec_from_file_location("report", os.path.join(src, "bench", "report.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def point(fraction, p99, repeat=0, rows=64, processes=8, offered=9000.0):
    return {"kind": "open", "load_fraction": fraction, "latency_p99_ms": p99, "repeat": repeat,
            "batch_rows": rows, "processes": processes, "offered_requests_per_s": offered}


def target_row(report, half):
    none = lambda *args: None  # noqa: E731  (no kernels or peers in this test)
    lines = report.issue16_targets(none, none, 4096, 2, half)
    rows = [x for x in lines if x.startswith("| 8 clients of 64-row requests at half")]
    assert len(rows) == 1, lines
    return rows[0]


def main():
    report = load_report(sys.argv[1])
    e2e = [point(0.1, 0.3), point(0.5, 1.20, 0, offered=9000.0), point(0.5, 0.80, 1, offered=9010.0),
           point(0.5, 0.95, 2, offered=9020.0), point(0.5, 5.0, rows=4096), {"kind": "closed"}]
    half = report.half_load_points(e2e)
    assert [(g["batch_rows"], g["processes"]) for g in half] == [(64, 8), (4096, 8)], half
    g = half[0]
    assert g["p99s"] == [0.80, 0.95, 1.20] and g["p99_median"] == 0.95, g
    assert g["median_run"]["repeat"] == 2 and abs(g["offered"] - 9010.0) < 1e-9, g
    assert report.half_load_measured(g) == "median 0.95 ms of 3 runs (0.80, 0.95, 1.20)", report.half_load_measured(g)
    row = target_row(report, half)
    assert "median 0.95 ms of 3 runs" in row and "**met**" in row, row

    two = report.half_load_points([point(0.5, 1.30, 0), point(0.5, 0.90, 1)])[0]
    assert abs(two["p99_median"] - 1.10) < 1e-12 and two["median_run"]["latency_p99_ms"] == 0.90, two
    assert "median 1.10 ms of 2 runs (0.90, 1.30) | **missed**" in target_row(report, [two]), target_row(report, [two])

    one = report.half_load_points([point(0.5, 0.90)])[0]
    assert report.half_load_measured(one) == "0.90 ms" and one["median_run"]["latency_p99_ms"] == 0.90, one
    assert "| 0.90 ms | **met**" in target_row(report, [one]), target_row(report, [one])
    kde_bound(report)
    print("report_test: ok")


def kde_bound(report):
    rates = {("BM_Score_Kde_Pca5Scott", 4096, 1): 3e5, ("BM_Score_Kde_Pca5Scott", 4096, 2): 5e5,
             ("BM_Score_Kde_Pca5ScottF32", 4096, 1): 1e6}
    lines = report.kde_exp_bound_section(lambda name, batch, threads: rates.get((name, batch, threads)),
                                         {"BM_Exp_FastExpF64": 2.4e9}, 5e4, 2, 4096)
    rows = [x for x in lines if x.startswith("| `BM_Score_Kde")]
    assert rows == ["| `BM_Score_Kde_Pca5Scott` (float64) | 1 | 3e+05 | 0.83 | 2.4e+09 | 6e+05 | 50% |",
                    "| `BM_Score_Kde_Pca5Scott` (float64) | 2 | 5e+05 | 1.00 | 2.4e+09 | 1.2e+06 | 42% |"], rows
    need = [x for x in lines if x.startswith("20x the float64")]
    assert need and "is 1e+06 rows/s: 83% of the rate" in need[0], need
    assert report.kde_exp_bound_section(lambda *a: None, {"BM_Exp_FastExpF64": 2.4e9}, 5e4, 2, 4096) == []


if __name__ == "__main__":
    main()
