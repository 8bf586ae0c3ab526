#!/bin/bash
# Does a server serve a steady load worse after it has served many clients? 8 processes x
# 64-row requests at RATE requests/s (default 9500, about half this machine's saturation) for
# 10 s, twice, on a fresh reward_server (nice -10, as deploy/ runs it); then the HISTORY; then the
# same load twice again on the same server ("after"), and with --new-server twice more on a new
# server started after it ("new": was it the server's state or the host's?). HISTORY is
#   ones   (default) three closed-loop rounds of 32 processes of 1-row requests (96 clients, 3 s each)
#   sweep  bench/e2e.py's closed loop at 1 and 64 rows: 1, 2, 4, 8, 16 and 32 processes, 3 s each
#          (126 clients)
# Appends one reward_load JSON record per load run, with "label", "phase" (fresh / after / new)
# and "history", to OUT.
#
#   bench/server_history.sh OUT LABEL [--build DIR] [--server-args '...'] [--history ones|sweep] [--new-server]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
# shellcheck source=bench/lib/server_under_load.sh
. "$root/bench/lib/server_under_load.sh"
out=${1:?usage: server_history.sh OUT LABEL [--build DIR] [--server-args ...]} label=${2:?label}
shift 2
build=$root/build server_args="" history=ones new_server=0
while [ $# -gt 0 ]; do
  case "$1" in
    --build) build=$2; shift 2 ;;
    --server-args) server_args=$2; shift 2 ;;
    --history) history=$2; shift 2
      case "$history" in ones|sweep) ;; *) echo "server_history.sh: --history is ones or sweep, got $history" >&2; exit 2 ;; esac ;;
    --new-server) new_server=1; shift ;;
    *) echo "server_history.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
bin=$build/bin data=$root/data rate=${RATE:-9500}
work=$(mktemp -d)
server=""
trap 'stop_server; rm -rf "$work"' EXIT
steady() {
  for _ in 1 2; do
    "${load[@]}" --batch-rows 64 --processes 8 --concurrency 4 --seconds 10 --rate "$rate" | head -1 |
      record "$out" label="$label" phase="$1" history="$history" server_args="$server_args"
  done
}
fit_model
# shellcheck disable=SC2086
start_server $server_args
steady fresh
if [ "$history" = ones ]; then
  for _ in 1 2 3; do "${load[@]}" --batch-rows 1 --processes 32 --concurrency 2 --seconds 3 > /dev/null; done
else
  for b in 1 64; do for w in 1 2 4 8 16 32; do
    "${load[@]}" --batch-rows "$b" --processes "$w" --concurrency 2 --seconds 3 > /dev/null
  done; done
fi
steady after
if [ "$new_server" = 1 ]; then
  stop_server
  # shellcheck disable=SC2086
  start_server $server_args
  steady new
fi
