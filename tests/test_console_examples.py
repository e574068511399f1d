"""The ``$ clare ...`` examples of the README and docs/ print what they show (issue 15, item 9).

Every ``console`` block is read as a session: a line starting with ``$ clare`` is a command (a
trailing ``\\`` continues it, ``#`` starts a comment), and the lines up to the next command are
its output. A command runs, in-process, when every file it names exists in the checkout; its
output must equal the shown lines exactly. Commands about files the docs make up on the spot
(``broken.clare``) or that need a server are left to the tests of their own commands, and the
selection is printed so that a silently skipped block is visible.
"""

from __future__ import annotations

import re
import shlex
from dataclasses import dataclass
from pathlib import Path

import pytest

from clare.cli import main

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
#: commands whose output is a pure function of the checkout (no model, no server, no clock)
OFFLINE = {"check", "compile", "trace", "equiv", "show"}


@dataclass(frozen=True)
class Example:
    where: str           # file:line
    argv: tuple[str, ...]
    shown: str           # the output lines the doc shows


def examples() -> list[Example]:
    found = []
    for doc in DOCS:
        text = doc.read_text(encoding="utf-8")
        for block in re.finditer(r"^```console\n(.*?)^```", text, re.S | re.M):
            first = text.count("\n", 0, block.start(1)) + 1
            lines = block.group(1).splitlines()
            i = 0
            while i < len(lines):
                if not lines[i].startswith("$ clare "):
                    i += 1
                    continue
                start = i
                command = lines[i][2:]
                while command.endswith("\\") and i + 1 < len(lines):
                    i += 1
                    command = command[:-1] + " " + lines[i].strip()
                i += 1
                out = []
                while i < len(lines) and not lines[i].startswith("$ "):
                    out.append(lines[i])
                    i += 1
                argv = tuple(shlex.split(command, comments=True))[1:]
                found.append(Example(f"{doc.relative_to(ROOT)}:{first + start}", argv,
                                     "\n".join(out).strip("\n")))
    return found


def runnable(ex: Example) -> bool:
    if not ex.argv or ex.argv[0] not in OFFLINE:
        return False
    named = [a for a in ex.argv[1:] if a.endswith((".clare", ".json", ".toml"))
             and not _is_output(ex.argv, a)]
    return all((ROOT / a).is_file() for a in named)


def _is_output(argv: tuple[str, ...], arg: str) -> bool:
    i = argv.index(arg)
    return i > 0 and argv[i - 1] in ("-o", "--output")


ALL = examples()
RUN = [ex for ex in ALL if runnable(ex)]


def test_the_docs_have_runnable_console_examples():
    # README's tour alone has check, trace, show, compile and equiv; if this drops, the parser
    # above stopped finding them.
    assert {ex.argv[0] for ex in RUN} >= OFFLINE, [ex.where for ex in ALL]


@pytest.mark.parametrize("ex", RUN, ids=[ex.where for ex in RUN])
def test_console_example_prints_what_the_docs_show(ex, tmp_path, monkeypatch, capsys):
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    monkeypatch.chdir(tmp_path)
    code = main(list(ex.argv))
    out = capsys.readouterr()
    printed = (out.out + out.err).strip("\n")
    assert code in (0, 1), printed
    if ex.shown:
        assert printed == ex.shown
    for arg in ex.argv:
        if _is_output(ex.argv, arg):
            assert (tmp_path / arg).stat().st_size > 0
