#!/usr/bin/env bash
# The test suite under sanitizers, each in its own build directory (build-asan, build-tsan):
#   address,undefined  every test (UBSan reports are fatal)
#   thread             the concurrent server, client, relay, auth and worker tests, with oneTBB
#                      capped at one thread (tests/support/tsan_serial_tbb.cc: Debian's TBB is not
#                      instrumented, so its joins are invisible to TSan)
# Usage: scripts/sanitize.sh [asan|tsan]...   (default: both)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
kinds=${*:-asan tsan}
"$root/scripts/install_deps.sh"
export CCACHE_BASEDIR=${CCACHE_BASEDIR:-$root} CCACHE_NOHASHDIR=${CCACHE_NOHASHDIR:-1}
main_build=${EVB_BUILD_DIR:-$root/build}
for kind in $kinds; do
  case "$kind" in
    asan) san=address,undefined; filter="" ;;
    tsan) san=thread; filter="RewardServer|RewardClient|ShardedClient|Batcher|Scheduler|TenantsServer|RolloutWorker|RoundTrip|FaultRelay|Auth" ;;
    *) echo "sanitize.sh: unknown kind $kind (asan or tsan)" >&2; exit 2 ;;
  esac
  build=$root/build-$kind
  start=$SECONDS
  echo "== sanitize.sh: building $build ($san)"
  # -g1 (line tables and function names, enough for the reports): core/estimators/ij_forest.cc
  # under ASan compiles in 29 s against 44 s at RelWithDebInfo's -O2 -g. Not -O1 (19 s): without
  # -O2's contraction into FMA, FastExp misses its 1e-14 bound (fast_math_test: 6.5e-14)
  cmake -S "$root" -B "$build" -DEVB_SANITIZE="$san" -DEVB_BUILD_BENCH=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g1 -DNDEBUG" > /dev/null
  if [ -n "$filter" ] && [ -f "$main_build/CTestTestfile.cmake" ]; then
    # only the test binaries whose tests the filter selects (as the main build's ctest lists
    # them), and what they depend on; the programs they start come through add_dependencies
    targets=$(cd "$main_build" && ctest -N --show-only=json-v1 -R "$filter" | /usr/bin/python3 -c '
import json, os, sys
names = {os.path.basename(t["command"][0]) for t in json.load(sys.stdin)["tests"] if t.get("command")}
print(" ".join(sorted(names)))')
    echo "== sanitize.sh: building only $targets"
    # shellcheck disable=SC2086
    cmake --build "$build" -j"$(nproc)" --target $targets
  else
    cmake --build "$build" -j"$(nproc)"
  fi
  # GCC 12's TSan runtime cannot run with more than 28 bits of mmap randomisation (newer kernels'
  # default is 32): it dies at start-up with "unexpected memory mapping" before any test runs.
  # That is the machine, not the code: say so and skip the stage rather than fail it.
  if [ "$kind" = tsan ]; then
    probe_out=$("$build/tests/auth_test" --gtest_list_tests 2>&1) || true
    if grep -q "unexpected memory mapping" <<<"$probe_out"; then
      echo "== sanitize.sh: tsan SKIPPED: this kernel's mmap randomisation ($(cat /proc/sys/vm/mmap_rnd_bits 2>/dev/null) bits)" \
           "is too high for GCC's TSan runtime; 'sysctl vm.mmap_rnd_bits=28' (root) lets it run"
      continue
    fi
  fi
  echo "== ctest under $san"
  # TSan: suppressions for oneTBB, LCM and GLib internals (uninstrumented libraries; tests/tsan.supp);
  # LSan: one for oneTBB's observer proxies (tests/lsan.supp)
  export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 ASAN_OPTIONS=detect_leaks=1 \
    LSAN_OPTIONS="suppressions=$root/tests/lsan.supp" \
    TSAN_OPTIONS="halt_on_error=1 suppressions=$root/tests/tsan.supp"
  (cd "$build" && if [ -n "$filter" ]; then ctest --output-on-failure -j"$(nproc)" -R "$filter"; \
   else ctest --output-on-failure -j"$(nproc)"; fi)
  echo "== sanitize.sh: $kind passed ($((SECONDS - start)) s with the build)"
done
