"""What a user installs: the wheel, outside the checkout, in an interpreter nothing has warmed up.

An editable install imports ``importlib.util`` and friends at start-up (its finder), and runs
from a tree that holds docs/ and examples/; a wheel has neither. These tests catch the two
mistakes that only a real install shows: a submodule used through its parent package without
being imported, and a data file read from the source tree.
"""

from __future__ import annotations

import ast
import importlib.util
import json
import os
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "clare"
SITE = sysconfig.get_paths()["purelib"]


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _dotted(node: ast.AST) -> list[str] | None:
    """``a.b.c`` -> ["a", "b", "c"]; None for anything that is not a plain attribute chain."""
    names = []
    while isinstance(node, ast.Attribute):
        names.append(node.attr)
        node = node.value
    if not isinstance(node, ast.Name):
        return None
    names.append(node.id)
    return names[::-1]


def _is_module(name: str) -> bool:
    try:
        return importlib.util.find_spec(name) is not None
    except (ImportError, ValueError):
        return False


def submodule_uses(path: Path) -> set[tuple[str, str]]:
    """(parent, submodule) pairs that ``path`` reaches as ``parent.submodule`` without importing
    ``parent.submodule`` anywhere in the file."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    bound: dict[str, str] = {}          # local name -> module it is bound to
    imported: set[str] = set()          # every module the file imports, with its parents
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                parts = alias.name.split(".")
                imported.update(".".join(parts[:i]) for i in range(1, len(parts) + 1))
                bound[alias.asname or parts[0]] = alias.name if alias.asname else parts[0]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            imported.add(node.module)
            for alias in node.names:
                full = f"{node.module}.{alias.name}"
                if _is_module(full):
                    imported.add(full)
                    bound[alias.asname or alias.name] = full
    found = set()
    for node in ast.walk(tree):
        chain = _dotted(node) if isinstance(node, ast.Attribute) else None
        if not chain or chain[0] not in bound:
            continue
        module = bound[chain[0]]
        for attr in chain[1:]:
            child = f"{module}.{attr}"
            if child in imported or not _is_module(child):
                break
            found.add((module, attr))
            module = child
    return found


def _missing_in_a_cold_interpreter(pairs: set[tuple[str, str]]) -> list[str]:
    """The pairs whose submodule is *not* an attribute of its parent after ``import parent`` in a
    fresh interpreter that processed no .pth file (as under a plain, non-editable install)."""
    program = (
        "import importlib, json, sys\n"
        f"sys.path[:0] = [{str(ROOT)!r}, {SITE!r}]\n"
        "parent = importlib.import_module(sys.argv[1])\n"
        "print(json.dumps([a for a in sys.argv[2:] if not hasattr(parent, a)]))\n"
    )
    by_parent: dict[str, list[str]] = {}
    for parent, attr in pairs:
        by_parent.setdefault(parent, []).append(attr)
    missing = []
    for parent, attrs in sorted(by_parent.items()):
        proc = subprocess.run([sys.executable, "-S", "-c", program, parent, *sorted(attrs)],
                              capture_output=True, text=True, timeout=300, cwd="/")
        assert proc.returncode == 0, proc.stderr
        missing += [f"{parent}.{a}" for a in json.loads(proc.stdout)]
    return missing


def test_submodules_used_through_their_parent_are_imported_explicitly():
    uses: dict[tuple[str, str], list[str]] = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        for pair in submodule_uses(path):
            uses.setdefault(pair, []).append(str(path.relative_to(ROOT)))
    missing = _missing_in_a_cold_interpreter(set(uses))
    assert not missing, {m: uses[tuple(m.rsplit(".", 1))] for m in missing}


def test_the_submodule_scan_sees_the_bug_of_issue_19(tmp_path):
    source = tmp_path / "cli.py"
    source.write_text("import importlib\n\ndef f():\n    return importlib.util.find_spec('x')\n")
    assert submodule_uses(source) == {("importlib", "util")}
    assert _missing_in_a_cold_interpreter({("importlib", "util")}) == ["importlib.util"]
    source.write_text("import importlib.util\n\ndef f():\n"
                      "    return importlib.util.find_spec('x')\n")
    assert submodule_uses(source) == set()


# -- the wheel --------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    proc = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
         "-w", str(out), str(ROOT)],
        capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    (built,) = out.glob("clare-*.whl")
    return built


@pytest.fixture(scope="module")
def installed(wheel, tmp_path_factory) -> Path:
    """A fresh virtual environment holding the wheel; its dependencies are this environment's
    site-packages, added as a plain path so that none of its .pth files (the editable finder
    among them) runs."""
    venv = tmp_path_factory.mktemp("venv")
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True,
                   timeout=120)
    site = Path(subprocess.run(
        [str(venv / "bin" / "python"), "-c", "import sysconfig; print(sysconfig.get_paths()"
         "['purelib'])"], capture_output=True, text=True, check=True).stdout.strip())
    with zipfile.ZipFile(wheel) as zf:
        zf.extractall(site)
    (site / "deps.pth").write_text(SITE + "\n")
    return venv


def _clare(venv: Path, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    """Run the ``clare`` console script as pip writes it: ``from clare.cli import main``."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONSTARTUP")}
    return subprocess.run(
        [str(venv / "bin" / "python"), "-c",
         "import sys; from clare.cli import main; sys.exit(main())", *args],
        capture_output=True, text=True, timeout=300, cwd=cwd, env=env)


