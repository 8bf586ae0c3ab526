#!/usr/bin/python3
"""bench/RESULTS.md from the outputs of bench/run.sh: kernels_bench's JSON (scoring, GEMM and
memory limits; fitting times), the peers' JSON lines and bench/e2e.py's JSON lines.

    /usr/bin/python3 bench/report.py --kernels K.json [--fits F.json] --peers P1.jsonl [P2.jsonl ...]
        [--e2e E.jsonl] --out RESULTS.md [--figures DIR] [--analysis bench/analysis.md]

Sections: the targets of issue 6 with the measured value and the verdict (by how much a missed
one is short); every kernel's rows/s against batch size and threads; each kernel against its
peer; EVB against the dense GEMM of its main product; KDE and the forest against a brute-force
pass at memory bandwidth; fitting time against N; the server end to end (throughput against
batch and clients beside in-process scoring, latency split, latency against load, memory,
losses); rollout throughput with server and local rewards; then the hand-written analysis
(--analysis) verbatim. Medians of repetitions where kernels_bench ran with repetitions. PNGs go
to --figures and are linked from the report.
"""
import argparse
import json
import os
import re
import statistics
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

# project kernel -> its peer(s); a tuple of peers is timed as their sum (predict, then the formula)
PAIRS = [
    ("BM_Score_Evb_Rff256", ("sieve_rff256_numpy",), "EVB rff 256: NumPy"),
    ("BM_Score_Kde_Pca5Scott", ("kde_pca5_sklearn",), "KDE on 5 PCs, Scott: scikit-learn KernelDensity"),
    ("BM_Score_Ij_Trees100", ("forest_predict_sklearn", "forest_ij_numpy"),
     "IJ forest, 100 trees: sklearn trees + IJ in NumPy"),
    ("BM_Score_Ij_Trees100", ("forest_ij_numpy",), "IJ forest, 100 trees: the IJ formula alone in NumPy"),
    ("BM_Score_Red", ("red_numpy",), "RED networks: NumPy"),
]
# what a brute-force pass reads per query row (bytes), for the memory-bandwidth bounds
FIT_ROWS, KDE_COMPONENTS, FOREST_TREES = 4000, 5, 100
BRUTE_BYTES = {
    "BM_Score_Kde_Pca5Scott": (FIT_ROWS * KDE_COMPONENTS * 8, "every projected expert row (4000 x 5 doubles)"),
    "BM_Score_Kde_Pca5ScottKdTree": (FIT_ROWS * KDE_COMPONENTS * 8, "every projected expert row (4000 x 5 doubles)"),
    "BM_Score_Ij_Trees100": (FIT_ROWS * FOREST_TREES * 8,
                             "the in-bag count matrix forestci's formula contracts per row (4000 x 100 doubles)"),
}


def parse_name(name):
    """'BM_X/rows:16/threads:0/real_time' -> ('BM_X', {'rows': 16, 'threads': 0})."""
    parts = name.split("/")
    args = {}
    for p in parts[1:]:
        m = re.match(r"(\w+):(\d+)$", p)
        if m:
            args[m.group(1)] = int(m.group(2))
    return parts[0], args


def load_bench(path, cores):
    """{(name, rows, threads): result dict} from a Google Benchmark JSON (medians if aggregated)."""
    with open(path) as f:
        data = json.load(f)
    runs = {}
    for b in data["benchmarks"]:
        if b.get("run_type") == "aggregate" and b.get("aggregate_name") != "median":
            continue
        if b.get("error_occurred"):
            continue
        base, args = parse_name(b.get("run_name", b["name"]))
        threads = args.get("threads", 0) or cores
        runs[(base, args.get("rows", 0), threads)] = b
    return runs, data.get("context", {})


def load_jsonl(paths):
    out = []
    for path in paths:
        with open(path) as f:
            out += [json.loads(line) for line in f if line.strip()]
    return out


def fmt(x):
    return f"{x:.3g}" if x is not None else "-"


def verdict(value, target, higher_is_better=True, unit=""):
    if value is None:
        return "not measured"
    ok = value >= target if higher_is_better else value <= target
    if ok:
        return "**met**"
    if higher_is_better:
        return f"**missed** by {target - value:.3g}{unit} ({100 * value / target:.0f}% of the target)"
    return f"**missed** by {value - target:.3g}{unit} ({value / target:.1f}x the bound)"


def tenant_compare_section(base, shared):
    """The eight-client run with a reply port per client (base) beside the same run with every
    client on the shared reply URL (bench/tenants.py --client-args '--reply-port 0')."""
    def mixed(records):
        summary = next((r for r in records if r.get("kind") == "tenants_summary" and r["scenario"] == "eight mixed"), None)
        clients = {r["label"]: r for r in records if r.get("kind") == "tenant" and r["scenario"] == "eight mixed"}
        return summary, clients
    (sb, cb), (ss, cs) = mixed(base), mixed(shared)
    if not sb or not ss:
        return []
    lines = ["### Reply ports against one shared reply URL", "",
             "The eight-client run twice: each client on a reply port of its own (the default; the run above), "
             "and every client on the shared reply URL (`bench/tenants.py --client-args '--reply-port 0' --tag "
             "shared-reply`). On the shared URL each client process receives every client's replies and drops "
             "those of the others.", "",
             "| replies | rows/s in all | Jain | 1-row client rows/s | clients' CPU, core-s | server's CPU, core-s |",
             "|---|---|---|---|---|---|"]
    for name, s, c in (("a port per client", sb, cb), ("one shared reply URL", ss, cs)):
        one = c.get("b1", {}).get("rows_per_s", float("nan"))
        lines.append(f"| {name} | {s['total_rows_per_s']:.3g} | {s['jain']:.3f} | {one:.3g} | "
                     f"{s.get('clients_cpu_s', float('nan')):.2f} | {s.get('server_cpu_s', float('nan')):.2f} |")
    return lines + [""]


