#!/bin/bash
# Starts a reward_server and N rollout workers on this host, for a learner started elsewhere
# (train_imitation --no-spawn). Stops them all on Ctrl-C or SIGTERM (workers first, then the
# server, which drains).
#
#   deploy/launch_local.sh --model NAME=PATH --env ENV --workers N [--lcm-url URL] [--bin DIR]
#                          [--logs DIR] [--auth-key-file PATH]
#
# --bin: where reward_server, rollout_worker and reward_status are (default: build/ of this
# checkout, then PATH). Logs go to --logs (default /tmp/evb-launch-$$).
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
model="" env="" workers="" url="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304" bin="" logs="/tmp/evb-launch-$$"
auth=()
while [ $# -gt 0 ]; do
  case "$1" in
    --model) model=$2; shift 2 ;;
    --env) env=$2; shift 2 ;;
    --workers) workers=$2; shift 2 ;;
    --lcm-url) url=$2; shift 2 ;;
    --bin) bin=$2; shift 2 ;;
    --logs) logs=$2; shift 2 ;;
    --auth-key-file) auth=(--auth-key-file "$2"); shift 2 ;;
    -h | --help) sed -n 2,11p "$0"; exit 0 ;;
    *) echo "launch_local: error: unknown option $1 (--help)" >&2; exit 2 ;;
  esac
done
[ -n "$model" ] && [ -n "$env" ] && [ -n "$workers" ] ||
  { echo "launch_local: error: --model NAME=PATH, --env ENV and --workers N are required" >&2; exit 2; }
[[ "$workers" =~ ^[0-9]+$ ]] && [ "$workers" -ge 1 ] || { echo "launch_local: error: --workers must be >= 1" >&2; exit 2; }
name=${model%%=*}
find_bin() {
  for candidate in ${bin:+"$bin/$1"} "$here/build/bin/$1"; do
    [ -x "$candidate" ] && { echo "$candidate"; return; }
  done
  command -v "$1" || { echo "launch_local: error: $1 not found (build the project or pass --bin)" >&2; exit 2; }
}
server_bin=$(find_bin reward_server)
worker_bin=$(find_bin rollout_worker)
status_bin=$(find_bin reward_status)
mkdir -p "$logs"

pids=()
stop() {
  trap - INT TERM EXIT
  echo "launch_local: stopping ${#pids[@]} processes"
  for ((i = ${#pids[@]} - 1; i >= 0; i--)); do kill -TERM "${pids[$i]}" 2> /dev/null || true; done
  wait 2> /dev/null || true
  exit 0
}
trap stop INT TERM EXIT

"$server_bin" --model "$model" --lcm-url "$url" "${auth[@]}" > "$logs/server.log" 2>&1 &
server_pid=$!
"$status_bin" --lcm-url "$url" --timeout-ms 10000 > /dev/null ||
  { echo "launch_local: error: reward_server did not come up; see $logs/server.log" >&2; cat "$logs/server.log" >&2; exit 1; }
pids+=("$server_pid")
for ((k = 0; k < workers; k++)); do
  "$worker_bin" --env "$env" --model "$name" --worker-id "$k" --lcm-url "$url" --threads 1 "${auth[@]}" \
    > "$logs/worker_$k.log" 2>&1 &
  pids+=($!)
done
echo "launch_local: reward_server (pid $server_pid) and $workers rollout workers on $url; logs in $logs"
echo "launch_local: start the learner with"
echo "    train_imitation --env $env --model $name --workers $workers --no-spawn --lcm-url '$url'"
echo "launch_local: Ctrl-C stops everything"
wait -n "${pids[@]}" || true
echo "launch_local: a process exited; see $logs" >&2
