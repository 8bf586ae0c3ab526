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
# shellcheck source=bench/lib/server_under_load.sh
. "$root/bench/lib/server_under_load.sh"
bin=${BUILD:-$root/build}/bin data=$root/data rate=${RATE:-10500}
work=${1:-$(mktemp -d)}
mkdir -p "$work"
server=""
trap stop_server EXIT
fit_model
# shellcheck disable=SC2119
start_server
"${load[@]}" --batch-rows 64 --processes 8 --concurrency 4 --seconds 8 --rate "$rate" > "$work/load.json" &
load_pid=$!
sleep 3
perf sched record -o "$work/sched.data" -- sleep 3 2> /dev/null
wait $load_pid
perf sched timehist -i "$work/sched.data" > "$work/th.txt" 2> /dev/null
/usr/bin/python3 "$root/bench/sched_blame.py" "$work/th.txt" | tee "$work/blame.txt"