def tenant_section(records, figs, link):
    """Mixed tenants on one server: each client's latency and rows/s per scenario, the targets,
    and a plot of the eight-client run's fair fractions and every scenario's p99."""
    clients = [r for r in records if r.get("kind") == "tenant"]
    summary = {r["scenario"]: r for r in records if r.get("kind") == "tenants_summary"}
    lines = ["## Mixed tenants on one server", "",
             "`bench/tenants.py`: one `reward_server` (EVB rff 256), each client a `reward_load` process with its "
             "own client id. A greedy client keeps 32 requests of 4096 rows in flight, a polite one sends one "
             "64-row request at a time; eight clients of batch sizes 1-4096 (16384 / batch in flight, 4-32) run first alone "
             "(their demand), then together. Jain's index is over each client's rows/s divided by its max-min "
             "fair share of the mixed run's total given the demands (1.0: everyone got its fair share).", ""]
    gp, em, one = summary.get("greedy + polite"), summary.get("eight mixed"), summary.get("one row alone")
    if gp or em:
        lines += ["| target | measured | verdict |", "|---|---|---|"]
        if one:
            lines.append(f"| one 1-row request at a time, idle server: p99 < 0.5 ms (issue 16) | {one['p99_ms']:.3f} ms "
                         f"(p50 {one['p50_ms']:.3f}) | {verdict(one['p99_ms'], 0.5, False)} |")
        if gp:
            lines.append(f"| polite 64-row client beside the greedy one: p99 <= 10 ms | {gp['polite_p99_ms']:.2f} ms "
                         f"(alone {gp['polite_p99_alone_ms']:.2f}) | {verdict(gp['polite_p99_ms'], 10.0, False)} |")
            lines.append(f"| greedy client beside it: >= 80% of its rows/s alone | "
                         f"{100 * gp['greedy_fraction_of_alone']:.0f}% | {verdict(gp['greedy_fraction_of_alone'], 0.8)} |")
        if em:
            lines.append(f"| eight clients, batch sizes 1-4096: Jain's index >= 0.95 | {em['jain']:.3f} "
                         f"(on raw rows/s {em['jain_raw_rows']:.3f}) | {verdict(em['jain'], 0.95)} |")
        lost = sum(r.get("lost", 0) + r.get("failures", 0) for r in clients)
        lines += [f"| 0 lost in every scenario | {lost} | {'met' if lost == 0 else 'missed'} |", ""]
    lines += ["| scenario | client | batch | in flight | rows/s | requests/s | p50 ms | p99 ms | queue p99 | "
              "compute p99 | fair share rows/s | of fair | overloaded | retries | lost | CPU s |", "|" + "---|" * 16]
    for r in clients:
        fair = r.get("fair_rows_per_s")
        fair_cells = f"{fmt(fair)} | {100 * r['fair_fraction']:.0f}%" if fair else "- | -"
        lines.append(f"| {r['scenario']} | {r['label']} | {r['batch_rows']} | {r['concurrency']} | {r['rows_per_s']:.3g} | "
                     f"{r['requests_per_s']:.3g} | {r['latency_p50_ms']:.2f} | {r['latency_p99_ms']:.2f} | "
                     f"{r['queue_p99_ms']:.2f} | {r['compute_p99_ms']:.2f} | {fair_cells} | "
                     f"{r['overloaded']} | {r['retries']} | {r['lost'] + r['failures']} | "
                     f"{fmt(r['cpu_s']) if 'cpu_s' in r else '-'} |")
    lines.append("")
    if em and "clients_cpu_s" in em:
        lines += [f"CPU of the eight-client run (5 s counted, plus warm-up): the clients {em['clients_cpu_s']:.2f} "
                  f"core-seconds, the server {em['server_cpu_s']:.2f}, of the {os.cpu_count()} cores the host has.", ""]
    if figs and clients:
        fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
        mixed = [r for r in clients if r["scenario"] == "eight mixed"]
        if mixed:
            axes[0].bar([str(r["batch_rows"]) for r in mixed], [r.get("fair_fraction", 0) for r in mixed])
            axes[0].axhline(1.0, color="grey", lw=0.8, ls=":")
            axes[0].set_xlabel("client's batch rows")
            axes[0].set_ylabel("rows/s / max-min fair share")
            axes[0].set_title("Eight clients at once" + (f" (Jain {em['jain']:.3f})" if em else ""))
        names = [f"{r['label']}\n{r['scenario']}" for r in clients if not r["scenario"].endswith(" alone")
                 or r["label"] in ("greedy", "polite")]
        p99 = [r["latency_p99_ms"] for r in clients if not r["scenario"].endswith(" alone")
               or r["label"] in ("greedy", "polite")]
        axes[1].barh(names, p99)
        axes[1].axvline(10.0, color="red", lw=0.8, ls="--", label="10 ms")
        axes[1].set_xscale("log")
        axes[1].set_xlabel("p99 latency, ms")
        axes[1].tick_params(axis="y", labelsize=6)
        axes[1].legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(os.path.join(figs, "tenants.png"), dpi=110)
        plt.close(fig)
        lines += [f"![mixed tenants]({link('tenants.png')})", ""]
    return lines


def added_us(r):
    """What the Python client adds to a call: the difference of the mean call times, like for like
    (records before 2026-12-24 have only the medians, whose difference also counts the encoding)."""
    if "cpp_call_us" in r:
        return r["python_call_us"] - r["cpp_call_us"]
    return r["python_p50_us"] - r["cpp_p50_us"]


