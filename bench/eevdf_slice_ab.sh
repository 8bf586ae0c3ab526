#!/bin/bash
# A/B of EEVDF slice requests; fresh server each run, 8 procs x 64 rows open loop at RATE
# (the first run also had client100: the client reply thread only, and all100-batch3ms: the batch
# threads asking for a 3 ms slice; EVB_EXP_* are read by the experiment commit only)
cd "$(dirname "$0")/.."
bin=build/bin data=data rate=${RATE:-10500} out=${OUT:?set OUT to the JSONL file to append to}
work=$(mktemp -d)
$bin/reward_fit --estimator evb --obs $data/Hopper-v2.observations.npy --act $data/Hopper-v2.actions.npy --traj-len 1000 --out $work/model --quiet >/dev/null
one() { # label server_slice batch_slice client_slice
  url="udpm://239.255.76.67:$(( (RANDOM % 10000) * 2 + 40000 ))?ttl=0&recv_buf_size=8388608"
  EVB_EXP_SERVER_SLICE_US=$2 EVB_EXP_BATCH_SLICE_US=$3 nice -n -10 $bin/reward_server --model hopper=$work/model --lcm-url "$url" > $work/server.log 2>&1 &
  s=$!
  $bin/reward_status --lcm-url "$url" --timeout-ms 10000 --json > /dev/null
  EVB_EXP_CLIENT_SLICE_US=$4 $bin/reward_load --model hopper --obs $data/Hopper-v2.observations.npy --act $data/Hopper-v2.actions.npy --json --lcm-url "$url" --self $bin/reward_load --batch-rows 64 --processes 8 --concurrency 4 --seconds 10 --rate $rate | head -1 |
    /usr/bin/python3 -c "import json,sys; r=json.loads(sys.stdin.readline()); r.update(label='$1'); print(json.dumps(r)); print(f\"$1: p99 {r['latency_p99_ms']:.2f} p50 {r['latency_p50_ms']:.3f} (queue {r['queue_p99_ms']:.2f}, compute {r['compute_p99_ms']:.2f}, transport {r['transport_p99_ms']:.2f}, reply wait {r.get('reply_wait_p99_ms',-1):.2f}) achieved {r['requests_per_s']:.0f}\", file=sys.stderr)" >> $out
  kill $s; wait $s 2>/dev/null
}
for round in $(seq ${ROUNDS:-3}); do
  one default "" "" ""
  one all100 100 "" 100
done
rm -rf $work
