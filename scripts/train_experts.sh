#!/usr/bin/env bash
# Trains the three experts on the true reward, one after another, with train_expert (PPO, one
# thread each), then writes results/experts/summary.csv and results/experts/curves.png
# (scripts/plot_expert_curves.py). Resumable: run it again and it continues the unfinished run
# from its checkpoint and skips finished ones (train_expert itself decides from final.json and the
# checkpoint). nohup-friendly:
#   nohup scripts/train_experts.sh > results/experts/nohup.log 2>&1 &
# Each environment's output is appended to results/experts/<env>/train.log.
# Environment variables:
#   EVB_BUILD_DIR           build directory (default build-experts/); only train_expert is built
#   EVB_EXPERT_ENVS         environments in order (default "Hopper Walker2d HalfCheetah")
#   EVB_EXPERT_STEPS_<ENV>  step budget of one environment (defaults below)
#   EVB_EXPERT_ARGS         extra train_expert options, the same on every run of a directory
# Settings per environment (env_args and env_seed below; docs/experts.md says why): PPO on Walker2d,
# PPO with initial log-std -0.5 and a KL early stop at 0.02 on HalfCheetah, and the same on Hopper
# with model selection (--select-every 20: the best mean-action evaluation becomes the expert),
# seed 4 of the seeds 1, 4, 5 tried that way. Earlier Hopper runs are kept beside it
# (results/experts/Hopper.*: PPO without the KL stop, TRPO, and other seeds).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build_dir=${EVB_BUILD_DIR:-$root/build-experts}
out=$root/results/experts
envs=${EVB_EXPERT_ENVS:-"Hopper Walker2d HalfCheetah"}
declare -A default_steps=([Hopper]=4000000 [Walker2d]=5000000 [HalfCheetah]=5000000)
declare -A env_args=([Hopper]="--algo ppo --init-log-std -0.5 --target-kl 0.02 --select-every 20"
                     [Walker2d]="--algo ppo" [HalfCheetah]="--algo ppo --init-log-std -0.5 --target-kl 0.02")
declare -A env_seed=([Hopper]=4 [Walker2d]=1 [HalfCheetah]=1)
mkdir -p "$out"
cd "$root"

# build train_expert; a failed build (the tree is shared) falls back to an existing binary
bin=$build_dir/bin/train_expert
if ! { cmake -S "$root" -B "$build_dir" -DEVB_WERROR=ON >/dev/null &&
       cmake --build "$build_dir" -j1 --target train_expert >/dev/null; }; then
  [ -x "$bin" ] || { echo "train_experts.sh: cannot build $bin" >&2; exit 1; }
  echo "train_experts.sh: build failed, using the existing $bin" >&2
fi

for env in $envs; do
  var=EVB_EXPERT_STEPS_$env
  steps=${!var:-${default_steps[$env]:-3000000}}
  mkdir -p "$out/$env"
  echo "$(date -u +%FT%TZ) train_experts.sh: $env, budget $steps steps" | tee -a "$out/$env/train.log"
  # shellcheck disable=SC2086
  "$bin" "$env" ${env_args[$env]:-} --steps "$steps" --seed "${env_seed[$env]:-1}" --threads 1 --out "$out/$env" ${EVB_EXPERT_ARGS:-} \
    >>"$out/$env/train.log" 2>&1
  echo "$(date -u +%FT%TZ) train_experts.sh: $env done" | tee -a "$out/$env/train.log"
  /usr/bin/python3 "$root/scripts/plot_expert_curves.py" "$out" || true
done

/usr/bin/python3 "$root/scripts/plot_expert_curves.py" "$out"
