#!/usr/bin/python3
"""scripts/imitation_grid.py with a stand-in for imitate: every cell of the grid runs once, a
collection failure (exit 3) is resumed, bad options (exit 2) are reported and left, finished
cells are skipped on the next start, method_envs limits a method to some environments, the
summary holds one row per finished run, and a cell is said to resume only when it has a checkpoint. Run by ctest (imitation_grid_test) with the repository
root as the first argument."""
import csv
import importlib.util
import json
import os
import stat
import subprocess
import sys
import tempfile
import unittest

ROOT = sys.argv.pop(1) if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "..")
SCRIPT = os.path.join(ROOT, "scripts", "imitation_grid.py")
PYTHON = "/usr/bin/python3"

# imitate's stand-in: writes final.json (final return = 100 x seed) into --out; "flaky" fails
# with exit 3 on its first attempt per cell, "broken" always exits 2; every call is logged
FAKE_IMITATE = r'''#!/usr/bin/python3
import json, os, sys
args = sys.argv[1:]
opt = {args[i]: args[i + 1] for i in range(0, len(args) - 1) if args[i].startswith("--")}
out, method, seed = opt["--out"], opt["--method"], int(opt["--seed"])
os.makedirs(out, exist_ok=True)
with open(os.path.join(os.path.dirname(os.path.abspath(sys.argv[0])), "calls.txt"), "a") as f:
    f.write(" ".join(args) + "\n")
if method == "broken":
    sys.exit(2)
marker = os.path.join(out, "attempted")
if method == "flaky" and not os.path.exists(marker):
    open(marker, "w").close()
    sys.exit(3)
final = {"learner": opt["--algo"], "env_steps": int(opt.get("--env-steps", 0)), "final_return": 100.0 * seed,
         "eval_return": 100.0 * seed + 1, "expert_return": 1000.0, "wall_seconds": 1.5}
with open(os.path.join(out, "final.json"), "w") as f:
    json.dump(final, f)
'''


class GridTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.root = self.tmp.name
        self.fake = os.path.join(self.root, "imitate")
        with open(self.fake, "w") as f:
            f.write(FAKE_IMITATE)
        os.chmod(self.fake, os.stat(self.fake).st_mode | stat.S_IEXEC)
        self.config = {
            "out": os.path.join(self.root, "runs"), "summary": os.path.join(self.root, "summary.csv"),
            "envs": ["Hopper", "Walker2d"], "seeds": [1, 2], "learner": "trpo", "env_steps": 2048, "workers": 2,
            "methods": {"red": ["--estimator", "red"], "flaky": ["--estimator", "evb"],
                        "walker-only": ["--estimator", "kde"]},
            "method_envs": {"walker-only": ["Walker2d"]},
        }

    def tearDown(self):
        self.tmp.cleanup()

    def run_grid(self, config, *extra):
        path = os.path.join(self.root, "grid.json")
        with open(path, "w") as f:
            json.dump(config, f)
        return subprocess.run([PYTHON, SCRIPT, path, "--imitate", self.fake, *extra], capture_output=True,
                              text=True, timeout=120)

    def calls(self):
        path = os.path.join(self.root, "calls.txt")
        if not os.path.exists(path):
            return []
        with open(path) as f:
            return [line.split() for line in f]

    def summary(self):
        with open(self.config["summary"]) as f:
            return list(csv.DictReader(f))

    def test_every_cell_runs_once_failures_resume_and_finished_cells_are_skipped(self):
        r = self.run_grid(self.config, "--parallel", "2")
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        rows = self.summary()
        cells = sorted((row["env"], row["method"], int(row["seed"])) for row in rows)
        # 2 envs x 2 methods x 2 seeds, and walker-only on Walker2d alone
        want = sorted([(e, m, s) for e in ("Hopper", "Walker2d") for m in ("red", "flaky") for s in (1, 2)]
                      + [("Walker2d", "walker-only", s) for s in (1, 2)])
        self.assertEqual(cells, want)
        for row in rows:
            self.assertEqual(float(row["final_return"]), 100.0 * int(row["seed"]))
            self.assertEqual(row["learner"], "trpo")
        calls = self.calls()
        # the flaky cells ran twice (exit 3, then resumed), the others once
        self.assertEqual(len(calls), 10 + 4)
        self.assertIn("resuming", r.stdout)
        first = calls[0]
        self.assertEqual(first[first.index("--env-steps") + 1], "2048")
        self.assertEqual(first[first.index("--workers") + 1], "2")
        # a second start finds everything finished and runs nothing
        r = self.run_grid(self.config)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        self.assertEqual(len(self.calls()), 14)
        self.assertEqual(len(self.summary()), 10)

    def test_bad_options_are_reported_and_left(self):
        config = dict(self.config, methods={"broken": ["--estimator", "nope"], "red": ["--estimator", "red"]},
                      method_envs={}, envs=["Hopper"], seeds=[1])
        r = self.run_grid(config)
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("Hopper broken seed 1: FAILED with exit code 2", r.stdout)
        self.assertEqual([row["method"] for row in self.summary()], ["red"])  # the rest still ran

    def test_method_envs_must_name_methods_and_environments(self):
        for method_envs, needle in [({"nope": ["Hopper"]}, "'nope', which is not a method"),
                                    ({"red": ["Ant"]}, "(not: ['Ant'])"),
                                    ({"red": []}, "non-empty list")]:
            r = self.run_grid(dict(self.config, method_envs=method_envs), "--dry-run")
            self.assertNotEqual(r.returncode, 0, method_envs)
            self.assertIn(needle, r.stderr)
        r = self.run_grid(self.config, "--dry-run")
        self.assertEqual(r.returncode, 0, r.stderr)
        lines = r.stdout.splitlines()
        self.assertEqual(len(lines), 10)
        self.assertFalse(any("walker-only" in line and "--env Hopper" in line for line in lines))
        self.assertEqual(self.calls(), [])  # a dry run starts nothing

    def test_method_seeds_limit_a_method_to_some_seeds(self):
        for method_seeds, needle in [({"nope": [1]}, "'nope', which is not a method"),
                                     ({"red": [7]}, "(not: [7])"),
                                     ({"red": []}, "non-empty list")]:
            r = self.run_grid(dict(self.config, method_seeds=method_seeds), "--dry-run")
            self.assertNotEqual(r.returncode, 0, method_seeds)
            self.assertIn(needle, r.stderr)
        r = self.run_grid(dict(self.config, method_seeds={"red": [1]}), "--dry-run")
        self.assertEqual(r.returncode, 0, r.stderr)
        lines = [line for line in r.stdout.splitlines() if "--method red" in line]
        self.assertEqual(len(lines), 2)  # Hopper and Walker2d, seed 1 only
        self.assertTrue(all("--seed 1 " in line for line in lines), lines)
        self.assertEqual(len(r.stdout.splitlines()), 8)


    def test_a_cell_resumes_only_from_a_checkpoint(self):
        # progress.csv is committed and the checkpoint is not: in a fresh checkout the cell starts over
        spec = importlib.util.spec_from_file_location("imitation_grid", SCRIPT)
        grid = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(grid)
        d = os.path.join(self.root, "cell")
        os.makedirs(d)
        self.assertEqual(grid.start_message(d), "starting")
        with open(os.path.join(d, "progress.csv"), "w") as f:
            f.write("iteration,total_steps,steps_per_second\n1,1000,700\n2,2000,710\n")
        message = grid.start_message(d)
        self.assertTrue(message.startswith("starting over"), message)
        self.assertIn("2000 steps", message)
        open(os.path.join(d, "checkpoint"), "w").close()
        self.assertEqual(grid.start_message(d), "resuming at 2000 steps")


if __name__ == "__main__":
    unittest.main()
