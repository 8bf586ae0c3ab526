#!/usr/bin/env bash
# The README's test command (and CI's): install what is missing, build (warnings are errors), run
# ctest; then the suite again under the sanitizers (scripts/sanitize.sh: ASan + UBSan on every test,
# TSan on the concurrent ones), each in its own build tree. Prints each stage's time and, at the
# end, ccache's hit counts (how much of the build the cache saved).
#   EVB_SANITIZERS=0   skip the sanitizer runs (a quick local check)
#   extra arguments    go to the main ctest run (e.g. -R Kde); the sanitizer runs are then skipped
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
start=$SECONDS
# ccache's counters from here on, so the closing line counts this run's hits only
if command -v ccache > /dev/null; then ccache --zero-stats > /dev/null 2>&1 || true; fi
"$root/scripts/build.sh" -DEVB_WERROR=ON
built=$SECONDS
echo "== run_tests.sh: main build $((built - start)) s"
(cd "${EVB_BUILD_DIR:-$root/build}" && ctest --output-on-failure -j"$(nproc)" "$@")
echo "== run_tests.sh: main ctest $((SECONDS - built)) s"
if [ "${EVB_SANITIZERS:-1}" != 0 ] && [ $# -eq 0 ]; then
  "$root/scripts/sanitize.sh" asan tsan
else
  echo "run_tests.sh: sanitizer runs skipped (EVB_SANITIZERS=0 or a ctest filter given)"
fi
echo "== run_tests.sh: all stages $((SECONDS - start)) s"
if command -v ccache > /dev/null; then ccache --show-stats 2>/dev/null | grep -iE "hits|misses|cache size" || true; fi
