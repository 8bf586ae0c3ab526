#!/usr/bin/env bash
# Longer fuzz runs with libFuzzer (clang, AddressSanitizer + UBSan): builds the harnesses of
# tests/fuzz/ in build-fuzz/ and runs each for S seconds, starting from the committed corpus.
# New inputs that reach new code go to results/fuzz/<harness>/corpus (merge the useful ones into
# tests/fuzz/corpus/ by hand); crashes to results/fuzz/<harness>/ (each becomes a regression
# input in tests/fuzz/corpus/). ctest runs the same harnesses over the corpus without libFuzzer.
# Usage: scripts/fuzz.sh [--seconds S] [--harness request_fuzz|model_file_fuzz]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
seconds=60
harnesses="request_fuzz model_file_fuzz"
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds=$2; shift 2 ;;
    --harness) harnesses=$2; shift 2 ;;
    *) echo "fuzz.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
command -v clang++ > /dev/null || { echo "fuzz.sh: needs clang (apt-get install clang)" >&2; exit 2; }
build=$root/build-fuzz
CC=clang CXX=clang++ cmake -S "$root" -B "$build" -DEVB_FUZZ=ON -DEVB_BUILD_BENCH=OFF \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo > /dev/null
cmake --build "$build" -j"$(nproc)" --target $harnesses
for h in $harnesses; do
  corpus_name=${h%_fuzz}
  out=$root/results/fuzz/$h
  mkdir -p "$out/corpus"
  echo "== $h for $seconds s (crashes, if any, in $out)"
  "$build/tests/fuzz/$h" -max_total_time="$seconds" -artifact_prefix="$out/" -print_final_stats=1 \
    -rss_limit_mb=2048 "$out/corpus" "$root/tests/fuzz/corpus/$corpus_name" 2>&1 | tail -12
done
