#!/usr/bin/env bash
# Measures the MuJoCo environments (sim/) with sim_fidelity: the one-step error of every usable
# bundled expert row and the demonstrations' true return under the project's reward, then env
# steps per second with random actions on 1 and 2 threads, and what the check detects: the same
# replay with edited copies of the model files (sed on sim/models/*.xml into a temporary
# directory). Writes results/environments/fidelity.jsonl, sensitivity.jsonl, bench.jsonl and
# machine.json, and rewrites the measured sections of docs/environments.md (between the
# <!-- fidelity:... -->, <!-- dims:... -->, <!-- sensitivity:... --> and <!-- bench:... --> markers).
# Usage: scripts/env_fidelity.sh [--bench-steps N (per thread, default 50000)] [--no-bench]
# EVB_BUILD_DIR picks the build directory (default build/); only sim_fidelity is built.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bench_steps=50000
bench=1
while [ $# -gt 0 ]; do
  case "$1" in
    --bench-steps) bench_steps=$2; shift 2 ;;
    --no-bench) bench=0; shift ;;
    *) echo "unknown argument $1" >&2; exit 2 ;;
  esac
done
"$root/scripts/install_deps.sh"
build_dir=${EVB_BUILD_DIR:-$root/build}
cmake -S "$root" -B "$build_dir" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build_dir" -j"$(nproc)" --target sim_fidelity >/dev/null
bin=$build_dir/bin/sim_fidelity
out=$root/results/environments
mkdir -p "$out"
cd "$root"
envs=(Hopper Walker2d HalfCheetah)

: > "$out/fidelity.jsonl.tmp"
for env in "${envs[@]}"; do
  echo "fidelity $env: sim_fidelity --env $env --data data" >&2
  "$bin" --env "$env" --data data --json >> "$out/fidelity.jsonl.tmp"
done
mv "$out/fidelity.jsonl.tmp" "$out/fidelity.jsonl"

# env | change | sed program applied to the env's model file
edits=(
  "Hopper|all gears 200 -> 190|s/gear=\"200\"/gear=\"190\"/g"
  "Hopper|joint armature 1 -> 0.9|s/armature=\"1\" damping=\"1\"/armature=\"0.9\" damping=\"1\"/"
  "Hopper|Euler instead of RK4|s/integrator=\"RK4\" //"
  "Hopper|foot friction 2.0 -> 1.9|s/friction=\"2.0\"/friction=\"1.9\"/"
  "Hopper|geom margin 0.001 -> 0|s/margin=\"0.001\"/margin=\"0\"/"
  "Hopper|foot half-length 0.195 -> 0.2|s/size=\"0.06 0.195\"/size=\"0.06 0.2\"/"
  "Walker2d|all gears 100 -> 95|s/gear=\"100\"/gear=\"95\"/g"
  "Walker2d|left foot friction 1.9 -> 0.9|s/friction=\"1.9\"/friction=\"0.9\"/"
  "Walker2d|both feet friction 1.9 (v5)|/name=\"foot_geom\"/s/friction=\"0.9\"/friction=\"1.9\"/"
  "HalfCheetah|bthigh stiffness 240 -> 230|s/stiffness=\"240\"/stiffness=\"230\"/"
  "HalfCheetah|ffoot gear 30 -> 33|s/gear=\"30\"/gear=\"33\"/"
  "HalfCheetah|geom friction 0.4 -> 0.5|s/friction=\".4 .1 .1\"/friction=\".5 .1 .1\"/"
  "HalfCheetah|MuJoCo's default geom solimp|s/solimp=\"0.0 0.8 0.01\"/solimp=\"0.9 0.95 0.001\"/"
  "HalfCheetah|no settotalmass (density 1000)|s/ settotalmass=\"14\"//"
)
declare -A model_file=([Hopper]=hopper.xml [Walker2d]=walker2d.xml [HalfCheetah]=half_cheetah.xml)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
: > "$out/sensitivity.jsonl.tmp"
i=0
for entry in "${edits[@]}"; do
  IFS='|' read -r env label program <<< "$entry"
  i=$((i + 1))
  edited=$tmp/$i-${model_file[$env]}
  sed "$program" "sim/models/${model_file[$env]}" > "$edited"
  if cmp -s "$edited" "sim/models/${model_file[$env]}"; then
    echo "edit '$label' changed nothing in ${model_file[$env]}" >&2
    exit 1
  fi
  echo "sensitivity $env: $label" >&2
  "$bin" --env "$env" --data data --model "$edited" --label "$label" --json >> "$out/sensitivity.jsonl.tmp"
done
mv "$out/sensitivity.jsonl.tmp" "$out/sensitivity.jsonl"

if [ "$bench" = 1 ]; then
  cpu=$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//')
  load=$(cut -d' ' -f1-3 /proc/loadavg)
  : > "$out/bench.jsonl.tmp"
  for env in "${envs[@]}"; do
    for threads in 1 2; do
      echo "bench $env: sim_fidelity --env $env --bench $bench_steps --threads $threads" >&2
      "$bin" --env "$env" --bench "$bench_steps" --threads "$threads" --json >> "$out/bench.jsonl.tmp"
    done
  done
  mv "$out/bench.jsonl.tmp" "$out/bench.jsonl"
  printf '{"cpu": "%s", "nproc": %s, "loadavg_before": "%s", "loadavg_after": "%s"}\n' \
    "$cpu" "$(nproc)" "$load" "$(cut -d' ' -f1-3 /proc/loadavg)" > "$out/machine.json"
