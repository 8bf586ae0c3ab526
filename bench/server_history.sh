#!/bin/bash
# Does a server serve a steady load worse after it has served many clients? 8 processes x
# 64-row requests at RATE requests/s (default 9500, about half this machine's saturation) for
# 10 s, twice, on a fresh reward_server (nice -10, as deploy/ runs it); then HISTORY: three
# closed-loop rounds of 32 processes of 1-row requests (96 clients, 3 s each); then the same
# load twice again on the same server. Appends one reward_load JSON record per load run, with
# "label" and "phase" (fresh / after), to OUT.
#
#   bench/server_history.sh OUT LABEL [--build DIR] [--server-args '...']
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
out=${1:?usage: server_history.sh OUT LABEL [--build DIR] [--server-args ...]} label=${2:?label}
shift 2
build=$root/build server_args=""
while [ $# -gt 0 ]; do
  case "$1" in
    --build) build=$2; shift 2 ;;
    --server-args) server_args=$2; shift 2 ;;
    *) echo "server_history.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
bin=$build/bin data=$root/data rate=${RATE:-9500}
work=$(mktemp -d)
"$bin/reward_fit" --estimator evb --obs "$data/Hopper-v2.observations.npy" --act "$data/Hopper-v2.actions.npy" \
  --traj-len 1000 --out "$work/model" --quiet > /dev/null
url="udpm://239.255.76.67:$(( (RANDOM % 10000) * 2 + 40000 ))?ttl=0&recv_buf_size=8388608"
prefix=()
[ "$(id -u)" = 0 ] && prefix=(nice -n -10)
# shellcheck disable=SC2086
"${prefix[@]}" "$bin/reward_server" --model "hopper=$work/model" --lcm-url "$url" $server_args > "$work/server.log" 2>&1 &
server=$!
trap 'kill $server 2>/dev/null; rm -rf "$work"' EXIT
"$bin/reward_status" --lcm-url "$url" --timeout-ms 10000 --json > /dev/null
load=("$bin/reward_load" --model hopper --obs "$data/Hopper-v2.observations.npy" --act "$data/Hopper-v2.actions.npy"
      --json --lcm-url "$url" --self "$bin/reward_load")
steady() {
  for _ in 1 2; do
    "${load[@]}" --batch-rows 64 --processes 8 --concurrency 4 --seconds 10 --rate "$rate" | head -1 |
      /usr/bin/python3 -c "import json, sys; r = json.loads(sys.stdin.readline()); r.update(label='$label', phase='$1', server_args='$server_args'); print(json.dumps(r))" >> "$out"
    tail -1 "$out" | /usr/bin/python3 -c "import json, sys; r = json.loads(sys.stdin.readline()); print(f\"$label $1: p99 {r['latency_p99_ms']:.2f} ms (queue {r['queue_p99_ms']:.2f}, compute {r['compute_p99_ms']:.2f}, transport {r['transport_p99_ms']:.2f})\")" >&2
  done
}
steady fresh
for _ in 1 2 3; do "${load[@]}" --batch-rows 1 --processes 32 --concurrency 2 --seconds 3 > /dev/null; done
steady after
