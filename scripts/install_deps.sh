#!/usr/bin/env bash
# Installs every build and run dependency of EVB from Debian 12 packages (with --bench, the
# benchmark peers' too).
# Idempotent: does nothing (and needs no network) when everything is present.
set -euo pipefail

packages=(
  build-essential cmake pkg-config
  libeigen3-dev libtbb-dev
  liblcm-dev liblcm-bin libglib2.0-dev
  libmujoco-dev
  libbenchmark-dev libgtest-dev googletest
  libnanoflann-dev libssl-dev
  libcli11-dev nlohmann-json3-dev prometheus-cpp-dev
  libsleef-dev
  ccache
  python3-numpy python3-sklearn python3-matplotlib
  pybind11-dev python3-pybind11 python3-pytest
  iproute2 nftables
)
# --bench: what the benchmarks' peers need besides (OpenBLAS for NumPy, chosen by bench/run.sh
# through the loader path; bench/README.md)
if [ "${1:-}" = "--bench" ]; then
  packages+=(libopenblas0-pthread)
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi

echo "install_deps: installing ${missing[*]}" >&2
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
