#!/usr/bin/env bash
# The README's main command: install what is missing, build, fit a support model on the bundled
# Hopper expert demonstrations with the defaults, and score the demonstrations with it.
# Usage: scripts/run_main.sh [reward_fit options, e.g. --estimator kde]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/build.sh"
bin=${EVB_BUILD_DIR:-$root/build}/tools
out=$root/results/main
mkdir -p "$out"
estimator=evb
args=()
while [ $# -gt 0 ]; do
  if [ "$1" = "--estimator" ]; then estimator=$2; shift 2; else args+=("$1"); shift; fi
done
data=$root/data
echo "== reward_fit --estimator $estimator on data/Hopper-v2 (4 expert trajectories of 1000 steps)"
"$bin/reward_fit" --estimator "$estimator" --obs "$data/Hopper-v2.observations.npy" \
  --act "$data/Hopper-v2.actions.npy" --traj-len 1000 --out "$out/hopper.$estimator.model" "${args[@]}"
echo "== reward_score on the same rows"
"$bin/reward_score" --model "$out/hopper.$estimator.model" --obs "$data/Hopper-v2.observations.npy" \
  --act "$data/Hopper-v2.actions.npy" --out "$out/hopper.$estimator.scores.npy"
echo "== support_eval: held-out trajectory 4 against the same states with shuffled / random actions"
"$bin/support_eval" --estimator "$estimator" --obs "$data/Hopper-v2.observations.npy" \
  --act "$data/Hopper-v2.actions.npy" --traj-len 1000 --folds 1 "${args[@]}" 2>/dev/null
echo "== wrote $out/hopper.$estimator.model and $out/hopper.$estimator.scores.npy (columns: Omega, reward)"
