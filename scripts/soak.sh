#!/bin/bash
# The soak (issue 20, item 5; not a CI test): one reward_server in a network namespace, two
# worker-host namespaces with four reward_load clients each, all on one bridge (multicast TTL=1),
# at half the load that saturates the server, for WARMUP minutes of warm-up (default 5) and then
# MINUTES measured minutes (default 60), all under the same load. Every minute each client
# reports its latency percentiles, retries and losses (a 60 s reward_load run, open loop), and the
# server's RSS and open descriptors are sampled. Each client keeps its own reply port for the
# whole soak (a worker is one long-lived process; a new port each minute would grow the server's
# reply lanes up to --max-reply-ports, which is not what a soak should measure). Writes
# results/soak/RUN/ (samples.jsonl, clients.jsonl, the server log), then scripts/soak_summary.py
# writes summary.json and soak.png from them (the verdicts against the targets: its header).
# Warm-up minutes are numbered -WARMUP+1 .. 0 in both files: the server's allocator reaches its
# working size in the first minutes (a 1 MB step in minute 3 of the first soak), and the memory
# and latency drift are taken over the measured hour after it; losses count in every minute.
#
#   scripts/soak.sh [--minutes 60] [--warmup-minutes 5] [--out results/soak] [--build build]
#
# Needs root and iproute2 (ip netns); says so and exits 2 without them.
set -u
root=$(cd "$(dirname "$0")/.." && pwd)
minutes=60 warmup=5 out=$root/results/soak build=$root/build
while [ $# -gt 0 ]; do
  case $1 in
    --minutes) minutes=$2; shift 2 ;;
    --warmup-minutes) warmup=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --build) build=$2; shift 2 ;;
    *) echo "soak.sh: unknown argument $1 (see the header)" >&2; exit 2 ;;
  esac
done
fail() { echo "soak.sh: error: $*" >&2; exit 2; }
[ "$(id -u)" = 0 ] || fail "needs root for network namespaces"
command -v ip > /dev/null || fail "needs ip (Debian iproute2)"
[[ "$minutes" =~ ^[1-9][0-9]*$ ]] || fail "--minutes takes a positive whole number, got '$minutes'"
[[ "$warmup" =~ ^[0-9]+$ ]] || fail "--warmup-minutes takes a whole number, got '$warmup'"
for b in reward_fit reward_server reward_load; do
  [ -x "$build/bin/$b" ] || fail "$build/bin/$b is missing (build the project first)"
done
data=$root/data
obs=$data/Hopper-v2.observations.npy act=$data/Hopper-v2.actions.npy
run=$out/$(date -u +%Y%m%dT%H%M%SZ)
mkdir -p "$run" || fail "cannot create $run"

tag=evs$$
hub=${tag}hub
hosts=("${tag}srv" "${tag}wa" "${tag}wb")
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2> /dev/null; done
  wait 2> /dev/null
  for ns in "${hosts[@]}" "$hub"; do ip netns del "$ns" 2> /dev/null; done
}
trap cleanup EXIT
# shellcheck source=lib/netns.sh
. "$root/scripts/lib/netns.sh"
netns_star "$tag" 10.79.0 "${hosts[@]}" || fail "could not set up the namespaces"

port=$((47000 + ($$ % 500) * 4))
reply_base=$((49500 + ($$ % 60) * 8))  # client k replies on reply_base + k
url="udpm://239.255.76.67:${port}?ttl=1&recv_buf_size=4194304"
"$build/bin/reward_fit" --estimator evb --obs "$obs" --act "$act" --traj-len 1000 --out "$run/hopper.model" \
  --quiet > /dev/null || fail "reward_fit failed"
ip netns exec "${hosts[0]}" "$build/bin/reward_server" --model "hopper=$run/hopper.model" --lcm-url "$url" \
  > "$run/server.log" 2>&1 &
server=$!
pids+=($server)
for _ in $(seq 1 100); do grep -q "event=start" "$run/server.log" && break; sleep 0.1; done
grep -q "event=start" "$run/server.log" || fail "the server did not start: $(tail -3 "$run/server.log")"

rows=256
# eight clients, four per worker host, each its own process and client id
client() {  # client K SECONDS [reward_load flags...]: one run, its JSON report on stdout
  local k=$1 seconds=$2
  shift 2
  local ns=${hosts[$((1 + k % 2))]}
  ip netns exec "$ns" "$build/bin/reward_load" --model hopper --obs "$obs" --act "$act" --json --lcm-url "$url" \
    --batch-rows $rows --concurrency 4 --seconds "$seconds" --seed $((100 + k)) --label "c$k" \
    --client-id "soak-c$k-$$" --reply-port $((reply_base + k)) "$@" 2>> "$run/client$k.log" | grep '^{'
}
echo "soak.sh: measuring the saturating load (8 closed-loop clients, 10 s)"
sat=$(for k in 0 1 2 3 4 5 6 7; do client $k 10 & done; wait)
rate=$(echo "$sat" | /usr/bin/python3 -c "import json,sys; print(sum(json.loads(l)['requests_per_s'] for l in sys.stdin) / 2 / 8)")
echo "soak.sh: saturating $(echo "$sat" | /usr/bin/python3 -c "import json,sys; print(round(sum(json.loads(l)['rows_per_s'] for l in sys.stdin)))") rows/s; each client now offers $rate requests/s for $warmup minutes of warm-up and $minutes measured"

sample() {  # the server's RSS (KB) and open descriptors
  local rss fds
  rss=$(awk '/^VmRSS/ {print $2}' "/proc/$server/status" 2> /dev/null)
  fds=$(ls "/proc/$server/fd" 2> /dev/null | wc -l)
  echo "{\"minute\": $1, \"utc\": \"$(date -u +%FT%TZ)\", \"rss_kb\": ${rss:-0}, \"fds\": $fds}" >> "$run/samples.jsonl"
}
: > "$run/samples.jsonl"
: > "$run/clients.jsonl"
for minute in $(seq $((1 - warmup)) "$minutes"); do
  reports=$(for k in 0 1 2 3 4 5 6 7; do client $k 60 --rate "$rate" --warmup-ms 0 & done; wait)
  kill -0 "$server" 2> /dev/null || fail "the server died in minute $minute: $(tail -3 "$run/server.log")"
  echo "$reports" | /usr/bin/python3 -c "
import json, sys
for line in sys.stdin:
    r = json.loads(line); r['minute'] = $minute
    print(json.dumps(r))" >> "$run/clients.jsonl"
  sample "$minute"
  if [ "$minute" -le 0 ]; then
    echo "soak.sh: warm-up minute $((minute + warmup)) of $warmup: $(tail -1 "$run/samples.jsonl")"
  else
    echo "soak.sh: minute $minute of $minutes: $(tail -1 "$run/samples.jsonl")"
  fi
done

/usr/bin/python3 "$root/scripts/soak_summary.py" "$run"
