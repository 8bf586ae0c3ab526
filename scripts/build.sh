#!/usr/bin/env bash
# Installs missing dependencies, configures and builds EVB into build/ (Release).
# Usage: scripts/build.sh [extra cmake -D options]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/install_deps.sh"
# ccache (CMakeLists.txt uses it when installed): paths under the tree are hashed relative to it,
# so another clone or build directory hits the same cache (kept in ~/.cache/ccache)
export CCACHE_BASEDIR=${CCACHE_BASEDIR:-$root} CCACHE_NOHASHDIR=${CCACHE_NOHASHDIR:-1}
build_dir=${EVB_BUILD_DIR:-$root/build}
cmake -S "$root" -B "$build_dir" -DCMAKE_BUILD_TYPE=Release "$@" >/dev/null
cmake --build "$build_dir" -j"$(nproc)"
