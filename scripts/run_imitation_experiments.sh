#!/bin/bash
# The imitation experiments of docs/results.md, in the order they were run: the tuning grid on
# seed 101 (Hopper with every variant, then the other two environments with the candidates),
# then the reported grid. Every step skips finished cells and resumes unfinished ones, so this
# can be rerun after an interruption. Logs: results/imitation/{tuning,grid}.log.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ ! -x build-exp/bin/imitate ]; then
  cmake -S . -B build-exp -DCMAKE_BUILD_TYPE=Release -DEVB_BUILD_TESTS=OFF -DEVB_BUILD_BENCH=OFF -DEVB_AVX512=OFF
  make -C build-exp -j2 imitate reward_server rollout_worker
fi
mkdir -p results/imitation
grid() { /usr/bin/python3 scripts/imitation_grid.py "$@" --parallel 2; }
grid experiments/imitation/tuning.json --envs Hopper >> results/imitation/tuning.log 2>&1
grid experiments/imitation/tuning.json --envs HalfCheetah,Walker2d \
  --methods bc-only,evb-rff-bc,red-bc,ntk-bc,evb-rff,evb-linear >> results/imitation/tuning.log 2>&1
grid experiments/imitation/grid.json >> results/imitation/grid.log 2>&1
/usr/bin/python3 scripts/imitation_report.py
/usr/bin/python3 scripts/imitation_report.py --summary results/imitation/tuning/summary.csv \
  --runs results/imitation/tuning --prefix tuning --figures docs/results/tuning
