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
# shellcheck source=bench/lib/server_under_load.sh
. "$root/bench/lib/server_under_load.sh"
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
trap 'stop_server; rm -rf "$work"' EXIT
fit_model
for round in $(seq "$rounds"); do
  for v in "${variants[@]}"; do
    label=${v%%=*} args=${v#*=}
    # shellcheck disable=SC2086
    start_server $args
    "${load[@]}" --batch-rows 64 --processes 8 --concurrency 2 --seconds 5 | head -1 |
      record "$out" label="$label" kind=closed server_args="$args"
    "${load[@]}" --batch-rows 64 --processes 8 --concurrency 4 --seconds 10 --rate "$rate" | head -1 |
      record "$out" label="$label" kind=open server_args="$args"
    stop_server
  done
  echo "== round $round of $rounds done" >&2
done
