#!/usr/bin/python3
"""Wake-up delays from `perf sched timehist -i sched.data > th.txt`: per task name the
scheduling delay (wake-up to running) percentiles, and for the reward_load threads' delays over
0.25 ms, which tasks held that CPU meanwhile (<idle>: the CPU was halted: waking a halted vCPU)."""
import collections, re, sys

rows = []
for line in open(sys.argv[1]).readlines()[3:]:
    p = line.split()
    try:
        rows.append((float(p[0]), int(p[1].strip("[]")), " ".join(p[2:-3]), *map(float, p[-3:])))
    except (ValueError, IndexError):
        continue
base = lambda n: re.sub(r"\[.*", "", n)
by = collections.defaultdict(list)
for r in rows:
    by[base(r[2])].append(r[4])
for k, v in sorted(by.items(), key=lambda x: -len(x[1]))[:6]:
    v.sort()
    print(f"{k} {len(v)} delay p50 {v[len(v)//2]:.3f} p90 {v[int(.9*len(v))]:.3f} p99 {v[int(.99*len(v))]:.3f} max {v[-1]:.3f} ms")
percpu = collections.defaultdict(list)
for r in rows:
    percpu[r[1]].append(r)
blame, n = collections.Counter(), 0
for lst in percpu.values():
    for i, r in enumerate(lst):
        if base(r[2]) == "reward_load" and r[4] > 0.25:
            n += 1
            start = r[0] - r[5]
            ws = start - r[4]
            j = i - 1
            while j >= 0 and lst[j][0] > ws:
                a = lst[j]
                ov = min(a[0], start) - max(a[0] - a[5], ws)
                if ov > 0:
                    blame[base(a[2])] += ov
                j -= 1
total = sum(blame.values())
print(f"reward_load delays over 0.25 ms: {n}; the CPU meanwhile:")
for k, v in blame.most_common(8):
    print(f"  {k} {100 * v / total:.1f}%")
