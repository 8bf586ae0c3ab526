#!/usr/bin/env bash
# Fits every estimator with its defaults (tau calibrated by the cross-fit rule) on each bundled
# environment with reward_fit --json, scores the demonstrations with reward_score, and checks
# that the scores have one (Omega, reward) row per expert row. Writes one JSON line per fit to
# results/estimators/fits.jsonl and rewrites the tau table in docs/estimators.md.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/build.sh"
bin=${EVB_BUILD_DIR:-$root/build}/bin
out=$root/results/estimators
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir -p "$out"
log=$out/fits.jsonl
: > "$log.tmp"
for env in Hopper Walker2d HalfCheetah; do
  for est in evb ij ntk kde red; do
    echo "fit $env $est" >&2
    obs=$root/data/$env-v2.observations.npy
    act=$root/data/$env-v2.actions.npy
    line=$("$bin/reward_fit" --estimator "$est" --obs "$obs" --act "$act" --traj-len 1000 \
      --out "$work/$env.$est.model" --json --quiet)
    "$bin/reward_score" --model "$work/$env.$est.model" --obs "$obs" --act "$act" \
      --out "$work/$env.$est.scores.npy" --quiet
    rows=$(/usr/bin/python3 -c "import numpy as np, sys; a = np.load(sys.argv[1]); assert a.shape == (4000, 2), a.shape; print(a.shape[0])" "$work/$env.$est.scores.npy")
    echo "{\"env\": \"$env\", \"scored_rows\": $rows, \"fit\": $line}" >> "$log.tmp"
  done
done
mv "$log.tmp" "$log"
/usr/bin/python3 - "$log" "$root/docs/estimators.md" <<'PY'
import json, os, sys
log, doc = sys.argv[1], sys.argv[2]
rows = ["| env | estimator | tau | held-out reward q10 / q50 / q90 | in-sample q10 / q50 / q90 | fit s (one fit) | total s (with 4 calibration fits) |",
        "|---|---|---|---|---|---|---|"]
for line in open(log):
    r = json.loads(line)
    f = r["fit"]
    q = lambda v: " / ".join(f"{x:.3f}" for x in v) if v else "-"
    rows.append(f"| {r['env']} | {f['estimator']} | {f['tau']:.4g} | {q(f['held_out_reward_quantiles_10_50_90'])} | "
                f"{q(f['in_sample_reward_quantiles_10_50_90'])} | {f['fit_seconds']:.3g} | {f['total_seconds']:.3g} |")
text = open(doc).read()
b, e = "<!-- fits:begin -->", "<!-- fits:end -->"
head, rest = text.split(b, 1)
_, tail = rest.split(e, 1)
open(doc + ".tmp", "w").write(head + b + "\n" + "\n".join(rows) + "\n" + e + tail)
os.replace(doc + ".tmp", doc)
print("\n".join(rows))
PY
