#!/usr/bin/python3
"""scripts/sac_tuning_curves.py on made-up tuning runs: the evaluated rows of a progress log are
read (the unevaluated 'nan' rows left out), the experts' returns come from an imitation
summary's expert_return column, a variant missing for an environment is named on
stderr and left out, the PNG is written whole (no temporary file left), and a set of variants
with no evaluation anywhere is an error that writes nothing.

    /usr/bin/python3 tests/scripts/sac_tuning_curves_test.py SOURCE_DIR
"""
import os
import subprocess
import sys
import tempfile


def write_run(root, env, variant, evals):
    d = os.path.join(root, env, variant, "seed101")
    os.makedirs(d)
    with open(os.path.join(d, "progress.csv"), "w") as f:
        f.write("iteration,total_steps,eval_return\n")
        for i, e in enumerate(evals, start=1):
            f.write(f"{i},{1000 * i},{e}\n")


def main():
    src = sys.argv[1]
    script = os.path.join(src, "scripts", "sac_tuning_curves.py")
    sys.dont_write_bytecode = True  # no __pycache__ in the source tree
    sys.path.insert(0, os.path.join(src, "scripts"))
    import sac_tuning_curves

    with tempfile.TemporaryDirectory() as root:
        write_run(root, "Hopper", "a", ["nan", "100.5", "nan", "2000"])
        write_run(root, "Walker2d", "a", ["nan", "nan", "3000"])
        write_run(root, "Hopper", "b", ["nan"])
        experts = os.path.join(root, "summary.csv")
        with open(experts, "w") as f:
            f.write("env,method,expert_return\nHopper,x,3000\nHalfCheetah,x,4000\nWalker2d,x,5000\n")
        assert sac_tuning_curves.expert_returns(experts) == {"Hopper": 3000, "HalfCheetah": 4000, "Walker2d": 5000}
        got = sac_tuning_curves.evaluations(os.path.join(root, "Hopper", "a", "seed101", "progress.csv"))
        assert got == [(2000, 100.5), (4000, 2000.0)], got

        out = os.path.join(root, "curves.png")
        p = subprocess.run([sys.executable, script, "--variants", "a,b", "--root", root, "--experts", experts,
                            "--out", out],
                           capture_output=True, text=True)
        assert p.returncode == 0, p.stderr
        assert "2 curves in" in p.stdout, p.stdout
        assert "no run HalfCheetah/a/seed101" in p.stderr, p.stderr
        assert "has no evaluation yet" in p.stderr, p.stderr
        assert os.path.getsize(out) > 1000
        assert not os.path.exists(out + ".tmp.png")

        empty = os.path.join(root, "none.png")
        p = subprocess.run([sys.executable, script, "--variants", "b,c", "--root", root, "--experts", experts,
                            "--out", empty],
                           capture_output=True, text=True)
        assert p.returncode != 0 and "no run of the given variants has an evaluation" in p.stderr, p.stderr
        assert not os.path.exists(empty) and not os.path.exists(empty + ".tmp.png")
    print("sac_tuning_curves_test: ok")


if __name__ == "__main__":
    main()
