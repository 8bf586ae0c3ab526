#!/usr/bin/python3
"""scripts/imitation_report.py on a fixture grid: the table's numbers, the target verdicts, the
figures, and a doc whose hand-written text survives regeneration. Run by ctest
(imitation_report_test) with the repository root as the first argument."""
import csv
import os
import subprocess
import sys
import tempfile
import unittest

ROOT = sys.argv.pop(1) if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "..")
SCRIPT = os.path.join(ROOT, "scripts", "imitation_report.py")
PYTHON = "/usr/bin/python3"
EXPERT = 3779.6
COLUMNS = ["env", "method", "learner", "seed", "env_steps", "final_return", "eval_return", "expert_return",
           "wall_seconds", "steps_per_second"]
PROGRESS = ["iteration", "total_steps", "total_episodes", "episodes", "mean_true_return", "mean_episode_length",
            "mean_true_reward", "mean_learned_reward", "kl", "entropy", "value_loss", "surrogate_gain",
            "line_search_steps", "clip_fraction", "seconds", "steps_per_second"]


def read(path):
    with open(path) as f:
        return f.read()


def write_fixture(root):
    # evb-linear: 5 seeds, 3400 .. 3800 (mean 3600, sample std 158.1); red: 2 seeds, 1000 and 3000
    runs = [("evb-linear", s, 3300 + 100 * s) for s in range(1, 6)] + [("red", 1, 1000.0), ("red", 2, 3000.0)]
    with open(os.path.join(root, "summary.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(COLUMNS)
        for method, seed, ret in runs:
            w.writerow(["Hopper", method, "trpo", seed, 10240, ret, ret + 50, EXPERT, 200 + seed, 5000])
            d = os.path.join(root, "runs", "Hopper", method, f"seed{seed}")
            os.makedirs(d)
            with open(os.path.join(d, "progress.csv"), "w", newline="") as p:
                pw = csv.writer(p)
                pw.writerow(PROGRESS)
                for i in range(1, 11):
                    pw.writerow([i, 1024 * i, 3 * i, 3, ret * i / 10, 300, 3, 0.9, 0.01, 4, 0.1, 0.01, 1, "nan",
                                 0.2, 5000])


class ReportTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.root = self.tmp.name
        write_fixture(self.root)
        self.doc = os.path.join(self.root, "results.md")
        self.figures = os.path.join(self.root, "fig")

    def tearDown(self):
        self.tmp.cleanup()

    def run_report(self, summary=None):
        return subprocess.run(
            [PYTHON, SCRIPT, "--summary", summary or os.path.join(self.root, "summary.csv"), "--runs",
             os.path.join(self.root, "runs"), "--paper-curves", os.path.join(ROOT, "data", "seed-results"),
             "--doc", self.doc, "--figures", self.figures], capture_output=True, text=True)

    def test_table_targets_and_figures(self):
        with open(self.doc, "w") as f:
            f.write("# Results\n\nHand-written prose.\n\n<!-- table:begin -->\nold\n<!-- table:end -->\n\nMore prose.\n")
        r = self.run_report()
        self.assertEqual(r.returncode, 0, r.stderr)
        text = read(self.doc)
        self.assertIn("Hand-written prose.", text)
        self.assertIn("More prose.", text)
        self.assertNotIn("\nold\n", text)
        # mean +- sample std over seeds, fraction of the expert, seed std / mean, the paper's number
        self.assertIn("| Hopper | evb-linear | 5 | 3600 +- 158 | 95% | 4% | 3650 +- 158 | 97% | 2635 +- 362 (70%) "
                      "| 203 | 5000 |", text)
        self.assertIn("| Hopper | red | 2 | 2000 +- 1414 (n=2) | 53% | 71% |", text)
        self.assertIn("- evb-linear on Hopper (5 seeds): met: 3600 +- 158, 95% of the expert's 3780", text)
        for name in ("learning_curves.png", "final_returns.png", "wall_time.png"):
            path = os.path.join(self.figures, name)
            with open(path, "rb") as f:
                self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n", name)
            self.assertGreater(os.path.getsize(path), 10000, name)
        # regenerating replaces the blocks, it does not add them again
        self.assertEqual(self.run_report().returncode, 0)
        self.assertEqual(read(self.doc).count("<!-- table:begin -->"), 1)

    def test_a_missed_target_says_by_how_much(self):
        with open(os.path.join(self.root, "summary.csv")) as f:
            rows = list(csv.DictReader(f))
        for r in rows:
            if r["method"] == "evb-linear":
                r["final_return"] = str(float(r["final_return"]) - 1000)  # 2400 .. 2800
        with open(os.path.join(self.root, "low.csv"), "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=COLUMNS)
            w.writeheader()
            w.writerows(rows)
        r = self.run_report(os.path.join(self.root, "low.csv"))
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("- evb-linear on Hopper (5 seeds): missed: 2600 +- 158, 69% of the expert's 3780; return 69% "
                      "of the expert, 21% short of 90%", read(self.doc))

    def test_curves_are_grouped_by_protocol_with_one_colour_per_estimator(self):
        sys.path.insert(0, os.path.join(ROOT, "scripts"))
        import imitation_report as report
        methods = ["bc-only", "evb-rff-bc", "red-bc", "red", "evb-linear", "evb-rff-r099"]
        self.assertEqual(report.curve_groups(methods),
                         [("from scratch (the paper's protocol)", ["red", "evb-linear", "evb-rff-r099"]),
                          ("with behaviour-cloning pre-training", ["evb-rff-bc", "red-bc"])])
        self.assertEqual(report.curve_groups(["red"]), [("from scratch (the paper's protocol)", ["red"])])
        colors = report.estimator_colors(methods)
        self.assertEqual(colors["red"], colors["red-bc"])
        self.assertEqual(len({str(colors[m]) for m in ["bc-only", "evb-rff-bc", "red", "evb-linear",
                                                       "evb-rff-r099"]}), 5)

    def test_cells_give_each_runs_peak_and_late_episode_length(self):
        # evb-linear seed 2 (final 3500): training returns 350 .. 3500 over steps 1024 .. 10240, a
        # lone 3900.4 at iteration 4 and none in the last; episode lengths 300 but 120 and nan at the end.
        # The peak is of the running mean of 20 iterations (the figure's curve), not the lone value:
        # at iteration 9 (9216 steps) the mean of 350 700 1050 3900.4 1750 .. 3150 is 2027.8, and the
        # nan at iteration 10 leaves it there (the first of equal means is taken)
        path = os.path.join(self.root, "runs", "Hopper", "evb-linear", "seed2", "progress.csv")
        with open(path) as f:
            prog = list(csv.reader(f))
        prog[4][PROGRESS.index("mean_true_return")] = "3900.4"
        prog[10][PROGRESS.index("mean_true_return")] = "nan"
        prog[10][PROGRESS.index("mean_episode_length")] = "nan"
        prog[9][PROGRESS.index("mean_episode_length")] = "120"
        prog[10][PROGRESS.index("mean_learned_reward")] = "nan"
        prog[9][PROGRESS.index("mean_learned_reward")] = "0.0"
        with open(path, "w", newline="") as f:
            csv.writer(f).writerows(prog)
        r = subprocess.run(
            [PYTHON, SCRIPT, "--summary", os.path.join(self.root, "summary.csv"), "--runs",
             os.path.join(self.root, "runs"), "--paper-curves", os.path.join(ROOT, "data", "seed-results"),
             "--doc", self.doc, "--figures", self.figures, "--prefix", "g", "--cells", "evb-linear"],
            capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stderr)
        text = read(self.doc)
        self.assertIn("<!-- g-cells:begin -->", text)
        # over the last 50 iterations (the nans left out): lengths eight of 300 and one of 120,
        # learned rewards eight of 0.9 and one of 0
        self.assertIn("| Hopper | evb-linear | 2 | 3500 | 93% | 3550 | 94% | 2028 (9,216) | 54% | 280 | 0.8 |", text)
        # seed 5: 380 .. 3800, so the running mean keeps rising: 2090 at the last iteration
        self.assertIn("| Hopper | evb-linear | 5 | 3800 | 101% | 3850 | 102% | 2090 (10,240) | 55% | 300 | 0.9 |", text)
        self.assertNotIn("| Hopper | red | 1 |", text)
        bad = subprocess.run(
            [PYTHON, SCRIPT, "--summary", os.path.join(self.root, "summary.csv"), "--runs",
             os.path.join(self.root, "runs"), "--paper-curves", os.path.join(ROOT, "data", "seed-results"),
             "--doc", self.doc, "--figures", self.figures, "--cells", "evb-nope"], capture_output=True, text=True)
        self.assertNotEqual(bad.returncode, 0)
        self.assertIn("evb-nope", bad.stderr)

    def test_missing_summary_is_an_error_naming_it(self):
        r = self.run_report(os.path.join(self.root, "nope.csv"))
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("nope.csv", r.stderr)
        self.assertFalse(os.path.exists(self.doc))


if __name__ == "__main__":
    unittest.main()
