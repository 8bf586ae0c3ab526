#!/bin/bash
# What each host of a multi-host layout receives (issue 20, item 2), in network namespaces: two
# server hosts (a shard each), four worker hosts, one bridge with IGMP snooping, a querier and
# fast leave on its ports (a switch as deploy/README.md asks for). Every worker host scores the
# same rows of both models through the shard map, first in the one-group layout (both shards'
# requests, replies and status on one group address, each client on a reply port of its own), then
# in the per-host layout (a request group and a reply group per shard, a reply group per worker
# host). Each host's traffic is its veth's byte counters. Checks:
#   - every output equals reward_score's, in both layouts;
#   - per-host layout: each worker host receives at most 1.5x the bytes of its own replies (issue
#     20's bound) and sends at most 1.5x the bytes of its own requests (both sized by
#     scripts/traffic_model.py as a veth counts them: IP datagrams and a 14-byte Ethernet header
#     per frame). While the publishers were LCM instances (which join their group for a moment)
#     a worker host took up to 1.8x: the bridge forwarded the group to it until the leave
#     (docs/scaling.md); protocol/udpm_sender.h never joins;
#   - one-group layout: each worker host receives more than 1.5x its own replies (the other
#     hosts' requests reach it), so the test can tell the layouts apart.
# Prints a table of every host's received and sent bytes in both layouts.
#
#   tests/integration/netns_host_traffic_test.sh BUILD_DIR DATA_DIR
#
# Needs root and iproute2; exits 77 (ctest: skipped) saying what is missing.
set -u
BUILD=${1:?usage: netns_host_traffic_test.sh BUILD_DIR DATA_DIR}
DATA=${2:?usage: netns_host_traffic_test.sh BUILD_DIR DATA_DIR}
ROOT=$(cd "$(dirname "$0")/../.." && pwd)

skip() { echo "SKIPPED: $*"; exit 77; }
[ "$(id -u)" = 0 ] || skip "needs root for network namespaces"
command -v ip > /dev/null || skip "needs ip (Debian iproute2)"

# shellcheck source=../../scripts/lib/netns.sh
. "$ROOT/scripts/lib/netns.sh"
tag=evt$$
hosts=("${tag}s0" "${tag}s1" "${tag}w0" "${tag}w1" "${tag}w2" "${tag}w3")
work=$(mktemp -d)
pids=()
trap netns_test_cleanup EXIT
netns_star "$tag" 10.80.0 "${hosts[@]}" 2> "$work/err" || skip "$(cat "$work/err")"
netns_snooping "$tag" 2> "$work/err" || skip "$(cat "$work/err")"

# 64000 rows (the Hopper demonstrations 16 times over), 1000-row requests: 128 per worker host.
rows_per_request=1000
/usr/bin/python3 -c "
import numpy as np, sys
for kind in ('observations', 'actions'):
    x = np.load('$DATA/Hopper-v2.%s.npy' % kind)
    np.save('$work/%s.npy' % kind, np.concatenate([x] * 16))
" || exit 1
obs=$work/observations.npy act=$work/actions.npy

# two models, one on each shard (the placement depends only on the names and the shard count)
placement=$("$BUILD/bin/reward_shard" --shards a,b --keys hop-a,hop-b,hop-c,hop-d,hop-e,hop-f) || exit 1
model0=$(awk '$2 == 0 {print $1; exit}' <<< "$placement")
model1=$(awk '$2 == 1 {print $1; exit}' <<< "$placement")
[ -n "$model0" ] && [ -n "$model1" ] || { echo "FAIL: no model name for each shard: $placement"; exit 1; }
"$BUILD/bin/reward_fit" --estimator evb --basis rff --obs "$DATA/Hopper-v2.observations.npy" \
  --act "$DATA/Hopper-v2.actions.npy" --traj-len 1000 --out "$work/$model0.model" --quiet > /dev/null || exit 1
"$BUILD/bin/reward_fit" --estimator evb --basis paper-linear --obs "$DATA/Hopper-v2.observations.npy" \
  --act "$DATA/Hopper-v2.actions.npy" --traj-len 1000 --out "$work/$model1.model" --quiet > /dev/null || exit 1
for m in "$model0" "$model1"; do
  "$BUILD/bin/reward_score" --model "$work/$m.model" --obs "$obs" --act "$act" --out "$work/$m.expected.npy" \
    --quiet || exit 1
done

counters() {  # the rx and tx bytes of every host's veth, one line per host
  local i=1 ns
  for ns in "${hosts[@]}"; do
    echo "$(ip netns exec "$ns" cat "/sys/class/net/${tag}v$i/statistics/rx_bytes")" \
      "$(ip netns exec "$ns" cat "/sys/class/net/${tag}v$i/statistics/tx_bytes")"
    i=$((i + 1))
  done
}

