"""CI runs what the README tells a newcomer to run, with the tested version set."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _test_command(text: str) -> str:
    (line,) = [ln for ln in text.splitlines() if "python -m pytest" in ln and "venv" in ln]
    return line.strip()


def test_ci_runs_the_readme_test_command_exactly():
    assert _test_command((ROOT / ".ci" / "run").read_text()) == \
        _test_command((ROOT / "README.md").read_text())


def test_both_readme_commands_install_the_tested_version_set():
    readme = (ROOT / "README.md").read_text()
    installs = re.findall(r"^python3 -m venv \.venv && \.venv/bin/pip install [^\n]*", readme, re.M)
    assert len(installs) >= 2
    assert all("-c constraints.txt" in line for line in installs[:2])
    pins = [ln for ln in (ROOT / "constraints.txt").read_text().splitlines()
            if ln and not ln.startswith("#")]
    assert pins and all(re.fullmatch(r"[A-Za-z0-9_.\-]+==[^\s]+", ln) for ln in pins), pins
