#!/usr/bin/env bash
# The README's test command: install what is missing, build (warnings are errors), run ctest.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/build.sh" -DEVB_WERROR=ON
cd "${EVB_BUILD_DIR:-$root/build}"
ctest --output-on-failure -j"$(nproc)" "$@"
