#!/usr/bin/python3
"""The same scoring kernels built for two instruction sets, side by side.

    /usr/bin/python3 bench/isa_compare.py --base build-avx2 --new build [--out results/bench/isa]
        [--filter REGEX] [--min-time 0.3]

Runs kernels_bench of both build trees on the same benchmarks, one after the other (run it on a
quiet machine: nothing else scoring or compiling), and writes OUT/BASE.json, OUT/NEW.json (Google
Benchmark's JSON) and OUT/isa_compare.md, a table of rows/s in each build and their ratio. Make the
base tree with `EVB_BUILD_DIR=build-avx2 scripts/build.sh -DEVB_AVX512=OFF`; the default build uses
AVX-512 where the CPU has it. Each tree's instruction set is read from its compile flags.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFAULT_FILTER = (r"BM_Score_(Evb_Rff256|Evb_Rff256F64|Evb_Rff1024|Evb_PaperLinear|Ntk_Inducing500|Kde_Pca5Scott|"
                  r"Ij_Trees100|Red)/rows:(1|16|4096)/threads:0|BM_Gemm_EvbShape(F32_)?256/.*threads:0|BM_Limit_Fma")


def instruction_set(build):
    """What the tree's core library is compiled for, from its compile flags."""
    flags = os.path.join(build, "core", "CMakeFiles", "evb_core.dir", "flags.make")
    if not os.path.exists(flags):
        sys.exit(f"isa_compare: {build} is not a configured build tree (no {flags})")
    text = open(flags).read()
    if "-march=native" not in text:
        return "x86-64"
    return "native, AVX-512 off" if "-mno-avx512f" in text else "native with AVX-512"


def run(build, flt, min_time, out_path):
    binary = os.path.join(build, "bin", "kernels_bench")
    if not os.access(binary, os.X_OK):
        sys.exit(f"isa_compare: {binary} is not built (cmake --build {build} --target kernels_bench)")
    fd, tmp = tempfile.mkstemp(dir=os.path.dirname(out_path), suffix=".tmp")
    os.close(fd)
    print(f"isa_compare: {binary} ...", file=sys.stderr, flush=True)
    subprocess.run([binary, f"--benchmark_filter={flt}", f"--benchmark_min_time={min_time}",
                    "--benchmark_format=json", f"--benchmark_out={tmp}"], check=True, stdout=subprocess.DEVNULL)
    os.replace(tmp, out_path)
    return {b["name"]: b for b in json.load(open(out_path))["benchmarks"] if b.get("run_type") != "aggregate"}


def rate(b):
    return b.get("items_per_second", 0.0)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--base", required=True, help="the reference build tree (e.g. AVX2)")
    p.add_argument("--new", required=True, help="the build tree compared against it")
    p.add_argument("--out", default=os.path.join(ROOT, "results", "bench", "isa"))
    p.add_argument("--filter", default=DEFAULT_FILTER)
    p.add_argument("--min-time", default="0.3")
    a = p.parse_args()
    os.makedirs(a.out, exist_ok=True)
    isa_base, isa_new = instruction_set(a.base), instruction_set(a.new)
    base = run(a.base, a.filter, a.min_time, os.path.join(a.out, "base.json"))
    new = run(a.new, a.filter, a.min_time, os.path.join(a.out, "new.json"))
    lines = [f"Rows/s (flop/s for `BM_Limit_Fma*`, all threads) of `{a.base}` ({isa_base}) and `{a.new}` "
             f"({isa_new}); `bench/isa_compare.py --base {a.base} --new {a.new}`.", "",
             f"| benchmark | {isa_base} | {isa_new} | ratio |", "|---|---|---|---|"]
    for name in sorted(set(base) & set(new)):
        rb, rn = rate(base[name]), rate(new[name])
        ratio = f"{rn / rb:.2f}x" if rb > 0 else "-"
        lines.append(f"| `{name.replace('/real_time', '')}` | {rb:.3g} | {rn:.3g} | {ratio} |")
    missing = sorted(set(base) ^ set(new))
    if missing:
        lines += ["", "In one build only: " + ", ".join(f"`{m}`" for m in missing)]
    fd, tmp = tempfile.mkstemp(dir=a.out, suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        f.write("\n".join(lines) + "\n")
    os.replace(tmp, os.path.join(a.out, "isa_compare.md"))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
