#!/usr/bin/env python3
"""check_layout.py on small made-up trees: a clean one passes, and each kind of violation (an
include against the layering, a std:: distribution, a network header in core/) is reported with
its file and line. Then the real tree (argv[1]) must pass."""
import atexit
import pathlib
import shutil
import subprocess
import sys
import tempfile

HERE = pathlib.Path(__file__).resolve().parent
CHECK = [sys.executable, str(HERE / "check_layout.py")]


def run(root):
    p = subprocess.run(CHECK + [str(root)], capture_output=True, text=True)
    return p.returncode, p.stdout


def tree(files):
    d = pathlib.Path(tempfile.mkdtemp(prefix="layout_"))
    atexit.register(shutil.rmtree, d, True)  # the test leaves no trees behind
    for rel, text in files.items():
        f = d / rel
        f.parent.mkdir(parents=True, exist_ok=True)
        f.write_text(text)
    return d


def main():
    clean = {"core/base/check.h": "#pragma once\n",
             "core/fit.cc": '#include "core/base/check.h"\n#include "core/nn/mlp.h"\n',
             "server/a.cc": '#include "core/fit.h"\n#include "protocol/auth.h"\n#include <lcm/lcm-cpp.hpp>\n',
             "tests/x_test.cc": '#include "server/a.h"\nstd::normal_distribution<double> n;\n'}
    code, out = run(tree(clean))
    assert code == 0, out

    cases = {
        "core/nn/mlp.cc": ('#include "core/fit.h"\n', "core/nn/mlp.cc:1: core/nn/ may not include core/fit.h"),
        "core/base/x.cc": ('#include "server/a.h"\n', "core/base/x.cc:1: core/base/ may not include server/a.h"),
        "protocol/p.cc": ('int a;\n#include "client/c.h"\n', "protocol/p.cc:2: protocol/ may not include client/c.h"),
        "learning/rl/r.cc": ('#include "learning/workers/w.h"\n', "learning/rl/r.cc:1: learning/rl/ may not include"),
        "core/k.cc": ("#include <lcm/lcm-cpp.hpp>\n", "core/k.cc:1: the estimator library (core/) has no network"),
        "server/s.cc": ("void f() { std::shuffle(a, b, g); }\n", "server/s.cc:1: std:: distributions"),
        "tools/t.cc": ("std::uniform_real_distribution<double> u;\n", "tools/t.cc:1: std:: distributions"),
    }
    for rel, (text, expected) in cases.items():
        code, out = run(tree({**clean, rel: text}))
        assert code == 1 and expected in out, f"{rel}: expected '{expected}', got exit {code}:\n{out}"
    # a comment naming a distribution is not a use
    code, out = run(tree({**clean, "server/c.cc": "// not std::normal_distribution\n"}))
    assert code == 0, out

    code, out = run(pathlib.Path(sys.argv[1]))
    print(out, end="")
    assert code == 0, "the source tree breaks the layering rules (above)"
    print("check_layout_test: passed")


if __name__ == "__main__":
    main()
