#!/usr/bin/env bash
# One from-scratch tuning run on the tuning seed (101), as docs/learners.md "Tuning on seed 101"
# describes: the support model fitted as imitate fits it, then train_sac on its reward, into
# results/imitation/scratch/tuning/ENV/VARIANT/seed101 (fit.json, progress.csv, train.log, final.json).
# Rerun the same command to resume from the run's checkpoint.
#
#   scripts/sac_tuning_run.sh ENV VARIANT STEPS [train_sac flags...]
#
#   EVB_ESTIMATOR=evb|ij|ntk|kde|red   the support estimator (default evb: rff 256)
#   EVB_FIT_FLAGS="..."                further reward_fit flags (e.g. --calibration-r 0.99)
#   EVB_TRUE_REWARD=1                  no model: train_sac on the true reward (a check of the learner)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
[ $# -ge 3 ] || { echo "usage: sac_tuning_run.sh ENV VARIANT STEPS [train_sac flags...]" >&2; exit 2; }
env=$1 variant=$2 steps=$3
shift 3
bin=${EVB_BUILD_DIR:-$root/build}/bin
dir=results/imitation/scratch/tuning/$env/$variant/seed101
cd "$root"
mkdir -p "$dir"
model=()
if [ "${EVB_TRUE_REWARD:-0}" != 1 ]; then
  if [ ! -f "$dir/model" ]; then
    # shellcheck disable=SC2086
    "$bin/reward_fit" --estimator "${EVB_ESTIMATOR:-evb}" --obs "data/$env-v2.observations.npy" \
      --act "data/$env-v2.actions.npy" --traj-len 1000 --seed 101 ${EVB_FIT_FLAGS:-} --out "$dir/model" \
      --json > "$dir/fit.json.tmp"
    mv "$dir/fit.json.tmp" "$dir/fit.json"
  fi
  model=(--model-file "$dir/model")
fi
resume=()
[ -f "$dir/checkpoint" ] && resume=(--resume)
echo "sac_tuning_run: $env $variant $steps steps: train_sac ${model[*]} $* ${resume[*]}" >> "$dir/train.log"
exec "$bin/train_sac" --env "$env" --out "$dir" "${model[@]}" --seed 101 --env-steps "$steps" "$@" "${resume[@]}" \
  >> "$dir/train.log" 2>&1
