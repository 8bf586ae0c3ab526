# Network namespaces joined as one LAN, for the tests and scripts that play several hosts on one
# machine (tests/integration/netns_shards_test.sh, scripts/soak.sh). Source it, then:
#
#   netns_star TAG SUBNET NS...
#
# makes a namespace TAGhub holding a bridge (multicast snooping off, so every group reaches every
# port), and each NS joined to it by a veth pair (TAGvI in NS, TAGpI on the bridge) with the address
# SUBNET.I/24 and the multicast route, I counting from 1. Needs root and iproute2. On a failed
# step it says which on stderr and returns 1; the caller deletes the namespaces (ip netns del).
#
#   netns_snooping TAG
#
# then turns IGMP snooping on, with the bridge as the segment's querier and fast leave on every
# port, as a switch with a querier and immediate leave does: each group reaches only the ports
# whose hosts joined it, and stops as soon as the host leaves. (The bridge floods every
# group until it counts a querier present, which is the query response interval after the
# querier is turned on: set to 1 s here, then waited out.)
netns_star() {
  local tag=$1 subnet=$2
  shift 2
  local hub=${tag}hub i=1 ns
  ip netns add "$hub" || { echo "ip netns add failed" >&2; return 1; }
  ip -n "$hub" link add br0 type bridge mcast_snooping 0 || { echo "cannot create a bridge" >&2; return 1; }
  ip -n "$hub" link set br0 up
  for ns in "$@"; do
    ip netns add "$ns" || { echo "ip netns add $ns failed" >&2; return 1; }
    ip link add "${tag}v$i" type veth peer name "${tag}p$i" || { echo "cannot create a veth pair" >&2; return 1; }
    ip link set "${tag}v$i" netns "$ns"
    ip link set "${tag}p$i" netns "$hub"
    ip -n "$hub" link set "${tag}p$i" master br0 up
    ip -n "$ns" addr add "$subnet.$i/24" dev "${tag}v$i"
    ip -n "$ns" link set "${tag}v$i" up
    ip -n "$ns" link set lo up
    ip -n "$ns" route add 224.0.0.0/4 dev "${tag}v$i"
    i=$((i + 1))
  done
}

netns_snooping() {
  local hub=${1}hub
  # and a port that leaves a group stops getting it 0.1 s later (the default waits 2 s)
  ip -n "$hub" link set br0 type bridge mcast_query_response_interval 100 mcast_last_member_interval 10 \
    mcast_last_member_count 1 || {
    echo "the bridge takes no multicast settings" >&2
    return 1
  }
  ip -n "$hub" link set br0 type bridge mcast_snooping 1 mcast_querier 1 || {
    echo "cannot turn on IGMP snooping" >&2
    return 1
  }
  # fast leave (a switch's "immediate leave" on ports with one host each): a port stops getting a
  # group as soon as its host leaves it, without the group query and its wait first
  local port
  for port in $(ip -n "$hub" -o link show master br0 | awk -F': ' '{print $2}' | cut -d@ -f1); do
    ip -n "$hub" link set dev "$port" type bridge_slave fastleave on || {
      echo "the bridge port $port takes no fastleave" >&2
      return 1
    }
  done
  sleep 1.5
}

#   netns_delete TAG NS...
#
# deletes the namespaces netns_star made (NS... and TAGhub; the veth pairs go with them).
netns_delete() {
  local tag=$1 ns
  shift
  for ns in "$@" "${tag}hub"; do ip netns del "$ns" 2> /dev/null; done
}

#   trap netns_test_cleanup EXIT
#
# a test's exit: ends the processes whose pids are in the array pids, deletes the namespaces
# netns_star made for tag and hosts (the caller's variables of those names), removes $work.
netns_test_cleanup() {
  local p
  for p in "${pids[@]}"; do kill "$p" 2> /dev/null; done
  wait 2> /dev/null
  netns_delete "$tag" "${hosts[@]}"
  rm -rf "$work"
}
