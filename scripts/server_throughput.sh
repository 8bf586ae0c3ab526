#!/usr/bin/env bash
# Throughput and latency of reward_server against in-process scoring of the same rows.
# Fits the default EVB model on the bundled Hopper demonstrations, starts one reward_server,
# and for each batch size and number of client processes runs that many reward_load processes
# at once (one request in flight each) for a few seconds; then the same batches in process.
# Writes results/server/throughput.jsonl and throughput.png and rewrites the table in
# docs/server.md between <!-- throughput:begin --> and <!-- throughput:end -->.
# Usage: scripts/server_throughput.sh [--seconds S] [--batches "64 512 4096"] [--clients "1 2 4"]
#        [--estimator E]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
seconds=4
batches="64 512 4096"
clients="1 2 4"
estimator=evb
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds=$2; shift 2 ;;
    --batches) batches=$2; shift 2 ;;
    --clients) clients=$2; shift 2 ;;
    --estimator) estimator=$2; shift 2 ;;
    *) echo "server_throughput.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
build=${EVB_BUILD_DIR:-$root/build}
"$root/scripts/build.sh" > /dev/null
out=$root/results/server
work=$(mktemp -d)
trap 'kill $server_pid 2>/dev/null || true; rm -rf "$work"' EXIT
mkdir -p "$out"
obs=$root/data/Hopper-v2.observations.npy
act=$root/data/Hopper-v2.actions.npy
# a port pair of our own, so a running server elsewhere is not disturbed
url="udpm://239.255.76.67:$((21000 + $$ % 4000 * 2))?ttl=0&recv_buf_size=4194304"

"$build/tools/reward_fit" --estimator "$estimator" --obs "$obs" --act "$act" --traj-len 1000 \
  --out "$work/hopper.model" --quiet
"$build/server/reward_server" --model "hopper=$work/hopper.model" --lcm-url "$url" 2> "$work/server.log" &
server_pid=$!
"$build/tools/reward_status" --lcm-url "$url" --timeout-ms 10000 > /dev/null

load_before=$(cut -d' ' -f1 /proc/loadavg)
runs=$work/runs.txt
: > "$runs"
for b in $batches; do
  for c in $clients; do
    echo "== server: batch $b rows, $c client processes, ${seconds} s" >&2
    pids=()
    for k in $(seq 1 "$c"); do
      "$build/tools/reward_load" --model hopper --obs "$obs" --act "$act" --batch-rows "$b" \
        --concurrency 1 --seconds "$seconds" --seed "$k" --lcm-url "$url" --json \
        --latencies-out "$work/lat_server_${b}_${c}_$k.npy" > "$work/run_server_${b}_${c}_$k.json" &
      pids+=($!)
    done
    for p in "${pids[@]}"; do wait "$p"; done
    echo "server $b $c $work/run_server_${b}_${c}" >> "$runs"
  done
  echo "== in process: batch $b rows, ${seconds} s" >&2
  "$build/tools/reward_load" --in-process "$work/hopper.model" --obs "$obs" --act "$act" --batch-rows "$b" \
    --concurrency 1 --seconds "$seconds" --json --latencies-out "$work/lat_inproc_${b}_1_1.npy" \
    > "$work/run_inproc_${b}_1_1.json"
  echo "in-process $b 1 $work/run_inproc_${b}_1" >> "$runs"
done
kill -TERM $server_pid
wait $server_pid
grep "event=stop" "$work/server.log" >&2 || true

/usr/bin/python3 "$root/scripts/server_throughput.py" --runs "$runs" --work "$work" --out "$out" \
  --doc "$root/docs/server.md" --seconds "$seconds" --estimator "$estimator" --cpus "$(nproc)" \
  --load "$load_before $(cut -d' ' -f1 /proc/loadavg)"
