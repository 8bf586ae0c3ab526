#!/usr/bin/env bash
# The README's main command: install what is missing, build, fit a support model on the bundled
# Hopper expert demonstrations, serve it with reward_server, check that reward_client returns
# exactly what reward_score computes in process, drive the server with several load-client
# processes at once (rows/s and latency), print its status and shut it down cleanly.
# Then trains a Hopper policy for a few TRPO iterations on the served reward with two
# rollout_worker processes (the true return is recorded for evaluation only).
# Usage: scripts/run_main.sh [--estimator E] [--clients N] [--seconds S] [--iterations I]
#        [reward_fit options]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/build.sh"
build=${EVB_BUILD_DIR:-$root/build}
bin=$build/bin
out=$root/results/main
mkdir -p "$out"
estimator=evb
clients=3
seconds=5
iterations=5
args=()
while [ $# -gt 0 ]; do
  case "$1" in
    --estimator) estimator=$2; shift 2 ;;
    --clients) clients=$2; shift 2 ;;
    --seconds) seconds=$2; shift 2 ;;
    --iterations) iterations=$2; shift 2 ;;
    *) args+=("$1"); shift ;;
  esac
done
data=$root/data
obs=$data/Hopper-v2.observations.npy
act=$data/Hopper-v2.actions.npy
model=$out/hopper.$estimator.model
# the server and its clients share one URL: LCM_DEFAULT_URL if set, else the host-only default
url=${LCM_DEFAULT_URL:-udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304}

echo "== reward_fit --estimator $estimator on data/Hopper-v2 (4 expert trajectories of 1000 steps)"
"$bin/reward_fit" --estimator "$estimator" --obs "$obs" --act "$act" --traj-len 1000 --out "$model" "${args[@]}"
echo "== support_eval: held-out trajectory 4 against the same states with shuffled / random actions"
"$bin/support_eval" --estimator "$estimator" --obs "$obs" --act "$act" --traj-len 1000 --folds 1 "${args[@]}" 2>/dev/null
echo "== reward_score in process"
"$bin/reward_score" --model "$model" --obs "$obs" --act "$act" --out "$out/hopper.$estimator.scores.npy"

echo "== reward_server --model hopper=$model (log: $out/server.log)"
"$build/bin/reward_server" --model "hopper=$model" --lcm-url "$url" 2> "$out/server.log" &
server=$!
trap 'kill -TERM $server 2>/dev/null || true' EXIT
"$bin/reward_status" --lcm-url "$url" --timeout-ms 10000 > /dev/null

echo "== reward_client through the server, in batches of 700 rows"
"$bin/reward_client" --model hopper --obs "$obs" --act "$act" --out "$out/hopper.$estimator.client.npy" \
  --batch-rows 700 --lcm-url "$url"
if cmp -s "$out/hopper.$estimator.scores.npy" "$out/hopper.$estimator.client.npy"; then
  echo "   identical to reward_score's output, bit for bit"
else
  echo "run_main.sh: reward_client's output differs from reward_score's" >&2
  exit 1
fi

echo "== $clients reward_load processes at once for $seconds s (batches of 1000 expert-like rows)"
pids=()
for k in $(seq 1 "$clients"); do
  "$bin/reward_load" --model hopper --obs "$obs" --act "$act" --batch-rows 1000 --concurrency 1 \
    --seconds "$seconds" --seed "$k" --label "client$k" --lcm-url "$url" &
  pids+=($!)
done
for p in "${pids[@]}"; do wait "$p"; done

echo "== train_imitation: TRPO on the served reward, 2 rollout_worker processes, $iterations iterations"
rm -rf "$out/imitation"
"$build/bin/train_imitation" --env Hopper --model hopper --workers 2 --iterations "$iterations" \
  --lcm-url "$url" --out "$out/imitation" --eval-episodes 3
echo "== reward_status"
"$bin/reward_status" --lcm-url "$url"
echo "== SIGTERM: the server drains and exits"
kill -TERM $server
trap - EXIT
wait $server
grep "event=stop" "$out/server.log"
echo "== wrote $model, $out/hopper.$estimator.scores.npy and .client.npy (columns: Omega, reward),"
echo "   $out/imitation/ (progress.csv, checkpoint, final.json)"
