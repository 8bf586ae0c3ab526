#!/usr/bin/python3
"""bench/sched_blame.py on a made-up timehist: a client thread's delay is charged to the tasks that
ran on its CPU between its wake-up and its run, in the units perf prints (times in seconds,
delays and run times in ms). Run by ctest (sched_blame_test) with the repository root first."""
import os
import subprocess
import sys
import tempfile
import unittest

ROOT = sys.argv.pop(1) if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "..")
SCRIPT = os.path.join(ROOT, "bench", "sched_blame.py")
HEADER = """           time    cpu  task name                       wait time  sch delay   run time
                        [tid/pid]                          (msec)     (msec)     (msec)
--------------- ------  ------------------------------  ---------  ---------  ---------
"""


def line(t, cpu, task, wait, delay, run):
    return f"{t:15.6f} [{cpu:04d}]  {task:<30}  {wait:9.3f}  {delay:9.3f}  {run:9.3f}\n"


class SchedBlameTest(unittest.TestCase):
    def run_on(self, text, *args):
        with tempfile.NamedTemporaryFile("w", suffix=".txt", delete=False) as f:
            f.write(text)
        try:
            return subprocess.run(["/usr/bin/python3", SCRIPT, f.name, *args], capture_output=True, text=True)
        finally:
            os.unlink(f.name)

    def test_a_delay_is_charged_to_what_ran_meanwhile(self):
        # CPU 0: evb-batch runs 100.000000-100.000300 s, evb-dispatch 100.000300-100.000400, then the
        # client thread, woken at 100.000100 (a delay of 0.3 ms), runs 0.05 ms: of its wait, 0.2 ms
        # was evb-batch and 0.1 ms evb-dispatch. A long run of "other" on CPU 1 and an earlier run
        # on CPU 0 (before the wake-up) are not charged.
        text = HEADER + "".join([
            line(99.999000, 0, "kworker/0:1[9]", 0, 0, 0.5),
            line(100.000300, 0, "evb-batch[20/10]", 0, 0.01, 0.3),
            line(100.000400, 0, "evb-dispatch[21/10]", 0, 0.01, 0.1),
            line(100.000450, 0, "reward_load[31/30]", 1.0, 0.3, 0.05),
            line(100.000500, 1, "other[40]", 0, 0, 5.0),
            line(100.000600, 1, "reward_load[32/30]", 1.0, 0.1, 0.05),  # under the threshold
        ])
        r = self.run_on(text)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("reward_load delays over 0.25 ms: 1; the CPU meanwhile:", r.stdout)
        self.assertIn("  evb-batch 66.7%", r.stdout)
        self.assertIn("  evb-dispatch 33.3%", r.stdout)
        self.assertNotIn("kworker", r.stdout.split("meanwhile:")[1])
        self.assertNotIn("other", r.stdout.split("meanwhile:")[1])
        # the per-task delays: reward_load's two, 0.1 and 0.3 ms
        self.assertIn("reward_load 2 delay p50 0.300", r.stdout)

    def test_a_file_without_timehist_lines_is_an_error_naming_it(self):
        r = self.run_on("not perf output\n")
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("no timehist lines", r.stderr)


if __name__ == "__main__":
    unittest.main()
