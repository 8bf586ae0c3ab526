#!/bin/bash
# A/B: a SCHED_IDLE busy spinner per CPU (bench/idle_spin.c: gcc -O2 bench/idle_spin.c -o bench/idle_spin -lpthread),
# keeping the vCPUs out of halt, against none; fresh server at nice -10 each run; closed-loop saturation
# of 8 processes x 64 rows, then 10 s open loop at RATE (10500)
cd "$(dirname "$0")/.."
bin=build/bin data=data rate=${RATE:-10500} out=${OUT:?OUT}
work=$(mktemp -d)
$bin/reward_fit --estimator evb --obs $data/Hopper-v2.observations.npy --act $data/Hopper-v2.actions.npy --traj-len 1000 --out $work/model --quiet >/dev/null
one() { # label spin(0/1)
  sp=""
  if [ "$2" = 1 ]; then "$(dirname "$0")"/idle_spin & sp=$!; fi
  url="udpm://239.255.76.67:$(( (RANDOM % 10000) * 2 + 40000 ))?ttl=0&recv_buf_size=8388608"
  nice -n -10 $bin/reward_server --model hopper=$work/model --lcm-url "$url" > $work/server.log 2>&1 &
  s=$!
  $bin/reward_status --lcm-url "$url" --timeout-ms 10000 --json > /dev/null
  load=($bin/reward_load --model hopper --obs $data/Hopper-v2.observations.npy --act $data/Hopper-v2.actions.npy --json --lcm-url "$url" --self $bin/reward_load --batch-rows 64 --processes 8)
  "${load[@]}" --concurrency 2 --seconds 5 | head -1 | /usr/bin/python3 -c "import json,sys; r=json.loads(sys.stdin.readline()); r.update(label='$1', kind='closed'); print(json.dumps(r)); print(f\"$1 closed: {r['requests_per_s']:.0f} req/s\", file=sys.stderr)" >> $out
  "${load[@]}" --concurrency 4 --seconds 10 --rate $rate | head -1 |
    /usr/bin/python3 -c "import json,sys; r=json.loads(sys.stdin.readline()); r.update(label='$1', kind='open'); print(json.dumps(r)); print(f\"$1: p99 {r['latency_p99_ms']:.2f} p50 {r['latency_p50_ms']:.3f} (queue {r['queue_p99_ms']:.2f}, compute {r['compute_p99_ms']:.2f}, transport {r['transport_p99_ms']:.2f}, reply wait {r.get('reply_wait_p99_ms',-1):.2f}) achieved {r['requests_per_s']:.0f}\", file=sys.stderr)" >> $out
  kill $s; wait $s 2>/dev/null
  [ -n "$sp" ] && { kill $sp; wait $sp 2>/dev/null; }
}
for round in $(seq ${ROUNDS:-3}); do
  one default 0
  one spin 1
done
rm -rf $work
