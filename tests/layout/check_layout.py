#!/usr/bin/env python3
"""The layering rules of docs/architecture.md, checked over the sources' #include lines.

Each source folder may include only the folders its rule lists (a folder always includes itself);
the rule of the longest matching folder applies. Also refused anywhere outside tests/: a std::
random distribution or std::shuffle (core/base/random.h is the one random source), and any
network or LCM header in the estimator library (core/). Prints every violation with its file
and line and exits 1, or prints a one-line summary and exits 0.

Usage: check_layout.py [SOURCE_ROOT]
"""
import pathlib
import re
import sys

CORE = ["core/base", "core/io", "core/kernels", "core/nn", "core"]
WIRE = ["evblcm", "protocol"]

# folder -> the folders it may include (project-rooted include prefixes)
RULES = {
    "core/base": [],
    "core/io": ["core/base"],
    "core/kernels": ["core/base"],
    "core/nn": ["core/base", "core/kernels"],
    "core": ["core/base", "core/io", "core/kernels", "core/nn"],
    "protocol": ["core/base", "evblcm"],
    "tools/cli": ["core/base"],
    "client": CORE + WIRE + ["tools/cli"],
    "server": CORE + WIRE + ["tools/cli"],
    "learning/sim": ["core/base", "core/io", "tools/cli"],
    "learning/rl": ["core/base", "core/io", "core/nn", "learning/sim"],
    "learning/workers": CORE + WIRE + ["tools/cli", "client", "learning/rl", "learning/sim"],
    "learning/learner": CORE + WIRE + ["tools/cli", "learning/rl", "learning/sim", "learning/workers"],
    "learning/experts": CORE + ["tools/cli", "learning/rl", "learning/sim"],
    "learning/imitation": CORE + WIRE + ["tools/cli", "learning/rl", "learning/sim", "learning/workers",
                                         "learning/learner", "tools"],
    "tools": CORE + WIRE + ["tools/cli", "client"],
    "python": CORE + WIRE + ["tools/cli", "client", "server", "learning/rl", "learning/sim", "learning/workers",
                             "learning/learner"],
    "bench": CORE + WIRE + ["tools/cli", "client", "server", "learning/rl", "learning/sim", "learning/workers",
                            "learning/learner", "learning/experts", "tools"],
}
SOURCE_DIRS = sorted(RULES, key=len, reverse=True)
INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"')
SYSTEM_INCLUDE = re.compile(r'^\s*#\s*include\s+<([^>]+)>')
STD_RANDOM = re.compile(r"std::(normal|uniform_real|uniform_int|bernoulli|poisson|exponential|discrete)_distribution"
                        r"|std::shuffle|std::sample\b")
NETWORK_HEADERS = ("lcm/", "sys/socket.h", "netinet/", "arpa/inet.h")


def folder_of(rel):
    """The rule folder a source path belongs to, or None (tests, generated, others)."""
    for d in SOURCE_DIRS:
        if rel == d or rel.startswith(d + "/"):
            return d
    return None


def include_folder(inc):
    """The longest rule folder an include path names (so core/nn/mlp.h is core/nn, not core)."""
    parts = inc.split("/")
    for n in range(len(parts) - 1, 0, -1):
        prefix = "/".join(parts[:n])
        if prefix in RULES or prefix == "evblcm" or prefix == "tests":
            return prefix
    return parts[0]


def check(root):
    problems, files = [], 0
    for path in sorted(root.rglob("*")):
        if path.suffix not in (".h", ".cc", ".hpp") or "build" in path.relative_to(root).parts[0]:
            continue
        rel = path.relative_to(root).as_posix()
        own = folder_of(rel)
        if own is None:
            continue
        files += 1
        allowed = set(RULES[own]) | {own}
        for lineno, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
            m = INCLUDE.match(line)
            if m:
                target = include_folder(m.group(1))
                if target not in allowed:
                    problems.append(f"{rel}:{lineno}: {own}/ may not include {m.group(1)} "
                                    f"(allowed: {', '.join(sorted(allowed))}; docs/architecture.md)")
            m = SYSTEM_INCLUDE.match(line)
            if m and own.startswith("core") and m.group(1).startswith(NETWORK_HEADERS):
                problems.append(f"{rel}:{lineno}: the estimator library (core/) has no network: <{m.group(1)}>")
            code = line.split("//", 1)[0]
            if STD_RANDOM.search(code):
                problems.append(f"{rel}:{lineno}: std:: distributions and std::shuffle differ between standard "
                                f"libraries; use core/base/random.h")
    return problems, files


def main():
    root = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else pathlib.Path(__file__).resolve().parents[2])
    problems, files = check(root)
    for p in problems:
        print(p)
    if problems:
        print(f"check_layout: {len(problems)} violation(s) in {files} files")
        return 1
    if files == 0:
        print(f"check_layout: no source files under {root}")
        return 1
    print(f"check_layout: {files} files follow the layering rules")
    return 0


if __name__ == "__main__":
    sys.exit(main())
