#!/usr/bin/python3
"""Who held the CPU while a thread waited to run, from `perf sched timehist -i sched.data > th.txt`
(bench/sched_probe.sh makes one).

    /usr/bin/python3 bench/sched_blame.py TH.txt [--task reward_load] [--over-ms 0.25]

Prints, per task name (the most frequent first), the scheduling delay (wake-up to running)
percentiles; then, for the delays of --task over --over-ms, the share of that time each task ran
on the CPU the waiting thread then ran on (<idle>: the CPU was halted, so the delay was bringing a
halted vCPU back)."""
import argparse
import collections
import re
import sys


def parse(lines):
    """(end time s, cpu, task, wait ms, scheduling delay ms, run ms) per timehist line: one run of a
    task on a CPU that ended at the time given."""
    rows = []
    for line in lines:
        p = line.split()
        try:
            rows.append((float(p[0]), int(p[1].strip("[]")), " ".join(p[2:-3]), *map(float, p[-3:])))
        except (ValueError, IndexError):
            continue  # the header lines
    return rows


def task_name(name):
    return re.sub(r"\[.*", "", name)  # "reward_load[6407/6396]" -> "reward_load"


def blame(rows, task, over_ms):
    """Delays of `task` over over_ms: their number, and the ms each task ran meanwhile on the CPU
    the delayed run came on."""
    per_cpu = collections.defaultdict(list)
    for r in rows:
        per_cpu[r[1]].append(r)
    held, n = collections.Counter(), 0
    for runs in per_cpu.values():
        for i, (end, _, name, _, delay, run) in enumerate(runs):
            if task_name(name) != task or delay <= over_ms:
                continue
            n += 1
            start = end - run / 1e3  # seconds
            woken = start - delay / 1e3
            j = i - 1
            while j >= 0 and runs[j][0] > woken:
                other_end, other_run = runs[j][0], runs[j][5] / 1e3
                overlap = min(other_end, start) - max(other_end - other_run, woken)
                if overlap > 0:
                    held[task_name(runs[j][2])] += overlap * 1e3
                j -= 1
    return n, held


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("timehist")
    ap.add_argument("--task", default="reward_load")
    ap.add_argument("--over-ms", type=float, default=0.25)
    a = ap.parse_args()
    with open(a.timehist) as f:
        rows = parse(f)
    if not rows:
        sys.exit(f"sched_blame: error: no timehist lines in {a.timehist}")
    delays = collections.defaultdict(list)
    for r in rows:
        delays[task_name(r[2])].append(r[4])
    for name, v in sorted(delays.items(), key=lambda x: -len(x[1]))[:6]:
        v.sort()
        print(f"{name} {len(v)} delay p50 {v[len(v) // 2]:.3f} p90 {v[int(.9 * len(v))]:.3f} "
              f"p99 {v[int(.99 * len(v))]:.3f} max {v[-1]:.3f} ms")
    n, held = blame(rows, a.task, a.over_ms)
    total = sum(held.values())
    print(f"{a.task} delays over {a.over_ms:g} ms: {n}; the CPU meanwhile:")
    for name, ms in held.most_common(8):
        print(f"  {name} {100 * ms / total:.1f}%")
    return 0


if __name__ == "__main__":
    sys.exit(main())
