"""Drawing an automaton with Graphviz (through the ``graphviz`` package).

States are labelled with their descriptions (the state name is the node's id and tooltip),
accepting states are double-circled (two peripheries), a small point marks the initial state, and
each edge carries its guard as a readable label (:func:`clare.automata.guards.to_label`); edges
between the same two states are merged into one whose guard is their disjunction.

:func:`to_dot` needs no binary. :func:`render` writes ``.dot`` itself and runs a ``dot`` for
``.svg`` and ``.png``: a system Graphviz when there is one, else ``graphviz-pure`` (a Rust port
of Graphviz that pip installs with clare, so drawings need nothing but pip); without either it
raises :class:`~clare.errors.RenderError` with a clear message.
"""

from __future__ import annotations

import importlib.metadata
import os
import shutil
import subprocess
import textwrap
from pathlib import Path

import graphviz

from clare.automata import guards
from clare.automata.automaton import Automaton
from clare.errors import RenderError, UsageError

#: File suffixes :func:`render` can write.
FORMATS = ("dot", "gv", "svg", "png")
#: Descriptions are wrapped to this many characters per line.
WRAP = 28


def _label(text: str) -> str:
    return "\n".join(textwrap.wrap(text, WRAP)) or " "


def to_graph(a: Automaton) -> graphviz.Digraph:
    """The drawing as a :class:`graphviz.Digraph`."""
    g = graphviz.Digraph(name=a.name or "automaton")
    g.attr(rankdir="LR", fontname="Helvetica")
    g.attr("node", shape="ellipse", fontname="Helvetica", fontsize="11")
    g.attr("edge", fontname="Helvetica", fontsize="10")
    if a.task:
        g.attr(label=_label(a.task).replace("\n", " "), labelloc="t")
    g.node("__start__", label="", shape="point", width="0.08")
    for s in a.states:
        g.node(
            s.name,
            label=_label(s.description or s.name),
            tooltip=s.name,
            peripheries="2" if s.accepting else "1",
        )
    g.edge("__start__", a.states[a.initial].name)
    for q, edges in enumerate(a.edges):
        merged: dict[int, list[guards.Guard]] = {}
        for e in edges:
            merged.setdefault(e.target, []).append(e.guard)
        for target, gs in merged.items():
            guard = guards.disjoin(gs)
            if guard == guards.FALSE:
                continue
            g.edge(a.states[q].name, a.states[target].name, label=guards.to_label(guard))
    return g


def to_dot(a: Automaton) -> str:
    """DOT source of the drawing."""
    return to_graph(a).source


#: The pip-installable Graphviz (the ``graphviz-pure`` dependency): its command has ``dot``'s flags.
PURE_DOT = "graphviz-pure"


def dot_program() -> str | None:
    """The ``dot`` to run: a system Graphviz when there is one (the reference), else the
    ``graphviz-pure`` command that installs with clare (on PATH, or wherever pip put the
    distribution's script, so an environment that is not activated works too); None when
    neither is there."""
    found = shutil.which("dot") or shutil.which(PURE_DOT)
    if found:
        return found
    try:
        files = importlib.metadata.distribution(PURE_DOT).files or ()
    except importlib.metadata.PackageNotFoundError:
        return None
    for file in files:
        if file.name == PURE_DOT:
            path = Path(file.locate())
            if path.is_file() and os.access(path, os.X_OK):
                return str(path.resolve())
    return None


def dot_available() -> bool:
    return dot_program() is not None


def run_dot(source: str, fmt: str, timeout: float = 120.0) -> bytes:
    """``dot -T<fmt>`` of a DOT source (RenderError when no dot is there or it fails)."""
    program = dot_program()
    if program is None:
        raise RenderError(
            f"Graphviz's 'dot' is needed to write {fmt.upper()}, and it is not installed",
            hint="reinstall clare (its graphviz-pure dependency brings one), install Graphviz, "
                 "or write a .dot file",
        )
    try:
        out = subprocess.run([program, f"-T{fmt}"], input=source.encode("utf-8"),
                             capture_output=True, timeout=timeout, check=False)
    except (OSError, subprocess.TimeoutExpired) as err:
        raise RenderError(f"running {program} failed: {err}") from None
    if out.returncode != 0:
        raise RenderError(f"dot failed: {out.stderr.decode('utf-8', 'replace').strip()}")
    return out.stdout


def render(a: Automaton, path: str | Path) -> Path:
    """Write the drawing to ``path``; the suffix (.dot/.gv, .svg, .png) picks the format."""
    path = Path(path)
    fmt = path.suffix.lstrip(".").lower()
    if fmt not in FORMATS:
        raise UsageError(
            f"cannot draw to {path.name!r}", hint="use a .svg, .png or .dot file name"
        )
    source = to_dot(a)
    if fmt in ("dot", "gv"):
        path.write_text(source, encoding="utf-8")
        return path
    if not dot_available():
        raise RenderError(
            f"Graphviz's 'dot' is needed to write {fmt.upper()}, and it is not installed",
            hint="reinstall clare (its graphviz-pure dependency brings one), install Graphviz, "
                 "or write a .dot file",
        )
    path.write_bytes(run_dot(source, fmt))
    return path
