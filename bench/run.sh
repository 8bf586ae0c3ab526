#!/bin/bash
# The benchmark run behind bench/RESULTS.md: kernels (Google Benchmark), the NumPy/scikit-learn
# peers at 1 and all threads, then the report. Run it on a quiet machine (stop long jobs first:
# the imitation grid resumes afterwards).
#
#   bench/run.sh [--smoke] [--out DIR]      (default DIR: results/bench)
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
filter='BM_Score_(Evb_Rff256|Kde_Pca5Scott|Ij_Trees100|Red)|BM_Gemm_EvbShape256'
if [ $smoke = 1 ]; then
  kb_args=(--smoke --benchmark_min_time=0.001)
  peer_args=(--rows 500 --batches 1,16 --repeats 1)
else
  kb_args=(--benchmark_repetitions=3 --benchmark_report_aggregates_only=true)
  peer_args=(--batches 1,16,256,4096,65536 --repeats 5)
fi
echo "== kernels ($cores cores)"
"$build/bench/kernels_bench" "${kb_args[@]}" --benchmark_filter="$filter" --benchmark_format=json \
  --benchmark_out="$out/kernels.json" > /dev/null
for t in 1 "$cores"; do
  echo "== peers, $t thread(s)"
  OPENBLAS_NUM_THREADS=$t OMP_NUM_THREADS=$t /usr/bin/python3 "$root/bench/peers/peers.py" all \
    --data "$root/data" "${peer_args[@]}" > "$out/peers_t$t.jsonl"
done
/usr/bin/python3 "$root/bench/report.py" --kernels "$out/kernels.json" --peers "$out"/peers_t*.jsonl \
  --out "${RESULTS_MD:-$root/bench/RESULTS.md}" --figures "$out"