status=0
base=$((46500 + ($$ % 500) * 8))
# run_layout NAME URL0 REPLY0 URL1 REPLY1 GROUP_PREFIX: both servers, the 8 clients (2 per worker
# host), the outputs checked; writes $work/NAME.bytes (rx tx per host, the phase's differences)
run_layout() {
  local name=$1 url0=$2 reply0=$3 url1=$4 reply1=$5 group_prefix=$6
  local shards="$url0${reply0:+|$reply0},$url1${reply1:+|$reply1}"
  ip netns exec "${hosts[0]}" "$BUILD/bin/reward_server" --model "$model0=$work/$model0.model" --lcm-url "$url0" \
    ${reply0:+--reply-lcm-url "$reply0"} > "$work/$name.s0.log" 2>&1 &
  pids+=($!)
  ip netns exec "${hosts[1]}" "$BUILD/bin/reward_server" --model "$model1=$work/$model1.model" --lcm-url "$url1" \
    ${reply1:+--reply-lcm-url "$reply1"} > "$work/$name.s1.log" 2>&1 &
  pids+=($!)
  local k w m
  for k in 0 1; do
    for _ in $(seq 1 100); do grep -q "event=start" "$work/$name.s$k.log" && break; sleep 0.1; done
    grep -q "event=start" "$work/$name.s$k.log" || { echo "FAIL: server $k ($name) did not start"; cat "$work/$name.s$k.log"; exit 1; }
  done
  counters > "$work/$name.before"
  local clients=()
  for w in 0 1 2 3; do
    for m in "$model0" "$model1"; do
      ip netns exec "${hosts[$((w + 2))]}" "$BUILD/bin/reward_client" --model "$m" --obs "$obs" --act "$act" \
        --out "$work/$name.$m.w$w.npy" --batch-rows $rows_per_request --shards "$shards" --quiet \
        ${group_prefix:+--reply-group "$group_prefix.$((w + 1))"} > "$work/$name.$m.w$w.log" 2>&1 &
      clients+=("$!:$m:$w")
    done
  done
  local entry pid
  for entry in "${clients[@]}"; do
    IFS=: read -r pid m w <<< "$entry"
    if ! wait "$pid"; then
      echo "FAIL: $name: $m from worker host $w:"; cat "$work/$name.$m.w$w.log"; status=1
    elif ! cmp -s "$work/$name.$m.w$w.npy" "$work/$m.expected.npy"; then
      echo "FAIL: $name: $m from worker host $w differs from reward_score"; status=1
    fi
  done
  local n=${#pids[@]}
  kill -TERM "${pids[$((n - 2))]}" "${pids[$((n - 1))]}"
  wait "${pids[$((n - 2))]}" "${pids[$((n - 1))]}" 2> /dev/null
  pids=()
  counters > "$work/$name.after"
  paste "$work/$name.before" "$work/$name.after" | awk '{print $3 - $1, $4 - $2}' > "$work/$name.bytes"
}

# today's layout: one group address, shard k on port base + 4k, replies on the clients' own ports
run_layout one-group "udpm://239.255.76.67:$base?ttl=1&recv_buf_size=4194304" "" \
  "udpm://239.255.76.67:$((base + 4))?ttl=1&recv_buf_size=4194304" "" ""
# per host: shard k's requests on 239.255.80.(k+1), its status and shared replies on
# 239.255.81.(k+1), worker host w's replies on 239.255.82.(w+1). The shards keep ports of their own
# as well: LCM binds its receive socket to the port on every address, so a host's socket on a port
# takes every group joined on that port on the host (a worker's two shard clients would read each
# other's status)
run_layout per-host "udpm://239.255.80.1:$base?ttl=1&recv_buf_size=4194304" \
  "udpm://239.255.81.1:$((base + 1))?ttl=1&recv_buf_size=4194304" \
  "udpm://239.255.80.2:$((base + 4))?ttl=1&recv_buf_size=4194304" \
  "udpm://239.255.81.2:$((base + 5))?ttl=1&recv_buf_size=4194304" 239.255.82

# what a worker host's own traffic needs: 64 requests of each model, their 128 replies
/usr/bin/python3 - "$ROOT/scripts" "$work" $rows_per_request 128 << 'EOF' || status=1
import sys
sys.path.insert(0, sys.argv[1])
import traffic_model as tm
work, rows, requests = sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
tm.ETHERNET = 14  # a veth counts the Ethernet header, not the FCS, preamble or gap
obs, act = tm.ENVS["Hopper"]
need_rx = requests * tm.wire_bytes(tm.datagrams(tm.reply_payload(rows), tm.REPLY_CHANNEL))
need_tx = requests * tm.wire_bytes(tm.datagrams(tm.request_payload(rows, obs, act), tm.REQUEST_CHANNEL))
layouts = {}
for name in ("one-group", "per-host"):
    layouts[name] = [tuple(int(v) for v in line.split()) for line in open(f"{work}/{name}.bytes")]
hosts = ["server 0", "server 1"] + [f"worker {w}" for w in range(4)]
print(f"a worker host's own traffic: {need_rx} bytes of replies in, {need_tx} bytes of requests out")
print("| host | one group: received | sent | per host: received | sent | per host: received / own replies |")
print("|---|---|---|---|---|---|")
ok = True
for h, name in enumerate(hosts):
    (rx1, tx1), (rx2, tx2) = layouts["one-group"][h], layouts["per-host"][h]
    ratio = f"{rx2 / need_rx:.2f}" if h >= 2 else "-"
    print(f"| {name} | {rx1} | {tx1} | {rx2} | {tx2} | {ratio} |")
    if h < 2:
        continue
    if rx2 > 1.5 * need_rx or tx2 > 1.5 * need_tx:
        print(f"FAIL: {name} in the per-host layout: received {rx2} ({rx2 / need_rx:.2f}x its own replies' "
              f"{need_rx}, at most 1.5x), sent {tx2} (own requests {need_tx}, at most 1.5x)")
        ok = False
    if rx1 <= 1.5 * need_rx:
        print(f"FAIL: {name} in the one-group layout received only {rx1} bytes: the other hosts' requests did "
              "not reach it, so this test does not see the layouts' difference")
        ok = False
sys.exit(0 if ok else 1)
EOF
[ $status = 0 ] && echo "PASS: 2 server hosts, 4 worker hosts: every output exact in both layouts; per host, each worker host receives at most 1.5x its own replies (25x in one group)"
exit $status
