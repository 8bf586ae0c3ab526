#!/bin/bash
# Packet loss between network namespaces (issue 7): reward_server in one namespace, three
# reward_client processes in another, joined by a veth pair with multicast TTL=1 between them;
# nftables `numgen random` rules drop a share of the requests leaving the clients' namespace and
# of the replies leaving the server's. Every client's output must equal offline reward_score's,
# bit for bit, and the drop counters must show that packets were dropped.
#
#   tests/integration/netns_loss_test.sh BUILD_DIR DATA_DIR [DROP_PERCENT]
#
# Needs root, iproute2 (ip netns) and nftables; exits 77 (ctest: skipped) saying what is missing.
set -u
BUILD=${1:?usage: netns_loss_test.sh BUILD_DIR DATA_DIR [DROP_PERCENT]}
DATA=${2:?usage: netns_loss_test.sh BUILD_DIR DATA_DIR [DROP_PERCENT]}
DROP=${3:-20}
CLIENTS=3

skip() { echo "SKIPPED: $*"; exit 77; }
[ "$(id -u)" = 0 ] || skip "needs root for network namespaces"
command -v ip > /dev/null || skip "needs ip (Debian iproute2)"
command -v nft > /dev/null || skip "needs nft (Debian nftables)"

tag=evb$$
srv=${tag}s cli=${tag}c
work=$(mktemp -d)
cleanup() {
  [ -n "${server_pid:-}" ] && kill "$server_pid" 2> /dev/null && wait "$server_pid" 2> /dev/null
  ip netns del "$srv" 2> /dev/null
  ip netns del "$cli" 2> /dev/null
  rm -rf "$work"
}
trap cleanup EXIT
ip netns add "$srv" 2> "$work/err" || skip "ip netns add failed: $(cat "$work/err")"
ip netns add "$cli" || skip "ip netns add failed"
ip link add "${tag}a" type veth peer name "${tag}b" || skip "cannot create a veth pair"
ip link set "${tag}a" netns "$srv"
ip link set "${tag}b" netns "$cli"
ip -n "$srv" addr add 10.77.0.1/24 dev "${tag}a"
ip -n "$cli" addr add 10.77.0.2/24 dev "${tag}b"
for ns in "$srv" "$cli"; do ip -n "$ns" link set lo up; done
ip -n "$srv" link set "${tag}a" up
ip -n "$cli" link set "${tag}b" up
ip -n "$srv" route add 224.0.0.0/4 dev "${tag}a"
ip -n "$cli" route add 224.0.0.0/4 dev "${tag}b"

port=$((44000 + ($$ % 1000) * 4))
url="udpm://239.255.76.67:${port}?ttl=1&recv_buf_size=4194304"
# drop rules: requests leaving the clients' namespace, replies leaving the server's
drop_rule() {
  ip netns exec "$1" nft -f - << EOF
table inet evbloss {
  chain out {
    type filter hook output priority 0;
    udp dport $2 numgen random mod 100 < $DROP counter drop
  }
}
EOF
}
drop_rule "$cli" "$port" || skip "nft could not load a rule in a namespace"
# replies: each client on a reply port of its own (port + 100 + c), and the shared reply port
reply_ports="$((port + 1))"
for c in $(seq 1 $CLIENTS); do reply_ports="$reply_ports, $((port + 100 + c))"; done
drop_rule "$srv" "{ $reply_ports }" || skip "nft could not load a rule in a namespace"

# a model and the expected scores, offline
"$BUILD/bin/reward_fit" --estimator evb --obs "$DATA/Hopper-v2.observations.npy" \
  --act "$DATA/Hopper-v2.actions.npy" --traj-len 1000 --out "$work/model" --quiet > /dev/null || exit 1
"$BUILD/bin/reward_score" --model "$work/model" --obs "$DATA/Hopper-v2.observations.npy" \
  --act "$DATA/Hopper-v2.actions.npy" --out "$work/expected.npy" --quiet || exit 1

ip netns exec "$srv" "$BUILD/bin/reward_server" --model "h=$work/model" --lcm-url "$url" \
  > "$work/server.log" 2>&1 &
server_pid=$!
sleep 0.5
pids=()
for c in $(seq 1 $CLIENTS); do
  ip netns exec "$cli" "$BUILD/bin/reward_client" --model h --obs "$DATA/Hopper-v2.observations.npy" \
    --act "$DATA/Hopper-v2.actions.npy" --out "$work/out$c.npy" --batch-rows 100 --lcm-url "$url" \
    --max-in-flight 2 --retry-ms 100 --deadline-ms 30000 --reply-port $((port + 100 + c)) \
    > "$work/client$c.log" 2>&1 &
  pids+=($!)
done
status=0
for c in $(seq 1 $CLIENTS); do
  if ! wait "${pids[$((c - 1))]}"; then
    echo "FAIL: client $c exited with an error:"; cat "$work/client$c.log"; status=1
  elif ! cmp -s "$work/out$c.npy" "$work/expected.npy"; then
    echo "FAIL: client $c's scores differ from reward_score's"; status=1
  else
    echo "client $c: $(tail -1 "$work/client$c.log")"
  fi
done
dropped_requests=$(ip netns exec "$cli" nft list ruleset | sed -n 's/.*counter packets \([0-9]*\).*/\1/p')
dropped_replies=$(ip netns exec "$srv" nft list ruleset | sed -n 's/.*counter packets \([0-9]*\).*/\1/p')
echo "dropped by nftables ($DROP%): requests $dropped_requests, replies $dropped_replies (datagrams)"
if [ "${dropped_requests:-0}" -eq 0 ] || [ "${dropped_replies:-0}" -eq 0 ]; then
  echo "FAIL: nothing was dropped in one direction; the rules did not apply"; status=1
fi
[ $status = 0 ] && echo "PASS: $CLIENTS clients x 40 requests across namespaces at $DROP% loss each way, all exact"
exit $status
