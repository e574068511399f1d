"""Issue 15's before/after table: lines per module, functions over 60 lines, and string-keyed
dict lookups (``x["key"]``, ``x.get("key")``) in the modules that sit on a stage boundary.

    .venv/bin/python benchmarks/stage_seams.py            # the table, for the working tree
    .venv/bin/python benchmarks/stage_seams.py --rev REV  # the same for a git revision

A lookup counted here is a place where one stage reads another's output by a string key instead
of a typed field (JSON writers and readers at file boundaries included: those are counted too).
"""

from __future__ import annotations

import argparse
import ast
import subprocess
from pathlib import Path

FILES = [
    "clare/commands/pipeline.py", "clare/commands/distill.py", "clare/commands/verify.py",
    "clare/verify/report.py", "clare/verify/certificate.py", "clare/verify/verify_model.py",
    "clare/verify/suite.py", "clare/verify/settings.py", "clare/verify/pytest_plugin.py",
    "clare/distill/train.py", "clare/distill/runner.py", "clare/distill/refine.py",
    "clare/progress.py", "clare/commands/options.py", "clare/distill/results.py",
]


def source(path: str, rev: str | None) -> str | None:
    if rev is None:
        p = Path(path)
        return p.read_text(encoding="utf-8") if p.is_file() else None
    r = subprocess.run(["git", "show", f"{rev}:{path}"], capture_output=True, text=True)
    return r.stdout if r.returncode == 0 else None


def measure(text: str) -> tuple[int, list[str], int]:
    tree = ast.parse(text)
    long = [f"{n.name} ({n.end_lineno - n.lineno + 1})" for n in ast.walk(tree)
            if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef)
            and n.end_lineno - n.lineno + 1 > 60]
    lookups = 0
    for n in ast.walk(tree):
        if isinstance(n, ast.Subscript) and isinstance(n.slice, ast.Constant) \
                and isinstance(n.slice.value, str):
            lookups += 1
        elif isinstance(n, ast.Call) and isinstance(n.func, ast.Attribute) \
                and n.func.attr == "get" and n.args and isinstance(n.args[0], ast.Constant) \
                and isinstance(n.args[0].value, str):
            lookups += 1
    return len(text.splitlines()), long, lookups


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rev", default=None, help="a git revision (default: the working tree)")
    args = parser.parse_args()
    print("| module | lines | functions > 60 lines | string-keyed lookups |")
    print("|---|---|---|---|")
    total = [0, 0, 0]
    for f in FILES:
        text = source(f, args.rev)
        if text is None:
            print(f"| {f} | - | - | - |")
            continue
        lines, long, lookups = measure(text)
        total[0] += lines
        total[1] += len(long)
        total[2] += lookups
        print(f"| {f} | {lines} | {', '.join(long) or '-'} | {lookups} |")
    print(f"| total | {total[0]} | {total[1]} | {total[2]} |")


if __name__ == "__main__":
    main()