fi

/usr/bin/python3 - "$out" "$root/docs/environments.md" <<'PY'
import json, os, sys

out, doc = sys.argv[1], sys.argv[2]
fid = [json.loads(l) for l in open(os.path.join(out, "fidelity.jsonl")) if l.strip()]
# data/README.md: median one-step error of Gym's own model files on MuJoCo 2.2.2, and its
# estimate of the demonstrations' return
gym = {"Hopper": ("about 0.001", 3780), "Walker2d": ("under 0.05 per dimension", 5530),
       "HalfCheetah": ("about 0.007", 4150)}

def g(x):
    return f"{x:.2g}"

rows = ["| env | rows replayed (skipped: trajectory ends, clipped velocity) | one-step error, all dims: median / p90 / max / mean | largest per-dim median | Gym's models on 2.2.2 (README) | replayed steps our health check would end | true return per trajectory | mean | README estimate |",
        "|---|---|---|---|---|---|---|---|---|"]
for r in fid:
    w = r["worst_dim"]
    rows.append(f"| {r['env']} | {r['replayed']} ({r['skipped_end']}, {r['skipped_clipped']}) | "
                f"{g(r['pooled_median'])} / {g(r['pooled_p90'])} / {g(r['pooled_max'])} / {g(r['pooled_mean'])} | "
                f"{g(r['median'][w])} ({r['dims'][w]}) | {gym[r['env']][0]} | {r['unhealthy']} | "
                + ", ".join(f"{x:.1f}" for x in r["returns"]) + f" | {r['mean_return']:.1f} | ~{gym[r['env']][1]} |")
sections = {"fidelity": "\n".join(rows)}

dims = []
for r in fid:
    dims.append(f"**{r['env']}** (errors in expert std units; {r['replayed']} rows)\n")
    dims.append("| dim | entry | expert std | median | p90 | max |")
    dims.append("|---|---|---|---|---|---|")
    for j, name in enumerate(r["dims"]):
        dims.append(f"| {j} | {name} | {r['expert_std'][j]:.4g} | {g(r['median'][j])} | {g(r['p90'][j])} | {g(r['max'][j])} |")
    dims.append("")
sections["dims"] = "\n".join(dims).rstrip()

# the limits tests/sim/fidelity_test.cc puts on the bundled models' figures
limits = {"pooled_median": 2.0, "worst": 2.0, "pooled_mean": 1.5}
base = {r["env"]: r for r in fid}
rows = ["| env | edit | median (x bundled) | largest per-dim median (x) | mean (x) | fails the test's limits |",
        "|---|---|---|---|---|---|"]
for r in (json.loads(l) for l in open(os.path.join(out, "sensitivity.jsonl")) if l.strip()):
    b = base[r["env"]]
    ratio = {"pooled_median": r["pooled_median"] / b["pooled_median"],
             "worst": max(r["median"]) / max(b["median"]),
             "pooled_mean": r["pooled_mean"] / b["pooled_mean"]}
    caught = [k for k in limits if ratio[k] >= limits[k]]
    names = {"pooled_median": "median", "worst": "per-dim median", "pooled_mean": "mean"}
    rows.append(f"| {r['env']} | {r['label']} | {g(r['pooled_median'])} ({ratio['pooled_median']:.1f}x) | "
                f"{g(max(r['median']))} ({ratio['worst']:.1f}x) | {g(r['pooled_mean'])} ({ratio['pooled_mean']:.1f}x) | "
                + (", ".join(names[k] for k in caught) if caught else "no") + " |")
sections["sensitivity"] = "\n".join(rows)

bench_path = os.path.join(out, "bench.jsonl")
if os.path.exists(bench_path):
    b = [json.loads(l) for l in open(bench_path) if l.strip()]
    m = json.load(open(os.path.join(out, "machine.json")))
    rows = [f"Machine: {m['cpu']}, {m['nproc']} cores; load average (1/5/15 min) {m['loadavg_before']} before, "
            f"{m['loadavg_after']} after (other work on the machine shares the cores).\n",
            "| env | threads | steps | episodes | seconds | env steps/s | per thread |", "|---|---|---|---|---|---|---|"]
    for r in b:
        rows.append(f"| {r['env']} | {r['threads']} | {r['steps']} | {r['episodes']} | {r['seconds']:.2f} | "
                    f"{r['steps_per_second']:.0f} | {r['steps_per_second'] / r['threads']:.0f} |")
    sections["bench"] = "\n".join(rows)

text = open(doc).read()
for key, table in sections.items():
    begin, end = f"<!-- {key}:begin -->", f"<!-- {key}:end -->"
    if begin not in text or end not in text:
        sys.exit(f"{doc}: missing the {begin} / {end} markers")
    head, rest = text.split(begin, 1)
    _, tail = rest.split(end, 1)
    text = head + begin + "\n" + table + "\n" + end + tail
open(doc + ".tmp", "w").write(text)
os.replace(doc + ".tmp", doc)
print(sections["fidelity"])
PY
