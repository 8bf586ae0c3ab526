#!/bin/bash
# The benchmark run behind bench/RESULTS.md: every scoring kernel with its GEMM and memory limits
# (Google Benchmark, medians of 3), fitting times, the NumPy/scikit-learn peers at 1 and all
# threads, the server end to end (bench/e2e.py), then the report. Run it on a quiet machine (stop
# long jobs first: the imitation grid resumes afterwards), then the Python package against C++
# (bench/python_bench.py, when build/python holds the module). About 30-40 minutes on 2 cores.
#
#   bench/run.sh [--smoke] [--out DIR] [--build DIR]     (default DIR: results/bench, build)
#
# --smoke: tiny inputs and time budgets (ctest bench_report_smoke); the numbers mean nothing.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
out=$root/results/bench smoke=0 build=$root/build
while [ $# -gt 0 ]; do
  case "$1" in
    --smoke) smoke=1; shift ;;
    --out) out=$2; shift 2 ;;
    --build) build=$2; shift 2 ;;
    *) echo "run.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
mkdir -p "$out"
cores=$(nproc)
if [ $smoke = 1 ]; then
  kb_args=(--smoke --benchmark_min_time=0.001)
  score_filter='BM_Score_(Evb_Rff256|Kde_Pca5Scott|Ij_Trees100|Red)/|BM_Gemm_EvbShape(F32_)?256|BM_Limit'
  fit_filter='BM_Fit_Evb_Rff256'
  peer_args=(--rows 500 --batches 1,16 --repeats 1)
  e2e_args=(--smoke)
  py_args=(--seconds 0.3 --env-steps 400)
else
  kb_args=(--benchmark_repetitions=3 --benchmark_report_aggregates_only=true)
  score_filter='BM_Score_|BM_Gemm_|BM_Limit_'
  fit_filter='BM_Fit_'
  peer_args=(--batches 1,16,256,4096,65536 --repeats 5)
  e2e_args=()
  py_args=()
fi
echo "== kernels ($cores cores)"
"$build/bin/kernels_bench" "${kb_args[@]}" --benchmark_filter="$score_filter" --benchmark_format=json \
  --benchmark_out="$out/kernels.json" > /dev/null
echo "== cos and exp (the project's, SLEEF's, the C library's)"
"$build/bin/vector_math_bench" $([ $smoke = 1 ] && echo --benchmark_min_time=0.001) \
  $([ $smoke = 0 ] && echo --benchmark_repetitions=3 --benchmark_report_aggregates_only=true) \
  --benchmark_format=json --benchmark_out="$out/vector_math.json" > /dev/null
echo "== fitting times"
"$build/bin/kernels_bench" $([ $smoke = 1 ] && echo --smoke) --benchmark_filter="$fit_filter" \
  --benchmark_format=json --benchmark_out="$out/fits.json" > /dev/null
# NumPy's BLAS and LAPACK chosen by the loader path, whatever Debian's alternatives point to: the
# reference ones (libblas3, liblapack3) and, when installed, OpenBLAS (libopenblas0-pthread; what
# NumPy from PyPI ships). peers.py records what was loaded ("mixed" if both: not a clean peer).
libdir=/usr/lib/x86_64-linux-gnu
rm -f "$out"/peers_*.jsonl
for blas in blas openblas-pthread; do
  [ -e "$libdir/$blas/libblas.so.3" ] || { echo "== peers: no $libdir/$blas/libblas.so.3, skipped"; continue; }
  path=$libdir/$blas
  [ $blas = blas ] && path=$libdir/blas:$libdir/lapack
  for t in 1 "$cores"; do
    echo "== peers ($blas), $t thread(s)"
    LD_LIBRARY_PATH=$path OPENBLAS_NUM_THREADS=$t OMP_NUM_THREADS=$t /usr/bin/python3 \
      "$root/bench/peers/peers.py" all --data "$root/data" "${peer_args[@]}" > "$out/peers_${blas}_t$t.jsonl"
  done
done
# the server as deploy/ runs it: at nice -10 (systemd's Nice=-10, docs/server.md "Threads and
# priorities"), which needs root; otherwise at the clients' priority, and the report says which
prefix=()
[ "$(id -u)" = 0 ] && prefix=(--server-prefix "nice -n -10")
echo "== end to end${prefix:+ (server at nice -10)}"
/usr/bin/python3 "$root/bench/e2e.py" --build "$build" --out "$out" "${prefix[@]}" "${e2e_args[@]}"
echo "== mixed tenants"
/usr/bin/python3 "$root/bench/tenants.py" --build "$build" --out "$out" "${e2e_args[@]}"
echo "== mixed tenants, every client on the shared reply URL"
/usr/bin/python3 "$root/bench/tenants.py" --build "$build" --out "$out" --client-args "--reply-port 0" \
  --tag shared-reply "${e2e_args[@]}"
rm -f "$out/python.jsonl"
if [ -f "$build/python/evb/__init__.py" ] || ls "$build"/python/evb*.so > /dev/null 2>&1; then
  echo "== the Python package against C++"
  /usr/bin/python3 "$root/bench/python_bench.py" --build "$build" --out "$out" "${py_args[@]}"
else
  echo "== the Python package: no module in $build/python (built without pybind11), skipped"
fi
/usr/bin/python3 "$root/bench/report.py" --kernels "$out/kernels.json" --fits "$out/fits.json" \
  --peers "$out"/peers_*.jsonl --e2e "$out/e2e.jsonl" --tenants "$out/tenants.jsonl" \
  --tenants-shared-reply "$out/tenants-shared-reply.jsonl" --python "$out/python.jsonl" \
  --vector-math "$out/vector_math.json" --out "${RESULTS_MD:-$root/bench/RESULTS.md}" \
  --figures "${FIGURES:-$root/bench/figures}" --analysis "$root/bench/analysis.md"
