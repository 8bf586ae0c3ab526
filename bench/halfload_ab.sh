#!/bin/bash
# A/B of server settings at a steady load: for each round, for each variant in turn, a fresh
# reward_server (nice -10 as root, as deploy/ runs it) with the variant's extra arguments; the
# closed-loop saturation of 8 processes x 64-row requests (2 in flight each, 5 s), then 10 s of the
# same processes open loop at RATE requests/s (default 10500, about half this machine's
# saturation; 4 in flight). Appends one reward_load JSON record per run, with "label", "kind"
# (closed / open) and "server_args", to OUT, and prints a line per run.
#
#   bench/halfload_ab.sh OUT ROUNDS 'LABEL=SERVER ARGS' ['LABEL=SERVER ARGS' ...] [--build DIR]
#   e.g. bench/halfload_ab.sh /tmp/ab.jsonl 3 'default=' 'scoringnice=--scoring-nice 10'
# (leading NAME=VALUE words of a variant's arguments go into the server's environment)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
out=${1:?usage: halfload_ab.sh OUT ROUNDS LABEL=ARGS...} rounds=${2:?rounds}
shift 2
build=$root/build variants=()
while [ $# -gt 0 ]; do
  case "$1" in
    --build) build=$2; shift 2 ;;
    *=*) variants+=("$1"); shift ;;
    *) echo "halfload_ab.sh: a variant is LABEL=SERVER ARGS, got '$1'" >&2; exit 2 ;;
  esac
done
[ ${#variants[@]} -ge 1 ] || { echo "halfload_ab.sh: no variants" >&2; exit 2; }
bin=$build/bin data=$root/data rate=${RATE:-10500}
work=$(mktemp -d)
server=""
trap '[ -n "$server" ] && kill $server 2>/dev/null; rm -rf "$work"' EXIT
"$bin/reward_fit" --estimator evb --obs "$data/Hopper-v2.observations.npy" --act "$data/Hopper-v2.actions.npy" \
  --traj-len 1000 --out "$work/model" --quiet > /dev/null
prefix=()
[ "$(id -u)" = 0 ] && prefix=(nice -n -10)
record() {  # label kind args: one JSON line from reward_load's first, labelled, appended to OUT
  /usr/bin/python3 -c "
import json, sys
r = json.loads(sys.stdin.readline())
r.update(label=sys.argv[1], kind=sys.argv[2], server_args=sys.argv[3])
print(json.dumps(r))
line = f\"{sys.argv[1]} {sys.argv[2]}: {r['requests_per_s']:.0f} requests/s\"
if sys.argv[2] == 'open':
    line += (f\", p99 {r['latency_p99_ms']:.2f} ms (queue {r['queue_p99_ms']:.2f}, compute {r['compute_p99_ms']:.2f}, \"
             f\"transport {r['transport_p99_ms']:.2f}, reply wait {r.get('reply_wait_p99_ms', -1):.2f})\")
print(line, file=sys.stderr)" "$1" "$2" "$3" >> "$out"
}
for round in $(seq "$rounds"); do
  for v in "${variants[@]}"; do
    label=${v%%=*} args=${v#*=}
    url="udpm://239.255.76.67:$(( (RANDOM % 10000) * 2 + 40000 ))?ttl=0&recv_buf_size=8388608"
    # leading NAME=VALUE words are the server's environment, the rest its arguments
    envs=() rest=()
    for w in $args; do
      if [ ${#rest[@]} -eq 0 ] && [[ $w =~ ^[A-Za-z_][A-Za-z0-9_]*= ]]; then envs+=("$w"); else rest+=("$w"); fi
    done
    "${prefix[@]}" env "${envs[@]}" "$bin/reward_server" --model "hopper=$work/model" --lcm-url "$url" \
      "${rest[@]}" > "$work/server.log" 2>&1 &
    server=$!
    "$bin/reward_status" --lcm-url "$url" --timeout-ms 10000 --json > /dev/null
    load=("$bin/reward_load" --model hopper --obs "$data/Hopper-v2.observations.npy"
          --act "$data/Hopper-v2.actions.npy" --json --lcm-url "$url" --self "$bin/reward_load" --batch-rows 64
          --processes 8)
    "${load[@]}" --concurrency 2 --seconds 5 | head -1 | record "$label" closed "$args"
    "${load[@]}" --concurrency 4 --seconds 10 --rate "$rate" | head -1 | record "$label" open "$args"
    kill $server; wait $server 2>/dev/null || true
    server=""
  done
  echo "== round $round of $rounds done" >&2
done
