#!/bin/bash
# Routes LCM's multicast group out of the LAN interface (every host of a multi-host layout).
#   deploy/network/multicast-route.sh IFACE      e.g. eth0
# Without a route for 224.0.0.0/4, multicast follows the default route; with several interfaces
# that may be the wrong one. Idempotent. To keep it across reboots, add the same route to the
# interface's configuration (e.g. `up ip route add 224.0.0.0/4 dev eth0` in /etc/network/interfaces).
set -euo pipefail
iface=${1:?usage: multicast-route.sh IFACE}
ip link show "$iface" > /dev/null
ip route replace 224.0.0.0/4 dev "$iface"
ip route show 224.0.0.0/4
