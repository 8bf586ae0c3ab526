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
for kind in $kinds; do
  case "$kind" in
    asan) san=address,undefined; filter="" ;;
    tsan) san=thread; filter="RewardServer|RewardClient|ShardedClient|Batcher|RolloutWorker|RoundTrip|FaultRelay|Auth" ;;
    *) echo "sanitize.sh: unknown kind $kind (asan or tsan)" >&2; exit 2 ;;
  esac
  build=$root/build-$kind
  start=$SECONDS
  echo "== sanitize.sh: building $build ($san)"
  cmake -S "$root" -B "$build" -DEVB_SANITIZE="$san" -DEVB_BUILD_BENCH=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo > /dev/null
  cmake --build "$build" -j"$(nproc)"
  echo "== ctest under $san"
  # TSan: suppressions for oneTBB, LCM and GLib internals (uninstrumented libraries; tests/tsan.supp)
  export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 ASAN_OPTIONS=detect_leaks=1 \
    TSAN_OPTIONS="halt_on_error=1 suppressions=$root/tests/tsan.supp"
  (cd "$build" && if [ -n "$filter" ]; then ctest --output-on-failure -j"$(nproc)" -R "$filter"; \
   else ctest --output-on-failure -j"$(nproc)"; fi)
  echo "== sanitize.sh: $kind passed ($((SECONDS - start)) s with the build)"
done