def python_section(records):
    """The Python package against the C++ code it wraps (bench/python_bench.py): the client at 64 and
    4096 rows per request, the environments' steps/s, and the three targets of issue 17."""
    run = next((r for r in records if r.get("kind") == "python_run"), {})
    clients = {r["rows"]: r for r in records if r.get("kind") == "python_client"}
    envs = [r for r in records if r.get("kind") == "python_env"]
    lines = ["## The Python package against C++", "",
             f"`bench/python_bench.py` (run {run.get('date', '?')}, load average {run.get('loadavg_1min', float('nan')):.2f} "
             "at its start): one closed-loop caller, one request in flight, through one `reward_server` (EVB rff 256 "
             "on Hopper): `evb.RewardClient.score` from Python against `reward_load --processes 1 --concurrency 1` "
             "(the C++ `RewardClient`); \"call\" is the mean time of a call, rows / (rows/s), the caller's whole "
             "cycle (its own checks, copies and encoding included), and \"added\" the difference of the two; the "
             "latencies are medians (the C++ client's samples start after it has encoded the request, Python's "
             "timing is the whole call: runs before 2026-12-24 compared those medians). Environment steps "
             "are Hopper with zero actions: `evb.envs.make` and `make_vec` called from Python against the same "
             "vector stepped by a C++ loop with no Python between steps.", ""]
    if clients or envs:
        lines += ["| target | measured | verdict |", "|---|---|---|"]
        big, small = clients.get(4096), clients.get(64)
        if big:
            f = big["python_rows_per_s"] / big["cpp_rows_per_s"]
            lines.append(f"| Python client at 4096 rows: >= 90% of the C++ client's rows/s | {100 * f:.0f}% | {verdict(f, 0.9)} |")
        for rows, r in sorted(clients.items()):
            added = added_us(r)
            lines.append(f"| Python client at {rows} rows: < 50 us added per request | {added:+.0f} us | "
                         f"{verdict(added, 50.0, False)} |")
        vec = [r for r in envs if r["what"] == "evb.envs.make_vec"]
        if vec:
            r = max(vec, key=lambda r: r["n"])
            f = r["python_steps_per_s"] / r["cpp_steps_per_s"]
            lines.append(f"| make_vec (n = {r['n']}): >= 90% of the C++ loop's steps/s | {100 * f:.0f}% | {verdict(f, 0.9)} |")
        lines.append("")
    if clients:
        lines += ["| rows/request | C++ client rows/s | Python client rows/s | Python / C++ | C++ call us | Python call us "
                  "| added us | C++ p50 us | Python p50 us |", "|---|---|---|---|---|---|---|---|---|"]
        for rows, r in sorted(clients.items()):
            calls = (f"{r['cpp_call_us']:.0f} | {r['python_call_us']:.0f}" if "cpp_call_us" in r else "- | -")
            lines.append(f"| {rows} | {r['cpp_rows_per_s']:.0f} | {r['python_rows_per_s']:.0f} | "
                         f"{100 * r['python_rows_per_s'] / r['cpp_rows_per_s']:.1f}% | {calls} | {added_us(r):+.0f} | "
                         f"{r['cpp_p50_us']:.0f} | {r['python_p50_us']:.0f} |")
        lines.append("")
    if envs:
        lines += ["| Hopper, zero actions | Python steps/s | the C++ loop | Python / C++ |", "|---|---|---|---|"]
        for r in envs:
            what = r["what"] + ("" if r["what"] == "evb.envs.make" else f", n = {r['n']}")
            lines.append(f"| {what} | {r['python_steps_per_s']:.0f} | {r['cpp_steps_per_s']:.0f} | "
                         f"{100 * r['python_steps_per_s'] / r['cpp_steps_per_s']:.1f}% |")
        lines.append("")
    return lines


def vector_math_runs(path):
    """bench/vector_math_bench's runs by function name: the median record of each (a single run's
    record without repetitions), or {"error": message} for one that failed; {} without the file."""
    if not path or not os.path.exists(path):
        return {}
    runs = {}
    for b in json.load(open(path)).get("benchmarks", []):
        if b.get("run_type") == "aggregate" and b.get("aggregate_name") != "median":
            continue
        if b.get("error_occurred"):
            runs[b.get("run_name", b["name"])] = {"error": b.get("error_message", "error")}
            continue
        runs[b.get("run_name", b["name"]).split("_median")[0]] = b
    return runs


def vector_math_medians(path):
    """values/s of each bench/vector_math_bench function that ran (median of the repetitions)."""
    return {name: r["items_per_second"] for name, r in vector_math_runs(path).items() if "error" not in r}


def kde_exp_bound_section(rate, exp_rates, brute, cores, big):
    """The exact KDE evaluates one exp per (query row, expert row) term: its rows/s against the rate
    at which the same core computes those exps alone (FastExp, bench/vector_math_bench.cc, one
    thread, times the threads), and what the 20x target over the float64 NumPy brute force needs."""
    pairs = (("BM_Score_Kde_Pca5Scott", "BM_Exp_FastExpF64", "float64"),
             ("BM_Score_Kde_Pca5ScottF32", "BM_Exp_FastExpF32", "float32"))
    rows = []
    for kernel, fn, precision in pairs:
        e = exp_rates.get(fn)
        for t in sorted({1, cores}):
            k = rate(kernel, big, t)
            if k and e:
                bound = t * e / FIT_ROWS
                rows.append(f"| `{kernel}` ({precision}) | {t} | {k:.3g} | {1e9 * t / (k * FIT_ROWS):.2f} | "
                            f"{e:.3g} | {bound:.3g} | {100 * k / bound:.0f}% |")
    if not rows:
        return []
    lines = ["## KDE against the rate of its exps alone", "",
             f"The exact KDE computes one exp for each of the {FIT_ROWS} expert rows per query row, besides "
             f"{KDE_COMPONENTS} differences and squares. The bound is the rows/s at which the threads would "
             "compute only those exps with the kernel's own vectorised `FastExp` (the one-thread rate of "
             "`bench/vector_math_bench.cc` above, times the threads, over the expert rows); the ns per term is "
             "a thread's time for one (query, expert) pair.", "",
             "| kernel | threads | kernel rows/s | ns per term, a thread | exp alone, values/s a thread | "
             "bound rows/s | kernel / bound |", "|---|---|---|---|---|---|---|"] + rows + [""]
    e64 = exp_rates.get("BM_Exp_FastExpF64")
    if brute and e64:
        need = 20 * brute
        lines += [f"20x the float64 NumPy brute force ({brute:.3g} rows/s at {cores} threads) is {need:.3g} rows/s: "
                  f"{100 * need / (cores * e64 / FIT_ROWS):.0f}% of the rate of the float64 exps alone, with no "
                  "time left for the distances.", ""]
    return lines


