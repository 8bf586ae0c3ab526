#!/usr/bin/env bash
# The README's test command (and CI's): install what is missing, build (warnings are errors), run
# ctest; then the suite again under the sanitizers (scripts/sanitize.sh: ASan + UBSan on every test,
# TSan on the concurrent ones), each in its own build tree.
#   EVB_SANITIZERS=0   skip the sanitizer runs (a quick local check)
#   extra arguments    go to the main ctest run (e.g. -R Kde); the sanitizer runs are then skipped
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/build.sh" -DEVB_WERROR=ON
(cd "${EVB_BUILD_DIR:-$root/build}" && ctest --output-on-failure -j"$(nproc)" "$@")
if [ "${EVB_SANITIZERS:-1}" != 0 ] && [ $# -eq 0 ]; then
  "$root/scripts/sanitize.sh" asan tsan
else
  echo "run_tests.sh: sanitizer runs skipped (EVB_SANITIZERS=0 or a ctest filter given)"
fi
