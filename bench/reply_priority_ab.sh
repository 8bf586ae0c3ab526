#!/bin/bash
# Experiment (reverted after its run): the client's reply thread at SCHED_FIFO 1 or nice -10
# (EVB_EXPERIMENT_REPLY=fifo|nice, read by RewardClient::Pump) against the default, interleaved,
# 8 processes x 64-row requests at half the closed-loop saturation, the server at nice -10.
# Writes one reward_load JSON line per run, with "mode", to $1.
set -e
ROOT=$(cd "$(dirname "$0")/.." && pwd); B=$ROOT/build/bin; D=$ROOT/data; OUT=${1:?output file}
W=$(mktemp -d)
$B/reward_fit --estimator evb --obs $D/Hopper-v2.observations.npy --act $D/Hopper-v2.actions.npy --traj-len 1000 --out $W/m --quiet >/dev/null
URL="udpm://239.255.76.67:41234?ttl=0&recv_buf_size=8388608"
nice -n -10 $B/reward_server --model hopper=$W/m --lcm-url "$URL" > $W/log 2>&1 &
SP=$!
trap 'kill $SP; rm -rf $W' EXIT
$B/reward_status --lcm-url "$URL" --timeout-ms 10000 --json >/dev/null
L="$B/reward_load --model hopper --obs $D/Hopper-v2.observations.npy --act $D/Hopper-v2.actions.npy --json --lcm-url $URL --self $B/reward_load --batch-rows 64 --processes 8"
SAT=$($L --seconds 3 --concurrency 2 | /usr/bin/python3 -c 'import json,sys; print(json.loads(sys.stdin.readline())["requests_per_s"])')
RATE=$(/usr/bin/python3 -c "print($SAT/2)")
echo "saturation $SAT requests/s, half $RATE" >&2
: > $OUT.tmp
for i in 1 2 3; do
  for mode in default fifo nice; do
    env EVB_EXPERIMENT_REPLY=$mode $L --seconds 10 --concurrency 4 --rate $RATE | head -1 |
      /usr/bin/python3 -c "import json,sys; r=json.loads(sys.stdin.readline()); r.update(mode='$mode', saturation_requests_per_s=$SAT); print(json.dumps(r))" >> $OUT.tmp
  done
done
mv $OUT.tmp $OUT
