# Sourced by bench/server_history.sh, bench/halfload_ab.sh and bench/sched_probe.sh: the Hopper
# EVB model they all serve, a reward_server on a port of its own (nice -10 as root, as deploy/
# runs it), the reward_load command against it, and the labelled record of a load run. The
# caller sets bin, data and work (a scratch directory).

fit_model() {
  "$bin/reward_fit" --estimator evb --obs "$data/Hopper-v2.observations.npy" \
    --act "$data/Hopper-v2.actions.npy" --traj-len 1000 --out "$work/model" --quiet > /dev/null
}

# start_server [NAME=VALUE ...] [SERVER ARGS ...]: leading NAME=VALUE words are the server's
# environment. Sets server (its pid), url and load (the reward_load command, without its load
# flags); returns once the server answers a status request.
start_server() {
  local envs=() rest=() w prefix=()
  for w in "$@"; do
    if [ ${#rest[@]} -eq 0 ] && [[ $w =~ ^[A-Za-z_][A-Za-z0-9_]*= ]]; then envs+=("$w"); else rest+=("$w"); fi
  done
  [ "$(id -u)" = 0 ] && prefix=(nice -n -10)
  url="udpm://239.255.76.67:$(( (RANDOM % 10000) * 2 + 40000 ))?ttl=0&recv_buf_size=8388608"
  "${prefix[@]}" env "${envs[@]}" "$bin/reward_server" --model "hopper=$work/model" --lcm-url "$url" \
    "${rest[@]}" > "$work/server.log" 2>&1 &
  server=$!
  "$bin/reward_status" --lcm-url "$url" --timeout-ms 10000 --json > /dev/null
  load=("$bin/reward_load" --model hopper --obs "$data/Hopper-v2.observations.npy"
        --act "$data/Hopper-v2.actions.npy" --json --lcm-url "$url" --self "$bin/reward_load")
}

stop_server() {
  if [ -n "${server:-}" ]; then
    kill "$server" 2> /dev/null || true
    wait "$server" 2> /dev/null || true
  fi
  server=""
}

# record OUT KEY=VALUE ...: reward_load's first JSON record (stdin) with these fields added,
# appended to OUT; prints a line with the fields, the requests/s and, for an open-loop run, the
# p99 and its parts.
record() {
  local out=$1
  shift
  /usr/bin/python3 -c '
import json, sys
r = json.loads(sys.stdin.readline())
fields = dict(a.split("=", 1) for a in sys.argv[1:])
r.update(fields)
print(json.dumps(r))
line = " ".join(fields[k] for k in ("label", "phase", "kind") if fields.get(k))
line += ": %.0f requests/s" % r["requests_per_s"]
if r.get("open_loop"):
    line += ", p99 %.2f ms (queue %.2f, compute %.2f, transport %.2f, reply wait %.2f)" % (
        r["latency_p99_ms"], r["queue_p99_ms"], r["compute_p99_ms"], r["transport_p99_ms"],
        r.get("reply_wait_p99_ms", -1))
print(line, file=sys.stderr)' "$@" >> "$out"
}
