#!/usr/bin/env python3
"""The rules of ARCHITECTURE.md that a program can check, over the workspace as `cargo metadata` lists it: exits 1
naming each break.

Usage: scripts/check/architecture.py [--root DIR]   (CI runs it; DIR defaults to this checkout)

- dependencies: each workspace crate depends (normal or build dependencies) only on the workspace crates its row
  of ALLOWED names, and a crate it lists is one it uses (its name appears in the crate's code);
- import circles: none between the modules of any crate (scripts/check/module-cycles.py, over every crate);
- typed errors: no library crate's public function or type alias returns `Result<_, String>`, and no public
  error enum has a variant that is a bare `String` (`#[error("{0}")] X(String)`: a string error by another
  name).

The rule that libraries name no flags of praxis's is checked by a test of the CLI (src/architecture_tests.rs),
which knows the flags from the command-line definition itself.
"""
import argparse
import glob
import json
import os
import re
import subprocess
import sys

from rust_source import code_without_tests

# Who may use whom among the workspace crates (ARCHITECTURE.md's drawing; praxis-envs is open to all). Dev
# dependencies are free: tests may use what they like.
ALLOWED = {
    "praxis": {"praxis-agent", "praxis-env-worker", "praxis-envs", "praxis-episodes", "praxis-export",
               "praxis-fake-server", "praxis-frames", "praxis-house", "praxis-python", "praxis-report",
               "praxis-serve", "praxis-vigil"},
    "praxis-agent": {"praxis-envs", "praxis-episodes", "praxis-frames", "praxis-house", "praxis-vigil"},
    "praxis-env-worker": {"praxis-envs"},
    "praxis-envs": set(),
    "praxis-episodes": {"praxis-envs", "praxis-house", "praxis-vigil"},
    "praxis-export": {"praxis-agent", "praxis-envs", "praxis-episodes"},
    "praxis-fake-server": {"praxis-envs", "praxis-episodes", "praxis-house"},
    "praxis-frames": {"praxis-envs"},
    "praxis-house": {"praxis-envs"},
    "praxis-python": {"praxis-envs", "praxis-house"},
    "praxis-report": {"praxis-agent", "praxis-envs", "praxis-episodes"},
    "praxis-serve": {"praxis-agent", "praxis-envs", "praxis-episodes", "praxis-frames"},
    "praxis-vigil": {"praxis-envs"},
}
LIBRARY_EXEMPT = {"praxis"}  # the binary: anyhow, flags, presentation


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--root", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
    root = os.path.realpath(ap.parse_args().root)
    meta = json.loads(subprocess.check_output(
        ["cargo", "metadata", "--format-version", "1", "--no-deps", "--offline"], cwd=root))
    crates = {p["name"]: p for p in meta["packages"]}
    broken = []

    for name, p in sorted(crates.items()):
        src = os.path.join(os.path.dirname(p["manifest_path"]), "src")
        files = sorted(glob.glob(src + "/**/*.rs", recursive=True))
        code = "\n".join(code_without_tests(f) for f in files)
        if name not in ALLOWED:
            broken.append(f"{name}: a crate with no row in scripts/check/architecture.py's ALLOWED: add it, and "
                          "its place in ARCHITECTURE.md's drawing")
            continue
        for d in p["dependencies"]:
            dep = d["name"]
            if dep not in crates or d["kind"] == "dev":
                continue
            if dep not in ALLOWED[name]:
                broken.append(f"{name} depends on {dep}, which ARCHITECTURE.md does not let it use "
                              f"({p['manifest_path'].replace(root + '/', '')})")
            elif not re.search(r"\b" + dep.replace("-", "_") + r"\b", code):
                broken.append(f"{name} depends on {dep} and uses nothing of it: drop the dependency")
        if name in LIBRARY_EXEMPT:
            continue
        for f in files:
            text = code_without_tests(f)
            rel = os.path.relpath(f, root)
            for m in re.finditer(r"pub\s+(?:fn|type)\s[^;{]*?Result<[^;{]*,\s*String\s*>", text):
                line = text[:m.start()].count("\n") + 1
                broken.append(f"{rel}:{line}: a public Result<_, String>: return a typed error (thiserror)")
            for m in re.finditer(r"pub\s+enum\s+(\w*Error\w*)[^{]*\{(.*?)\n\}", text, re.S):
                for v in re.finditer(r'#\[error\("\{0\}"\)\]\s*(\w+)\(\s*String\s*\)', m.group(2)):
                    line = text[:m.start(2) + v.start()].count("\n") + 1
                    broken.append(f"{rel}:{line}: {m.group(1)}::{v.group(1)} is a bare String: give it the "
                                  "fields its message is made of")

    cycles = subprocess.run([sys.executable, os.path.join(root, "scripts/check/module-cycles.py"),
                             *[os.path.join(os.path.dirname(p["manifest_path"]), "src")
                               for _, p in sorted(crates.items())]],
                            capture_output=True, text=True)
    if cycles.returncode != 0:
        broken.extend(line for line in cycles.stdout.splitlines() if "<->" in line)

    for b in broken:
        print(b)
    print(f"architecture: {len(crates)} crates, {len(broken)} break(s) of the written rules")
    return 1 if broken else 0


if __name__ == "__main__":
    sys.exit(main())
