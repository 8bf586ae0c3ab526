#!/bin/bash
# Who holds the CPU while a client's thread waits to run? A fresh reward_server (nice -10) under
# the half-load-like point (8 processes x 64-row requests at RATE requests/s, default 10500, for
# 8 s); `perf sched record` of the 3 s in the middle; then bench/sched_blame.py on its timehist.
# Needs perf and root (or perf_event_paranoid <= 0). The recording itself lengthens the tail: read
# the shares, not the load's own percentiles.
#
#   bench/sched_probe.sh [OUT_DIR]   (keeps sched.data, th.txt, load.json and blame.txt there)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bin=${BUILD:-$root/build}/bin data=$root/data rate=${RATE:-10500}
work=${1:-$(mktemp -d)}
mkdir -p "$work"
"$bin/reward_fit" --estimator evb --obs "$data/Hopper-v2.observations.npy" --act "$data/Hopper-v2.actions.npy" \
  --traj-len 1000 --out "$work/model" --quiet > /dev/null
url="udpm://239.255.76.67:$(( (RANDOM % 10000) * 2 + 40000 ))?ttl=0&recv_buf_size=8388608"
nice -n -10 "$bin/reward_server" --model "hopper=$work/model" --lcm-url "$url" > "$work/server.log" 2>&1 &
server=$!
trap 'kill $server 2>/dev/null' EXIT
"$bin/reward_status" --lcm-url "$url" --timeout-ms 10000 --json > /dev/null
"$bin/reward_load" --model hopper --obs "$data/Hopper-v2.observations.npy" --act "$data/Hopper-v2.actions.npy" \
  --json --lcm-url "$url" --self "$bin/reward_load" --batch-rows 64 --processes 8 --concurrency 4 --seconds 8 \
  --rate "$rate" > "$work/load.json" &
load=$!
sleep 3
perf sched record -o "$work/sched.data" -- sleep 3 2> /dev/null
wait $load
perf sched timehist -i "$work/sched.data" > "$work/th.txt" 2> /dev/null
/usr/bin/python3 "$root/bench/sched_blame.py" "$work/th.txt" | tee "$work/blame.txt"