def vector_math_section(path):
    """cos and exp (bench/vector_math_bench.cc): the project's inline FastCos / FastExp against SLEEF's
    AVX2 functions and the C library, values/s on one thread (medians of the repetitions), with the
    error each one measured on the timed arguments."""
    runs = vector_math_runs(path)
    if not runs:
        return []
    lines = ["## Vectorised cos and exp", "",
             "`bench/vector_math_bench.cc`: 16384 arguments (cos: |x| <= 50, the random-feature phases; exp: "
             "[-40, 0], KDE's scaled distances), one thread, values/s; the error (absolute for cos, relative for "
             "exp) is measured against the long double function on the same arguments before timing. "
             "core/fast_math.h keeps its own functions where they are faster at the accuracy the kernels need.", "",
             "| function | project (inline) | SLEEF, 3.5 ULP | SLEEF, 1.0 ULP | C library | project / fastest SLEEF |",
             "|---|---|---|---|---|---|"]

    def cell(name):
        r = runs.get(name)
        if not r:
            return "-", None
        if "error" in r:
            return f"error: {r['error']}", None
        return f"{r['items_per_second']:.3g} (err {r.get('max_error', float('nan')):.1e})", r["items_per_second"]

    for label, fn, project, u35, u10, std in (
            ("cos, float64", "Cos", "FastCos", "SleefU35", "SleefU10", "Std"),
            ("cos, float32", "Cos", "FastCos", "SleefU35", "SleefU10", "Std"),
            ("exp, float64", "Exp", "FastExp", None, "SleefU10", "Std"),
            ("exp, float32", "Exp", "FastExp", None, "SleefU10", "Std")):
        width = "F32" if "float32" in label else "F64"
        cells = [cell(f"BM_{fn}_{v}{width}") if v else ("-", None) for v in (project, u35, u10, std)]
        if all(c[0] == "-" for c in cells):
            continue  # a run from before the function was benchmarked
        sleef = [c[1] for c in cells[1:3] if c[1]]
        ratio = f"{cells[0][1] / max(sleef):.2f}x" if cells[0][1] and sleef else "-"
        lines.append(f"| {label} | " + " | ".join(c[0] for c in cells) + f" | {ratio} |")
    lines.append("")
    return lines


