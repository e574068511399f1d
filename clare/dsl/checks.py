"""Semantic checks of a compiled task: the warnings W101-W106 and the note I201.

Guards are decided exactly, by evaluating them on every assignment of the events they read
(at most ``MAX_READ_EVENTS`` per transition, as the IR's lowering); graph properties are read
off the lowered table ``a.table`` (thesis 4.1.1: one successor per state and event vector).
"""

from __future__ import annotations

import numpy as np

from clare.automata import guards as g
from clare.automata.automaton import MAX_READ_EVENTS, Automaton
from clare.automata.paths import distance_to_accept
from clare.automata.table import lower, reachable
from clare.dsl import ast
from clare.dsl.compiler import guards_of, to_guard, transition_guards
from clare.dsl.diagnostics import Diagnostic, make


class _Space:
    """Every assignment of a few events, as columns for ``guards.evaluate_columns``."""

    def __init__(self, events: list[str]) -> None:
        self.events = events
        self.size = 1 << len(events)
        m = np.arange(self.size, dtype=np.int64)
        self.columns = {e: ((m >> i) & 1).astype(bool) for i, e in enumerate(events)}

    def eval(self, guard: g.Guard) -> np.ndarray:
        return g.evaluate_columns(guard, self.columns, self.size)

    def example(self, mask: np.ndarray) -> list[str]:
        """The events true in the smallest assignment where ``mask`` holds."""
        m = int(np.flatnonzero(mask)[0])
        return [e for i, e in enumerate(self.events) if (m >> i) & 1]


def _events_text(events: list[str] | frozenset[str]) -> str:
    """``on {a, b}``, or ``when no event holds``."""
    events = sorted(events)
    return "on {" + ", ".join(events) + "}" if events else "when no event holds"


def check(task: ast.Task, a: Automaton, file: str = "<string>") -> list[Diagnostic]:
    """All warnings and notes of a task whose names resolve and whose IR lowered."""
    out: list[Diagnostic] = []

    def warn(code: str, message: str, span: ast.Span, hint: str | None = None) -> None:
        out.append(make(code, message, span.line, span.column, hint, file))

    _check_guards(task, warn)
    _check_graph(task, a, warn)
    read: set[str] = set()
    for edges in a.edges:
        for edge in edges:
            read |= g.events_read(edge.guard)
    for event in task.events:
        if event.name not in read:
            warn("I201", f'event "{event.name}" is declared but no guard reads it', event.span,
                 "fine when the environment reports it for other tasks; otherwise remove it")
    return out


def _check_guards(task: ast.Task, warn) -> None:
    for entry in task.delta:
        transition = entry.transition
        sources = transition_guards(transition)
        if not sources:
            continue
        events = sorted({sub.event.name for b in sources for sub in guards_of(b)
                         if isinstance(sub, ast.Has | ast.NotHas)})
        if len(events) > MAX_READ_EVENTS:
            continue  # too many to enumerate; the IR's lowering reports it (E014)
        space = _Space(events)
        state = entry.state.name
        if isinstance(transition, ast.AdvanceIf):
            value = space.eval(to_guard(transition.guard))
            if not value.any():
                warn("W103", f'the guard of "{state}" can never hold; "{transition.then.name}" '
                     "is never entered from here", transition.guard.span,
                     "a guard cannot require an event and its absence at once")
            elif value.all():
                warn("W105", f'the guard of "{state}" always holds; its third argument '
                     f'"{transition.otherwise.name}" is never taken', transition.guard.span,
                     "check the guard, or write the state name alone")
            else:
                _nested_unsat(transition.guard, space, state, warn)
            continue
        assert isinstance(transition, ast.AdvanceCase)
        covered = np.zeros(space.size, dtype=bool)
        for j, case in enumerate(transition.cases, start=1):
            value = space.eval(to_guard(case.guard))
            if not value.any():
                warn("W103", f'case {j} of "{state}" has a guard that can never hold',
                     case.guard.span, "a guard cannot require an event and its absence at once")
            elif not (value & ~covered).any():
                warn("W104", f'case {j} of "{state}" can never fire: earlier cases take every '
                     "event vector where its guard holds (the first matching case wins)",
                     case.span, "reorder the cases or make the earlier guards narrower")
            else:
                _nested_unsat(case.guard, space, state, warn)
            covered |= value
        if covered.all():
            warn("W105", f'the default "{transition.default.name}" of "{state}" is never '
                 "taken: the cases cover every event vector", transition.default.span,
                 "check the guards; a default that can never fire hides a mistake")


def _nested_unsat(guard: ast.Guard, space: _Space, state: str, warn) -> None:
    for sub in guards_of(guard)[1:]:
        if isinstance(sub, ast.AllOf | ast.AnyOf) and not space.eval(to_guard(sub)).any():
            warn("W103", f'a part of a guard of "{state}" can never hold', sub.span,
                 "a guard cannot require an event and its absence at once")
            return


def _check_graph(task: ast.Task, a: Automaton, warn) -> None:
    table = a.table
    n = a.num_states
    reach = reachable(lower(a))
    decls = {d.name.name: d for d in task.states}
    for q in range(n):
        if not reach[q]:
            name = a.states[q].name
            warn("W101", f'state "{name}" is unreachable from the initial state '
                 f'"{a.states[a.initial].name}"', decls[name].name.span,
                 "add a transition into it, or remove it")

    accepting = a.accepting
    if not accepting:
        warn("W102", "no state is accepting, so the task can never be completed",
             task.section_span("ACCEPTING"), "list the final state(s) in ACCEPTING")
    else:
        live = distance_to_accept(a) < n
        for q in range(n):
            if reach[q] and not live[q]:
                name = a.states[q].name
                warn("W102", f'no accepting state can be reached from "{name}"',
                     decls[name].name.span,
                     "a dead end: add a way on, or make it accepting if the task ends here")

    deltas = {d.state.name: d for d in task.delta}
    for q in sorted(accepting):
        leaving = [c for c in range(table.shape[1]) if int(table[q, c]) not in accepting]
        if leaving:
            c = leaving[0]
            name = a.states[q].name
            target = a.states[int(table[q, c])].name
            warn("W106", f'accepting state "{name}" is not absorbing: '
                 f'{_events_text(a.alphabet.representatives[c])} it goes to "{target}", '
                 "which is not accepting", deltas[name].state.span,
                 f'an accepting state means the task is done; stay there ("{name}": "{name}") '
                 "or drop it from ACCEPTING")
