#!/bin/bash
# The multi-host layout of deploy/README.md in network namespaces (issue 7): two server hosts,
# each a shard on its own port quartet holding the models that hash to it, and two worker hosts
# whose reward_client processes route every request by model name (--shards). All four
# namespaces hang off one bridge (a fifth namespace, the "switch"), multicast TTL=1. Checks:
# every output equals reward_score's for its model; each server answered only requests for its
# own models (no unknown_model errors) and as many as were sent to it.
#
#   tests/integration/netns_shards_test.sh BUILD_DIR DATA_DIR
#
# Needs root and iproute2; exits 77 (ctest: skipped) saying what is missing.
set -u
BUILD=${1:?usage: netns_shards_test.sh BUILD_DIR DATA_DIR}
DATA=${2:?usage: netns_shards_test.sh BUILD_DIR DATA_DIR}

skip() { echo "SKIPPED: $*"; exit 77; }
[ "$(id -u)" = 0 ] || skip "needs root for network namespaces"
command -v ip > /dev/null || skip "needs ip (Debian iproute2)"

# shellcheck source=../../scripts/lib/netns.sh
. "$(dirname "$0")/../../scripts/lib/netns.sh"
tag=evh$$
hosts=("${tag}s0" "${tag}s1" "${tag}w0" "${tag}w1")
work=$(mktemp -d)
pids=()
trap netns_test_cleanup EXIT
netns_star "$tag" 10.78.0 "${hosts[@]}" 2> "$work/err" || skip "$(cat "$work/err")"

base=$((46000 + ($$ % 500) * 8))
url0="udpm://239.255.76.67:${base}?ttl=1&recv_buf_size=4194304"
url1="udpm://239.255.76.67:$((base + 4))?ttl=1&recv_buf_size=4194304"
shards="$url0,$url1"

# four models (two estimators x two environments' worth of names), placed by reward_shard
obs="$DATA/Hopper-v2.observations.npy" act="$DATA/Hopper-v2.actions.npy"
models=(hop-rff hop-linear hop-poly2 hop-relu)
bases=(rff paper-linear poly2 relu)
for k in 0 1 2 3; do
  "$BUILD/bin/reward_fit" --estimator evb --basis "${bases[$k]}" --obs "$obs" --act "$act" --traj-len 1000 \
    --out "$work/${models[$k]}.model" --quiet > /dev/null || exit 1
  "$BUILD/bin/reward_score" --model "$work/${models[$k]}.model" --obs "$obs" --act "$act" \
    --out "$work/${models[$k]}.expected.npy" --quiet || exit 1
done
placement=$("$BUILD/bin/reward_shard" --shards "$shards" --keys "$(IFS=,; echo "${models[*]}")") || exit 1
echo "$placement"
args0=() args1=() count0=0 count1=0
while read -r name shard _; do
  if [ "$shard" = 0 ]; then args0+=(--model "$name=$work/$name.model"); count0=$((count0 + 1));
  else args1+=(--model "$name=$work/$name.model"); count1=$((count1 + 1)); fi
done <<< "$placement"
[ $count0 -gt 0 ] && [ $count1 -gt 0 ] || { echo "FAIL: the four models do not cover both shards"; exit 1; }

ip netns exec "${hosts[0]}" "$BUILD/bin/reward_server" "${args0[@]}" --lcm-url "$url0" > "$work/s0.log" 2>&1 &
pids+=($!)
ip netns exec "${hosts[1]}" "$BUILD/bin/reward_server" "${args1[@]}" --lcm-url "$url1" > "$work/s1.log" 2>&1 &
pids+=($!)
for k in 0 1; do  # both servers up before the clients start
  for _ in $(seq 1 100); do grep -q "event=start" "$work/s$k.log" && break; sleep 0.1; done
done

# every worker host scores every model through the shard map
clients=()
for w in 2 3; do
  for name in "${models[@]}"; do
    ip netns exec "${hosts[$w]}" "$BUILD/bin/reward_client" --model "$name" --obs "$obs" --act "$act" \
      --out "$work/$name.w$w.npy" --batch-rows 500 --shards "$shards" --deadline-ms 20000 \
      > "$work/$name.w$w.log" 2>&1 &
    clients+=("$!:$name:$w")
  done
done
status=0
for entry in "${clients[@]}"; do
  IFS=: read -r pid name w <<< "$entry"
  if ! wait "$pid"; then
    echo "FAIL: $name from host w$((w - 2)):"; cat "$work/$name.w$w.log"; status=1
  elif ! cmp -s "$work/$name.w$w.npy" "$work/$name.expected.npy"; then
    echo "FAIL: $name from host w$((w - 2)) differs from reward_score"; status=1
  fi
done
for k in 0 1; do kill -TERM "${pids[$k]}"; done
wait "${pids[0]}" "${pids[1]}" 2> /dev/null
pids=()
# each server: 8 requests (4000 rows / 500) per model it holds per worker host, none for a model
# it does not hold
for k in 0 1; do
  stop=$(grep "event=stop" "$work/s$k.log")
  count=$([ $k = 0 ] && echo $count0 || echo $count1)
  want=$((count * 2 * 8))
  got=$(sed -n 's/.* replies_ok=\([0-9]*\).*/\1/p' <<< "$stop")
  unknown=$(sed -n 's/.* unknown_model=\([0-9]*\).*/\1/p' <<< "$stop")
  echo "server $k ($count models): replies_ok $got, unknown_model $unknown"
  # at least one reply per request sent to it (a retry of a slow request may be answered again)
  [ -n "$got" ] && [ "$got" -ge "$want" ] || { echo "FAIL: server $k answered ${got:-?} requests, expected $want"; status=1; }
  [ "$unknown" = 0 ] || { echo "FAIL: server $k got requests for models it does not hold"; status=1; }
done
[ $status = 0 ] && echo "PASS: 2 shards on 2 server hosts, 2 worker hosts x 4 models, every request answered by its shard, all exact"
exit $status