def half_load_points(e2e):
    """The open-loop points at half the saturating load, grouped by (rows, processes): each group's
    runs (bench/e2e.py --half-repeats runs the point more than once) and the run of the median p99
    (for an even count, the lower middle run's record, with the median itself)."""
    groups = {}
    for r in e2e:
        if r.get("kind") == "open" and abs(r["load_fraction"] - 0.5) < 1e-9:
            groups.setdefault((r["batch_rows"], r["processes"]), []).append(r)
    out = []
    for (rows, processes), runs in sorted(groups.items()):
        runs.sort(key=lambda r: r["latency_p99_ms"])
        p99s = [r["latency_p99_ms"] for r in runs]
        out.append({"batch_rows": rows, "processes": processes, "runs": runs, "p99s": p99s,
                    "p99_median": statistics.median(p99s), "median_run": runs[(len(runs) - 1) // 2],
                    "offered": statistics.mean(r["offered_requests_per_s"] for r in runs)})
    return out


def half_load_measured(g):
    """'0.93 ms' for one run, else the median and every run's p99."""
    if len(g["p99s"]) == 1:
        return f"{g['p99_median']:.2f} ms"
    return (f"median {g['p99_median']:.2f} ms of {len(g['p99s'])} runs ("
            + ", ".join(f"{x:.2f}" for x in g["p99s"]) + ")")


def issue16_targets(rate, peer_rate, big, cores, half):
    """Issue 16's targets: EVB rff 256 in float32 (its default) against the same run's float32
    GEMM, the machine's FMA peak and NumPy in both precisions; KDE against both of its peers."""
    def ratio(a, b):
        return a / b if a and b else None

    r_evb = rate("BM_Score_Evb_Rff256", big, cores)
    r_evb64 = rate("BM_Score_Evb_Rff256F64", big, cores)
    g32 = rate("BM_Gemm_EvbShapeF32_256", big, cores)
    np64 = peer_rate(("sieve_rff256_numpy",), big, cores, "@openblas")
    np32 = peer_rate(("sieve_rff256_numpy_f32",), big, cores, "@openblas")
    rk = rate("BM_Score_Kde_Pca5Scott", big, cores)
    sk, brute = peer_rate(("kde_pca5_sklearn",), big, cores), peer_rate(("kde_pca5_numpy_brute",), big, cores)
    rk32, brute32 = rate("BM_Score_Kde_Pca5ScottF32", big, cores), peer_rate(("kde_pca5_numpy_brute_f32",), big, cores)
    rows = [
        ("EVB rff 256 (float32), batch 4096, all threads: >= 1.0x the same run's float32 dense GEMM of its main product",
         ratio(r_evb, g32), 1.0, "x"),
        ("EVB rff 256 (float32), batch 4096, all threads: >= 1M rows/s", r_evb, 1e6, " rows/s"),
        ("EVB rff 256 (float32): >= 5x NumPy on OpenBLAS in float64", ratio(r_evb, np64), 5.0, "x"),
        ("EVB rff 256 (float32): >= 2.5x NumPy on OpenBLAS in float32", ratio(r_evb, np32), 2.5, "x"),
        ("KDE on 5 PCs, batch 4096: >= 50x scikit-learn", ratio(rk, sk), 50.0, "x"),
        ("KDE on 5 PCs, batch 4096: >= 20x a vectorised NumPy brute force", ratio(rk, brute), 20.0, "x"),
        ("the same in float32 against the NumPy brute force in float32 (like for like)", ratio(rk32, brute32), 20.0, "x"),
    ]
    lines = ["## Targets (issue 16)", "", "| target | measured | verdict |", "|---|---|---|"]
    for what, value, target, unit in rows:
        shown = (f"{value:.3g}" + ("x" if unit == "x" else "")) if value is not None else "-"
        lines.append(f"| {what} | {shown} | {verdict(value, target, unit=unit)} |")
    for g in half:
        if g["batch_rows"] == 64 and g["processes"] == 8:
            lines.append(f"| 8 clients of 64-row requests at half the saturating load: p99 < 1 ms | "
                         f"{half_load_measured(g)} | "
                         f"{verdict(g['p99_median'], 1.0, higher_is_better=False, unit=' ms')} |")
    lines.append("")
    lines += [f"EVB rff 256 in float32 against float64 (batch {big}, all threads): "
              f"{fmt(ratio(r_evb, r_evb64))}x ({fmt(r_evb)} against {fmt(r_evb64)} rows/s).", ""]
    # the other estimators with float32 kernels (kde's brute-force path, red): the speed-up, same run
    for f32, f64, what in (("BM_Score_Kde_Pca5ScottF32", "BM_Score_Kde_Pca5Scott", "KDE on 5 PCs, Scott"),
                           ("BM_Score_Kde_CvF32", "BM_Score_Kde_Cv", "KDE, its defaults"),
                           ("BM_Score_RedF32", "BM_Score_Red", "RED, its defaults"),
                           ("BM_Score_Ntk_Inducing500F32", "BM_Score_Ntk_Inducing500", "NTK, 500 inducing points"),
                           ("BM_Score_Ntk_ExactF32", "BM_Score_Ntk_Exact", "NTK, exact")):
        a, b = rate(f32, big, cores), rate(f64, big, cores)
        if a and b:
            lines += [f"{what} in float32 against float64 (batch {big}, all threads): "
                      f"{fmt(ratio(a, b))}x ({fmt(a)} against {fmt(b)} rows/s).", ""]
    peaks = [(n, rate(f"BM_Limit_FmaPeak{n}", 0, t), t) for n in ("F32", "F64") for t in sorted({1, cores})]
    peaks = [(n, r, t) for n, r, t in peaks if r]
    if peaks:
        lines += ["The machine's multiply-add peak in the build's vector width (`BM_Limit_FmaPeakF32/F64`, 12 "
                  "independent FMA chains a thread), as flop/s: " +
                  ", ".join(f"{n[1:]}-bit {r / 1e9:.0f} GFLOP/s at {t} thread{'s' if t > 1 else ''}" for n, r, t in peaks)
                  + ".", ""]
    return lines


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--kernels", nargs="+", required=True, help="kernels_bench JSON files (merged)")
    p.add_argument("--fits", default=None)
    p.add_argument("--peers", nargs="+", required=True)
    p.add_argument("--e2e", default=None)
    p.add_argument("--tenants", default=None, help="bench/tenants.py output (mixed tenants on one server)")
    p.add_argument("--tenants-shared-reply", default=None,
                   help="bench/tenants.py --client-args '--reply-port 0' output (every client on the reply URL)")
    p.add_argument("--python", default=None, help="bench/python_bench.py output (the Python package)")
    p.add_argument("--vector-math", default=None, help="bench/vector_math_bench JSON (cos and exp)")
    p.add_argument("--out", required=True)
    p.add_argument("--figures", default=None)
    p.add_argument("--analysis", default=None)
    a = p.parse_args()
    cores = os.cpu_count() or 1
    kernels, context = {}, {}
    for path in a.kernels:
        k, c = load_bench(path, cores)
        kernels.update(k)
        context = context or c
    if not kernels:
        sys.exit(f"bench/report: error: no kernel results in {a.kernels}")
    fits = load_bench(a.fits, cores)[0] if a.fits else {}
    peer_rows = [r for r in load_jsonl(a.peers) if r.get("blas") != "mixed"]  # not a clean peer
    # a peer run on OpenBLAS is its own peer ("name@openblas"); without a suffix: NumPy's reference BLAS
    peers = {(r["peer"] + ("@openblas" if r.get("blas") == "openblas" else ""), r["batch"],
              r.get("threads") or cores): r["rows_per_s"] for r in peer_rows}
    blas_variants = sorted({"@openblas" if r.get("blas") == "openblas" else "" for r in peer_rows})
    e2e = load_jsonl([a.e2e]) if a.e2e else []
    tenants = load_jsonl([a.tenants]) if a.tenants and os.path.exists(a.tenants) else []
    tenants_shared = (load_jsonl([a.tenants_shared_reply])
                      if a.tenants_shared_reply and os.path.exists(a.tenants_shared_reply) else [])
    python = load_jsonl([a.python]) if a.python and os.path.exists(a.python) else []
    figs = a.figures
    if figs:
        os.makedirs(figs, exist_ok=True)
    link = (lambda f: os.path.relpath(os.path.join(figs, f), os.path.dirname(os.path.abspath(a.out)))) if figs else None

    def rate(name, rows, threads):
        r = kernels.get((name, rows, threads))
        return r.get("items_per_second") if r else None

    def peer_rate(names, batch, threads, suffix=None):
        """The peer's rows/s (stages in sequence: times add); suffix None: the fastest BLAS variant."""
        best = None
        for sfx in (blas_variants if suffix is None else [suffix]):
            parts = [peers.get((n + sfx, batch, threads)) for n in names]
            if any(x is None for x in parts):
                continue
            r = 1.0 / sum(1.0 / x for x in parts)
            best = r if best is None else max(best, r)
        return best

    bandwidth = {t: kernels[("BM_Limit_MemoryRead", 0, t)]["bytes_per_second"]
                 for t in {1, cores} if ("BM_Limit_MemoryRead", 0, t) in kernels}
    smoke = context.get("evb_smoke") == "1"
    lines = ["# Benchmark results", "",
             "Generated by `bench/report.py` from the output of `bench/run.sh` (kernels, peers, end to end). "
             f"Machine: {context.get('num_cpus', cores)} cores at {context.get('mhz_per_cpu', '?')} MHz "
             f"({context.get('host_name', '?')}); the project built {context.get('evb_build_type', '?')}; "
             f"run {context.get('date', '?')}. Rates are rows per second; kernel rates are medians of "
             "repetitions; \"threads all\" is every core."
             + (" **Smoke run (tiny inputs and budgets): the numbers mean nothing.**" if smoke else ""), "",
             "Commands: `bench/run.sh` runs `build/bin/kernels_bench --benchmark_repetitions=3 "
             "--benchmark_filter='BM_Score_|BM_Gemm_|BM_Limit_'` and `--benchmark_filter=BM_Fit_`, "
             "`bench/peers/peers.py all` at 1 and all threads with NumPy on the reference BLAS and on "
             "OpenBLAS (chosen by `LD_LIBRARY_PATH`), and `bench/e2e.py` (the server end to end), then this "
             "report; the outputs are in `results/bench/`.", ""]

    # ---- targets
    big = 4096
    t_evb_gemm = t_evb_np = t_kde = t_ij = None
    r_evb, g_evb = rate("BM_Score_Evb_Rff256", big, cores), rate("BM_Gemm_EvbShape256", big, cores)
    if r_evb and g_evb:
        t_evb_gemm = r_evb / g_evb
    pe = peer_rate(("sieve_rff256_numpy",), big, cores)
    if r_evb and pe:
        t_evb_np = r_evb / pe
    rk, pk = rate("BM_Score_Kde_Pca5Scott", big, cores), peer_rate(("kde_pca5_sklearn",), big, cores)
    if rk and pk:
        t_kde = rk / pk
    ri, pi = rate("BM_Score_Ij_Trees100", big, cores), peer_rate(("forest_ij_numpy",), big, cores)
    if ri and pi:
        t_ij = ri / pi
    closed = [r for r in e2e if r.get("kind") == "closed"]
    inproc = {}
    for r in e2e:
        if r.get("kind") == "inprocess":
            inproc[r["batch_rows"]] = max(inproc.get(r["batch_rows"], 0), r["rows_per_s"])
    eff8 = [(r["batch_rows"], r["rows_per_s"] / inproc[r["batch_rows"]]) for r in closed
            if r["processes"] == 8 and r["batch_rows"] >= 256 and inproc.get(r["batch_rows"])]
    half = half_load_points(e2e)
    lost = sum(r.get("lost", 0) + r.get("failures", 0) for r in e2e if r.get("kind") in ("closed", "open"))
    sent = sum(r.get("requests", 0) for r in e2e if r.get("kind") in ("closed", "open"))
    lines += ["## Targets (issue 6)", "", "| target | measured | verdict |", "|---|---|---|"]
    lines.append(f"| EVB rff 256, batch 4096, all threads: >= 70% of the same-shape GEMM | "
                 f"{fmt(100 * t_evb_gemm) + '%' if t_evb_gemm else '-'} | "
                 f"{verdict(100 * t_evb_gemm if t_evb_gemm else None, 70, unit=' points')} |")
    lines.append(f"| EVB rff 256, batch 4096: >= 30x NumPy | {fmt(t_evb_np) + 'x' if t_evb_np else '-'} | "
                 f"{verdict(t_evb_np, 30, unit='x')} |")
    lines.append(f"| KDE on 5 PCs of 4000 rows, batch 4096: >= 50x scikit-learn at equal accuracy | "
                 f"{fmt(t_kde) + 'x' if t_kde else '-'} | {verdict(t_kde, 50, unit='x')} |")
    lines.append(f"| IJ forest, batch 4096: >= 20x the forestci formula in NumPy on the same trees' predictions | "
                 f"{fmt(t_ij) + 'x' if t_ij else '-'} | {verdict(t_ij, 20, unit='x')} |")
    for b, e in sorted(eff8):
        lines.append(f"| server, 8 clients, batch {b}: >= 80% of in-process throughput | {100 * e:.0f}% | "
                     f"{verdict(100 * e, 80, unit=' points')} |")
    if not eff8:
        lines.append("| server, 8 clients, batches of 256+: >= 80% of in-process throughput | - | not measured |")
    for g in half:
        lines.append(f"| {g['batch_rows']}-row requests at half the saturating load ({g['offered']:.0f} "
                     f"requests/s from {g['processes']} processes): p99 < 2 ms | {half_load_measured(g)} | "
                     f"{verdict(g['p99_median'], 2.0, higher_is_better=False, unit=' ms')} |")
    if not half:
        lines.append("| 64-row requests at half the saturating load: p99 < 2 ms | - | not measured |")
    if e2e:
        lines.append(f"| nothing lost (every server run above) | {lost} of {sent} requests lost or failed | "
                     f"{'**met**' if lost == 0 else '**missed**'} |")
    lines.append("")
    lines += issue16_targets(rate, peer_rate, big, cores, half)
    lines += vector_math_section(a.vector_math)

    # ---- every kernel
    names = sorted({k[0] for k in kernels if k[0].startswith("BM_Score_")})
    batches = sorted({k[1] for k in kernels if k[0].startswith("BM_Score_")})
    for threads in sorted({1, cores}):
        lines += [f"## Scoring kernels, rows/s, {threads} thread{'s' if threads > 1 else ''}", "",
                  "| kernel | " + " | ".join(f"batch {b}" for b in batches) + " |",
                  "|---|" + "---|" * len(batches)]
        for n in names:
            lines.append(f"| `{n}` | " + " | ".join(fmt(rate(n, b, threads)) for b in batches) + " |")
        lines.append("")

    # ---- peers
    lines += ["## Project kernels against their peers", "",
              "| kernel | peer | batch | threads | project rows/s | peer rows/s | project / peer |",
              "|---|---|---|---|---|---|---|"]
    series = {}
    for kernel, peer_names, base_label in PAIRS:
        for sfx in blas_variants:
            label = base_label + (" (OpenBLAS)" if sfx else " (reference BLAS)")
            for (name, batch, threads), _ in sorted(kernels.items()):
                if name != kernel:
                    continue
                pr, kr = peer_rate(peer_names, batch, threads, sfx), rate(name, batch, threads)
                if pr is None or kr is None:
                    continue
                lines.append(f"| `{kernel}` | {label.split(': ')[1]} | {batch} | {threads} | {kr:.3g} | {pr:.3g} | "
                             f"{kr / pr:.1f}x |")
                series.setdefault((label, threads), []).append((batch, kr, pr))
    lines += ["", "Peers: `bench/peers/peers.py` (each checks its answer against a direct formula before it is "
              "timed) and records the BLAS NumPy called: Debian's default is the reference (netlib) BLAS; "
              "OpenBLAS (Debian's libopenblas0-pthread), what NumPy from PyPI ships, is measured as a peer of "
              "its own where the run has it, and the targets take the faster of the two. The KDE peer is scikit-learn's `KernelDensity` (kd_tree, rtol 1e-8); the project's "
              "`Kde_Pca5Scott` scores by the exact sum (no truncation; relative error of its exp < 1e-14), "
              "so it is at least as accurate. The forest peer's trees are scikit-learn's; its IJ formula "
              "is timed on their predictions, and the project's rate includes its own tree walks.", ""]
    if figs and series:
        fig, ax = plt.subplots(figsize=(7.5, 4.8))
        for (label, threads), pts in sorted(series.items()):
            pts.sort()
            line, = ax.plot([x[0] for x in pts], [x[1] for x in pts], marker="o",
                            label=f"{label.split(':')[0]} ({threads} thr): project")
            ax.plot([x[0] for x in pts], [x[2] for x in pts], marker="x", ls="--", color=line.get_color(),
                    label=f"{label.split(': ')[1]}")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("batch rows")
        ax.set_ylabel("rows/s")
        ax.set_title("Scoring throughput against batch size: project (solid) and peer (dashed)")
        ax.legend(fontsize=5.5, ncol=2)
        fig.tight_layout()
        fig.savefig(os.path.join(figs, "throughput_vs_batch.png"), dpi=110)
        plt.close(fig)
        lines += [f"![throughput against batch]({link('throughput_vs_batch.png')})", ""]

    # ---- limits
    lines += ["## EVB rff 256 against the dense GEMM of its main product", "",
              "| batch | threads | kernel rows/s | GEMM rows/s | fraction of the GEMM |", "|---|---|---|---|---|"]
    for (name, batch, threads), _ in sorted(kernels.items()):
        if name == "BM_Score_Evb_Rff256":
            g, k = rate("BM_Gemm_EvbShape256", batch, threads), rate(name, batch, threads)
            if g and k:
                lines.append(f"| {batch} | {threads} | {k:.3g} | {g:.3g} | {100 * k / g:.0f}% |")
    lines.append("")
    if bandwidth:
        lines += ["## KDE and the forest against a brute-force pass at memory bandwidth", "",
                  "Memory bandwidth (`BM_Limit_MemoryRead`, a sum over 256 MB): " +
                  ", ".join(f"{bw / 1e9:.1f} GB/s at {t} thread{'s' if t > 1 else ''}" for t, bw in
                            sorted(bandwidth.items())) +
                  ". The bound is the rows/s of a pass that reads, for every query row, what a brute-force "
                  "method reads, at that bandwidth; above 100% the kernel does better than streaming it.", "",
                  "| kernel | a brute-force pass reads per row | batch | threads | kernel rows/s | bound rows/s | "
                  "kernel / bound |", "|---|---|---|---|---|---|---|"]
        for name, (nbytes, what) in BRUTE_BYTES.items():
            for t, bw in sorted(bandwidth.items()):
                k = rate(name, big, t)
                if k:
                    bound = bw / nbytes
                    lines.append(f"| `{name}` | {what} | {big} | {t} | {k:.3g} | {bound:.3g} | {100 * k / bound:.0f}% |")
        lines.append("")
    lines += kde_exp_bound_section(rate, vector_math_medians(a.vector_math),
                                   peer_rate(("kde_pca5_numpy_brute",), big, cores), cores, big)

    # ---- fits
    if fits:
        fit_names = sorted({k[0] for k in fits})
        ns = sorted({k[1] for k in fits})
        lines += ["## Fitting time (seconds) against expert rows N", "",
                  "| estimator | " + " | ".join(f"N={n}" for n in ns) + " |", "|---|" + "---|" * len(ns)]
        for n_ in fit_names:
            cells = []
            for n in ns:
                r = next((v for (nm, rows, _), v in fits.items() if nm == n_ and rows == n), None)
                cells.append(fmt(r["real_time"] / 1e3) if r and r.get("time_unit") == "ms" else
                             fmt(r["real_time"]) if r else "-")
            lines.append(f"| `{n_}` | " + " | ".join(cells) + " |")
        lines += ["", "Resampled Hopper expert rows with noise (`kernels_bench`); all threads. Exact NTK stops at "
                  "4000 rows (N^3), KDE and RED at 16000.", ""]

    # ---- end to end
    if closed:
        lines += ["## Through the server (closed loop)", "",
                  "`reward_load --processes W --concurrency 2` against one `reward_server` holding the EVB rff "
                  "model; in-process: the same batches scored in one process (the better of 1 and all threads). "
                  "Latency is first send to accepted reply; queue and compute are the server's own figures (queue "
                  "from the request's arrival in the server's socket, so a wait there for the server to read it "
                  "is queue), transport the rest.", "",
                  "| W | batch | rows/s | requests/s | in-process rows/s | server / in-process | p50 ms | p90 ms | "
                  "p99 ms | max ms | queue p50 | compute p50 | transport p50 | transport p99 | retries | "
                  "overloaded | lost | server RSS MB |", "|" + "---|" * 18]
        for r in sorted(closed, key=lambda r: (r["batch_rows"], r["processes"])):
            ip = inproc.get(r["batch_rows"])
            ratio = f"{100 * r['rows_per_s'] / ip:.0f}%" if ip else "-"
            lines.append(f"| {r['processes']} | {r['batch_rows']} | {r['rows_per_s']:.3g} | {r['requests_per_s']:.3g} | "
                         f"{fmt(ip)} | {ratio} | ")
            lines[-1] += (f"{r['latency_p50_ms']:.2f} | {r['latency_p90_ms']:.2f} | {r['latency_p99_ms']:.2f} | "
                          f"{r['latency_max_ms']:.1f} | {r['queue_p50_ms']:.3f} | {r['compute_p50_ms']:.3f} | "
                          f"{r['transport_p50_ms']:.3f} | {r['transport_p99_ms']:.2f} | {r['retries']} | "
                          f"{r['overloaded']} | {r['lost'] + r['failures']} | {r.get('server_rss_peak_mb', 0):.0f} |")
        lines.append("")
        if figs:
            fig, ax = plt.subplots(figsize=(7, 4.5))
            for w in sorted({r["processes"] for r in closed}):
                pts = sorted((r["batch_rows"], r["rows_per_s"]) for r in closed if r["processes"] == w)
                ax.plot([x[0] for x in pts], [x[1] for x in pts], marker="o", label=f"server, {w} clients")
            pts = sorted(inproc.items())
            ax.plot([x[0] for x in pts], [x[1] for x in pts], "k--", marker="x", label="in process")
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel("batch rows")
            ax.set_ylabel("rows/s")
            ax.set_title("Server throughput against batch size and clients")
            ax.legend(fontsize=7)
            fig.tight_layout()
            fig.savefig(os.path.join(figs, "server_throughput.png"), dpi=110)
            plt.close(fig)
            lines += [f"![server throughput]({link('server_throughput.png')})", ""]
    opened = sorted([r for r in e2e if r.get("kind") == "open"], key=lambda r: r["load_fraction"])
    if opened:
        r0 = opened[0]
        lines += ["## Latency against load (open loop)", "",
                  f"{r0['batch_rows']}-row requests from {r0['processes']} processes (4 in flight each) on a fixed "
                  f"schedule at fractions of the closed-loop saturation ({r0['saturation_requests_per_s']:.0f} "
                  "requests/s with 2 in flight each).", "",
                  "| load | offered requests/s | achieved | p50 ms | p90 ms | p99 ms | max ms | queue p99 | "
                  "compute p99 | transport p99 | of it, reply wait p99 | late sends | overloaded | lost |",
                  "|" + "---|" * 14]
        repeats = {}
        for r in opened:
            repeats[r["load_fraction"]] = repeats.get(r["load_fraction"], 0) + 1
        for r in opened:
            load = f"{r['load_fraction']:.2f}"
            if repeats[r["load_fraction"]] > 1:
                load += f" (run {r.get('repeat', 0) + 1})"
            # the reply's wait in the client's port (reward_load's reply_wait; older runs lack it)
            wait = f"{r['reply_wait_p99_ms']:.2f}" if r.get("reply_wait_known") else "-"
            lines.append(f"| {load} | {r['offered_requests_per_s']:.0f} | {r['requests_per_s']:.0f} | "
                         f"{r['latency_p50_ms']:.2f} | {r['latency_p90_ms']:.2f} | {r['latency_p99_ms']:.2f} | "
                         f"{r['latency_max_ms']:.1f} | {r['queue_p99_ms']:.2f} | {r['compute_p99_ms']:.2f} | "
                         f"{r['transport_p99_ms']:.2f} | {wait} | {r['late']} | {r['overloaded']} | "
                         f"{r['lost'] + r['failures']} |")
        lines += ["", "The reply wait is the part of the transport a reply spent in the client's own reply port "
                  "(kernel receipt to the client thread's read): the client host's scheduling of the client, "
                  "not the server or the network."
                  + (" The half-load point runs several times, one run after another; the targets take the median "
                     "of their p99s and the figure shows the run of that median." if any(
                         n > 1 for n in repeats.values()) else ""), ""]
        if figs:
            # one run a load: at a repeated load, the run of the median p99
            median_runs = {g["median_run"]["load_fraction"]: g["median_run"] for g in half
                           if g["batch_rows"] == r0["batch_rows"] and g["processes"] == r0["processes"]}
            opened = [r for r in opened if repeats[r["load_fraction"]] == 1] + list(median_runs.values())
            opened.sort(key=lambda r: r["load_fraction"])
            fig, ax = plt.subplots(figsize=(7, 4.5))
            x = [r["offered_requests_per_s"] for r in opened]
            for key, style in [("latency_p50_ms", "o-"), ("latency_p90_ms", "s-"), ("latency_p99_ms", "^-"),
                               ("transport_p99_ms", "x--"), ("compute_p99_ms", "d--")]:
                ax.plot(x, [r[key] for r in opened], style, label=key.replace("_ms", "").replace("_", " "))
            ax.axhline(2.0, color="grey", lw=0.8, ls=":", label="2 ms")
            ax.set_yscale("log")
            ax.set_xlabel("offered requests/s")
            ax.set_ylabel("ms")
            ax.set_title(f"Latency against load, {r0['batch_rows']}-row requests")
            ax.legend(fontsize=7)
            fig.tight_layout()
            fig.savefig(os.path.join(figs, "latency_vs_load.png"), dpi=110)
            plt.close(fig)
            lines += [f"![latency against load]({link('latency_vs_load.png')})", ""]
    rollout = [r for r in e2e if r.get("kind") == "rollout"]
    if rollout:
        lines += ["## Rollout throughput: rewards from the server against rewards computed locally", "",
                  f"`rollout_bench`: {rollout[0]['steps_per_round']} Hopper steps a round with the "
                  f"{rollout[0]['actor']} policy, then the learned reward of every row; {rollout[0]['rounds']} rounds "
                  "a mode, the modes alternating on the same seeds.", "",
                  "| rewards | env steps/s | median round | collecting only | reward ms / round | collect ms / round |",
                  "|---|---|---|---|---|---|"]
        for r in rollout:
            lines.append(f"| {r['mode']} | {r['env_steps_per_s']:.0f} | {r['median_round_steps_per_s']:.0f} | "
                         f"{r['collect_steps_per_s']:.0f} | {r['score_ms_per_round']:.1f} | "
                         f"{r['collect_ms_per_round']:.0f} |")
        by = {r["mode"]: r for r in rollout}
        if "local" in by and "server" in by:
            lines += ["", f"With the server's rewards a worker runs at "
                      f"{100 * by['server']['env_steps_per_s'] / by['local']['env_steps_per_s']:.0f}% of its "
                      "speed with local rewards."]
        lines.append("")
    server = [r for r in e2e if r.get("kind") == "server"]
    if server:
        s = server[0]
        lines += ["## The server after the run", "",
                  f"{s['requests']} requests, {s['replies_ok']} answered OK, {s['rows']} rows in {s['batches']} "
                  f"batches (mean {s['mean_batch_rows']:.0f} rows), {s['rejected_overloaded']} rejected as overloaded, "
                  f"{s['duplicate_requests']} duplicates ignored, {s['decode_errors'] + s['bad_request'] + s['internal_errors']} "
                  f"errors; peak resident memory {s['rss_peak_mb']:.0f} MB. The server ran "
                  + (f"under `{s['server_prefix']}`." if s.get("server_prefix") else "at the clients' priority."),
                  ""]

    # ---- mixed tenants (bench/tenants.py)
    if tenants:
        lines += tenant_section(tenants, figs, link)
        if tenants_shared:
            lines += tenant_compare_section(tenants, tenants_shared)
    # ---- the Python package (bench/python_bench.py)
    if python:
        lines += python_section(python)

    if a.analysis and os.path.exists(a.analysis):
        with open(a.analysis) as f:
            lines += [f.read().rstrip(), ""]
    text = "\n".join(lines) + "\n"
    with open(a.out + ".tmp", "w") as f:
        f.write(text)
    os.replace(a.out + ".tmp", a.out)
    print(f"bench/report: {len(kernels)} kernel results, {len(peers)} peer results, {len(e2e)} end-to-end "
          f"records; wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