def test_the_wheel_holds_the_package_data_and_not_the_tests(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    assert "clare/dsl/grammar.lark" in names
    assert "clare/_data/dsl.md" in names
    assert "clare/_data/examples/tasks/flag_return.clare" in names
    assert "clare/_data/examples/transcripts/four_flags_red.transcript.jsonl" in names
    assert "clare/_data/examples/explore/tasks/explore_ne.clare" in names  # one level deeper
    assert not any(n.startswith(("tests/", "benchmarks/", "docs/")) for n in names)
    meta = zipfile.ZipFile(wheel).read(
        next(n for n in names if n.endswith(".dist-info/METADATA"))).decode()
    for field in ("Requires-Python: >=3.11", "License-Expression: MIT", "Classifier:"):
        assert field in meta, field


def test_installed_clare_runs_its_commands_outside_the_checkout(installed, tmp_path):
    task = ROOT / "examples" / "tasks" / "four_flags_red.clare"
    out = _clare(installed, "check", str(task), cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert "ok (0 errors" in out.stdout
    out = _clare(installed, "trace", str(task), "found_red;found_red,found_switch", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().endswith("red -> switch -> goal")
    out = _clare(installed, "--version", cwd=tmp_path)
    from clare import __version__
    assert out.stdout.strip() == f"clare {__version__}"


def test_installed_clare_reads_its_data_from_the_package(installed, tmp_path):
    program = (
        "import clare, clare.bundled as b\n"
        "from clare.dsl.llm.prompt import dsl_reference, EXAMPLES_DIR\n"
        "assert 'site-packages' in clare.__file__, clare.__file__\n"
        "assert b.DSL_DOC.is_file() and not b.DSL_DOC.is_symlink()\n"
        "assert 'From the language documentation' in dsl_reference()\n"
        "print(len(list(EXAMPLES_DIR.glob('*.clare'))))\n"
    )
    proc = subprocess.run([str(installed / "bin" / "python"), "-c", program],
                          capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert int(proc.stdout) >= 6


def test_installed_clare_copies_out_every_example_the_checkout_has(installed, tmp_path):
    out = _clare(installed, "examples", "ex", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    tracked = subprocess.run(["git", "ls-files", "examples"], cwd=ROOT, capture_output=True,
                             text=True, check=True).stdout.split()
    copied = sorted(str(p.relative_to(tmp_path / "ex")) for p in (tmp_path / "ex").rglob("*")
                    if p.is_file())
    assert copied == sorted(str(Path(t).relative_to("examples")) for t in tracked)
    for t in tracked:
        assert (tmp_path / "ex" / Path(t).relative_to("examples")).read_bytes() == \
            (ROOT / t).read_bytes()
    out = _clare(installed, "check", "ex/tasks/four_flags_red.clare", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
