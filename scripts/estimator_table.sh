#!/usr/bin/env bash
# Measures every estimator (defaults, plus the variants docs/estimators.md discusses) on the three
# bundled environments with support_eval (4 folds: fit on 3 trajectories, score the 4th against
# the same states with shuffled / random actions), appends one JSON line per run to
# results/estimators/separation.jsonl (runs already there are skipped, so an interrupted run
# resumes), then rewrites the measured table in docs/estimators.md.
# Usage: scripts/estimator_table.sh [--fresh] [--only LABEL-SUBSTRING]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/build.sh"
bin=${EVB_BUILD_DIR:-$root/build}/bin
out=$root/results/estimators
mkdir -p "$out"
log=$out/separation.jsonl
only=""
while [ $# -gt 0 ]; do
  case "$1" in
    --fresh) rm -f "$log"; shift ;;
    --only) only=$2; shift 2 ;;
    *) echo "unknown argument $1" >&2; exit 2 ;;
  esac
done
touch "$log"

# label | estimator and options (the first entry of each estimator is its default)
configs=(
  "evb|--estimator evb"
  "evb poly2|--estimator evb --basis poly2"
  "evb linear|--estimator evb --basis linear"
  "evb relu|--estimator evb --basis relu"
  "evb paper-linear|--estimator evb --basis paper-linear"
  "ij|--estimator ij"
  "ij iju|--estimator ij --variance iju"
  "ntk|--estimator ntk"
  "ntk nystrom500|--estimator ntk --inducing 500"
  "kde|--estimator kde"
  "kde paper pca0.95 whiten|--estimator kde --pca-variance 0.95 --whiten"
  "kde pca3|--estimator kde --pca 3"
  "kde pca5|--estimator kde --pca 5"
  "kde tol1e-8|--estimator kde --tol 1e-8"
  "red|--estimator red"
  "red raw|--estimator red --raw"
  # float32 scoring against float64 of the same fits (docs/estimators.md "Precision")
  "evb float32|--estimator evb --precision float32"
  "evb poly2 float32|--estimator evb --basis poly2 --precision float32"
  "evb linear float32|--estimator evb --basis linear --precision float32"
  "evb relu float32|--estimator evb --basis relu --precision float32"
  "evb paper-linear float32|--estimator evb --basis paper-linear --precision float32"
  "kde float32|--estimator kde --precision float32"
  "kde pca5 float32|--estimator kde --pca 5 --precision float32"
  "red float32|--estimator red --precision float32"
  "ntk float32|--estimator ntk --precision float32"
  "ntk nystrom500 float32|--estimator ntk --inducing 500 --precision float32"
)
for env in Hopper Walker2d HalfCheetah; do
  for entry in "${configs[@]}"; do
    label=${entry%%|*}
    args=${entry#*|}
    [ -n "$only" ] && [[ "$label" != *"$only"* ]] && continue
    if grep -q "\"label\": \"$env $label\"" "$log"; then
      echo "skip $env $label (already measured)"
      continue
    fi
    echo "measure $env $label: support_eval $args"
    # shellcheck disable=SC2086
    line=$("$bin/support_eval" $args --obs "$root/data/$env-v2.observations.npy" \
      --act "$root/data/$env-v2.actions.npy" --traj-len 1000 --seed 0 --json --label "$env $label")
    echo "$line" >> "$log"
    echo "  $line" | cut -c1-200
  done
done
/usr/bin/python3 "$root/scripts/estimator_table.py" "$log" "$root/docs/estimators.md"
