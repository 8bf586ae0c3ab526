#!/usr/bin/python3
"""scripts/sac_tuning_table.py on made-up tuning runs: the training-return column is the mean of
mean_true_return over the iterations inside the last --window steps only (older iterations and
'nan' rows left out), its percentage is of the environment's expert_return in the given summary,
the evaluation columns show the evaluated marks, final.json's return is shown when present and
a missing one is 'nan', and a non-positive window is refused.

    /usr/bin/python3 tests/scripts/sac_tuning_table_test.py SOURCE_DIR
"""
import json
import math
import os
import subprocess
import sys
import tempfile

HEADER = "iteration,total_steps,mean_true_return,mean_episode_length,mean_learned_reward,eval_return\n"


def write_run(root, env, variant, rows, final=None):
    d = os.path.join(root, env, variant, "seed101")
    os.makedirs(d)
    with open(os.path.join(d, "progress.csv"), "w") as f:
        f.write(HEADER)
        for i, (ret, ev) in enumerate(rows, start=1):
            f.write(f"{i},{1000 * i},{ret},1000,0.5,{ev}\n")
    if final is not None:
        with open(os.path.join(d, "final.json"), "w") as f:
            json.dump({"eval_return": final}, f)


def main():
    src = sys.argv[1]
    script = os.path.join(src, "scripts", "sac_tuning_table.py")
    sys.dont_write_bytecode = True  # no __pycache__ in the source tree
    sys.path.insert(0, os.path.join(src, "scripts"))
    import sac_tuning_table

    rows = [{"total_steps": str(1000 * i), "mean_true_return": v}
            for i, v in enumerate(["9000", "100", "nan", "300"], start=1)]
    # the last 3000 steps are iterations 2-4 (steps above 1000): 100 and 300, the nan left out
    assert sac_tuning_table.window_return(rows, 3000) == 200.0
    assert sac_tuning_table.window_return(rows, 1000) == 300.0
    assert math.isnan(sac_tuning_table.window_return(rows[2:3], 5000))

    with tempfile.TemporaryDirectory() as root:
        write_run(root, "Hopper", "a", [("50", "nan"), ("1500", "1600"), ("2500", "nan"), ("3500", "3400")],
                  final=3450.4)
        write_run(root, "Walker2d", "a", [("nan", "nan"), ("200", "nan")])
        experts = os.path.join(root, "summary.csv")
        with open(experts, "w") as f:
            f.write("env,method,expert_return\nHopper,x,4000\nHopper,y,4000\nWalker2d,x,5000\n")
        p = subprocess.run([sys.executable, script, "--root", root, "--every", "2000", "--window", "2000",
                            "--experts", experts], capture_output=True, text=True)
        assert p.returncode == 0, p.stderr
        lines = p.stdout.splitlines()
        assert "train return, last 2k (of expert)" in lines[0], lines[0]
        hopper = next(line for line in lines if line.startswith("| Hopper/a/seed101"))
        cells = [c.strip() for c in hopper.strip("|").split("|")]
        # run, 2k, 4k, final eval, train window, steps, episode length, learned r/step
        assert cells == ["Hopper/a/seed101", "1600", "3400", "3450", "3000 (75%)", "4k", "1000", "0.500"], cells
        walker = next(line for line in lines if line.startswith("| Walker2d/a/seed101"))
        cells = [c.strip() for c in walker.strip("|").split("|")]
        assert cells[1:6] == ["", "", "nan", "200 (4%)", "2k"], cells

        p = subprocess.run([sys.executable, script, "--root", root, "--window", "0"], capture_output=True, text=True)
        assert p.returncode != 0 and "--window must be positive" in p.stderr, p.stderr
    print("sac_tuning_table_test: ok")


if __name__ == "__main__":
    main()
