"""Hypothesis strategies for property-based tests of automata, trackers and tools around them.

One public module (clare's own tests and its users' use the same strategies); it is also
importable as ``clare.verify.strategies``, the path the README documents, which re-exports it.

All the word strategies take an :class:`~clare.automata.Automaton`:

- :func:`event_sets` / :func:`event_vectors`: one step, as a frozenset of true event names or a
  bool vector (``events`` may be a wider order, e.g. a family's); :func:`steps`: one step over
  plain event names;
- :func:`class_steps`: one step per alphabet class (its representative);
- :func:`words`: words up to a length, of either kind of step;
- :func:`walks`: walks biased to cover every transition (least-used transition first: the rule
  of :mod:`clare.automata.walks`, with Hypothesis's draws as the source of randomness);
- :func:`automata`: random complete automata built the way the task language builds them: each
  state has an ``advance_case``-like list of (guard, target) branches plus a default, compiled
  first-match to explicitly disjoint guards (branch j and not the earlier ones), with guards of
  varied shapes (:func:`guard_trees`: ``Not``, nested ``all_of``/``any_of``, constants) and
  descriptions drawn from a small pool so that some states share labels and minimisation has
  work to do (``descriptions=None``: one description per state);
- :func:`task_files`: random task-language text; :func:`tasks`: (text, automaton) pairs.

Example::

    from hypothesis import given
    from clare.verify import strategies as cst

    @given(cst.walks(my_automaton, max_length=20))
    def test_tracker_follows(word):
        assert tracker_states(word) == my_automaton.run(word)
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from hypothesis import strategies as st

from clare.automata import guards as g
from clare.automata.automaton import Automaton, Edge, State
from clare.automata.walks import TransitionTables, least_used_step

__all__ = [
    "DESCRIPTIONS", "EVENTS", "automata", "class_steps", "disjoint_edges", "event_sets",
    "event_vectors", "guard_trees", "guards", "steps", "task_files", "tasks", "walks", "words",
]

EVENTS = ("a", "b", "c")
DESCRIPTIONS = ("Explore.", "Go home.", "Wait.")


# -- steps and words ------------------------------------------------------------------------------


def steps(events: Sequence[str] = EVENTS) -> st.SearchStrategy[frozenset[str]]:
    """One step over event names: the set of events true in it."""
    names = list(events)
    return st.frozensets(st.sampled_from(names)) if names else st.just(frozenset())


def event_sets(automaton: Automaton, events: Sequence[str] | None = None):
    """One step: any subset of ``events`` (default the automaton's), as a frozenset."""
    return steps(automaton.events if events is None else events)


def event_vectors(automaton: Automaton, events: Sequence[str] | None = None):
    """One step as a bool vector over ``events`` (default the automaton's, declared order)."""
    n = len(automaton.events if events is None else events)
    return st.lists(st.booleans(), min_size=n, max_size=n).map(lambda b: np.asarray(b, bool))


def class_steps(automaton: Automaton):
    """One step per alphabet class: the class's representative event set."""
    return st.sampled_from(automaton.alphabet.representatives)


def words(
    automaton: Automaton | None = None,
    max_length: int = 12,
    min_length: int = 0,
    by_class: bool = False,
    events: Sequence[str] | None = None,
):
    """Words (lists of event sets) of length ``min_length..max_length``; ``by_class`` draws only
    class representatives (the exhaustive check's alphabet). Without an automaton: words over
    ``events`` (default :data:`EVENTS`)."""
    if automaton is None:
        step = steps(EVENTS if events is None else events)
    else:
        step = class_steps(automaton) if by_class else event_sets(automaton, events)
    return st.lists(step, min_size=min_length, max_size=max_length)


@st.composite
def walks(
    draw,
    automaton: Automaton,
    max_length: int = 16,
    min_length: int = 1,
    start: str | None = None,
    events: Sequence[str] | None = None,
):
    """Coverage-biased walks: at each state, the next transition is drawn among those this walk
    has used least, then a class and a minterm leading there (:mod:`clare.automata.walks`);
    other events of ``events`` (those the automaton does not read) are drawn freely. Shrinks
    towards short walks."""
    length = draw(st.integers(min_length, max_length))
    tables = TransitionTables(automaton)
    read = automaton.alphabet.read
    unread = [e for e in (automaton.events if events is None else events) if e not in set(read)]
    q = automaton.initial if start is None else automaton.state_index(start)

    def pick_least(counts: np.ndarray) -> int:
        return draw(st.sampled_from(np.flatnonzero(counts == counts.min()).tolist()))

    def pick(options: np.ndarray) -> int:
        return draw(st.sampled_from(options.tolist()))

    used: dict[tuple[int, int], int] = {}
    out: list[frozenset[str]] = []
    for _ in range(length):
        target, cls = least_used_step(tables, q, used, pick_least, pick)
        m = pick(tables.minterms[cls])
        step = {e for i, e in enumerate(read) if (m >> i) & 1}
        if unread:
            step |= draw(st.frozensets(st.sampled_from(unread)))
        out.append(frozenset(step))
        q = target
    return out


# -- automata -------------------------------------------------------------------------------------


def guard_trees(events: tuple[str, ...], max_leaves: int = 4) -> st.SearchStrategy[g.Guard]:
    """Random guard trees over ``events``."""
    literal = st.sampled_from(events).flatmap(lambda e: st.sampled_from((g.Has(e), g.NotHas(e))))
    return st.recursive(
        literal | st.sampled_from((g.TRUE, g.FALSE)),
        lambda inner: st.one_of(
            st.lists(inner, min_size=1, max_size=3).map(lambda ps: g.AllOf(tuple(ps))),
            st.lists(inner, min_size=1, max_size=3).map(lambda ps: g.AnyOf(tuple(ps))),
            inner.map(g.Not),
        ),
        max_leaves=max_leaves,
    )


def disjoint_edges(branches: list[tuple[g.Guard, int]], default: int) -> tuple[Edge, ...]:
    """First-match branches and a default as explicitly disjoint edges (thesis 4.1.1)."""
    edges = []
    earlier: list[g.Guard] = []
    for guard, target in branches:
        edges.append(Edge(g.conjoin([guard] + [g.Not(p) for p in earlier]), target))
        earlier.append(guard)
    edges.append(Edge(g.conjoin([g.Not(p) for p in earlier]), default))
    return tuple(edges)


@st.composite
def automata(
    draw: st.DrawFn,
    min_states: int = 1,
    max_states: int = 6,
    events: tuple[str, ...] = EVENTS,
    descriptions: tuple[str, ...] | None = DESCRIPTIONS,
    max_events: int | None = None,
    max_branches: int = 3,
) -> Automaton:
    """A random complete automaton (module docstring). ``max_events``: the automaton declares
    the first k of ``events``, k drawn from 1..max_events (default: all of them);
    ``descriptions=None``: state i is described as "Do sub-task number i." (all distinct, as
    NL initialisation from descriptions needs)."""
    if max_events is not None:
        events = events[: draw(st.integers(1, min(max_events, len(events))))]
    n = draw(st.integers(min_states, max_states))
    states = tuple(
        State(
            name=f"s{i}",
            description=(f"Do sub-task number {i}." if descriptions is None
                         else draw(st.sampled_from(descriptions))),
            accepting=draw(st.booleans()),
        )
        for i in range(n)
    )
    target = st.integers(0, n - 1)
    edges = []
    for _ in range(n):
        branches = draw(st.lists(st.tuples(guard_trees(events), target), max_size=max_branches))
        edges.append(disjoint_edges(branches, draw(target)))
    return Automaton(events=events, states=states, initial=draw(target), edges=tuple(edges),
                     task="A random task.", name="random")


# -- task files -----------------------------------------------------------------------------------


def _literal(events: Sequence[str]):
    return st.builds(lambda e, pos: g.Has(e) if pos else g.NotHas(e), st.sampled_from(events),
                     st.booleans())


def guards(events: Sequence[str]):
    """Small guards the task language can write: a literal, or all_of/any_of of two or three
    literals."""
    lit = _literal(events)
    parts = st.lists(lit, min_size=2, max_size=3).map(tuple)
    return st.one_of(lit, parts.map(g.AllOf), parts.map(g.AnyOf))


@st.composite
def _structures(draw, max_states: int, max_events: int, max_branches: int):
    """(events, states, branches per state [(guard, target)], default targets, accepting,
    initial): the shape a task file and its automaton are both built from."""
    n_events = draw(st.integers(1, max_events))
    n_states = draw(st.integers(1, max_states))
    events = tuple(f"e{i}" for i in range(n_events))
    branches, defaults = [], []
    for _ in range(n_states):
        k = draw(st.integers(0, max_branches))
        branches.append([(draw(guards(events)), draw(st.integers(0, n_states - 1)))
                         for _ in range(k)])
        defaults.append(draw(st.integers(0, n_states - 1)))
    accepting = draw(st.lists(st.booleans(), min_size=n_states, max_size=n_states))
    initial = draw(st.integers(0, n_states - 1))
    return events, n_states, branches, defaults, accepting, initial


def _automaton(shape) -> Automaton:
    events, n_states, branches, defaults, accepting, initial = shape
    edges = []
    for branch, default in zip(branches, defaults, strict=True):
        gs = [guard for guard, _ in branch]
        state_edges = [Edge(g.conjoin([guard] + [g.negate(b) for b in gs[:j]]), t)
                       for j, (guard, t) in enumerate(branch)]
        state_edges.append(Edge(g.conjoin([g.negate(b) for b in gs]), default))
        edges.append(tuple(state_edges))
    states = tuple(
        State(f"s{i}", f"Do sub-task number {i}.", accepting[i]) for i in range(n_states)
    )
    return Automaton(events=events, states=states, initial=initial, edges=tuple(edges),
                     task="A random task.", name="random")


def _guard_text(guard: g.Guard) -> str:
    if isinstance(guard, g.Has):
        return f'has("{guard.event}")'
    if isinstance(guard, g.NotHas):
        return f'not_has("{guard.event}")'
    name = "all_of" if isinstance(guard, g.AllOf) else "any_of"
    return f"{name}(" + ", ".join(_guard_text(p) for p in guard.parts) + ")"


def _task_text(shape) -> str:
    events, n_states, branches, defaults, accepting, initial = shape
    lines = ['TASK = "A random task."', "EVENTS = [" + ", ".join(f'"{e}"' for e in events) + "]",
             "STATES = {"]
    lines += [f'    "s{i}": "Do sub-task number {i}.",' for i in range(n_states)]
    lines += ["}", f'INITIAL = "s{initial}"',
              "ACCEPTING = [" + ", ".join(f'"s{i}"' for i in range(n_states) if accepting[i])
              + "]", "DELTA = {"]
    for i, (branch, default) in enumerate(zip(branches, defaults, strict=True)):
        if not branch:
            body = f'"s{default}"'
        else:
            cases = ", ".join(f'({_guard_text(guard)}, "s{t}")' for guard, t in branch)
            body = f'advance_case({cases}, default="s{default}")'
        lines.append(f'    "s{i}": {body},')
    lines.append("}")
    return "\n".join(lines) + "\n"


def tasks(max_states: int = 4, max_events: int = 3, max_branches: int = 3):
    """Pairs (task-file text, the automaton it means), for testing tools that read task files;
    guards of the shapes the task language writes (:func:`guards`)."""
    return _structures(max_states, max_events, max_branches).map(
        lambda shape: (_task_text(shape), _automaton(shape))
    )


def task_files(max_states: int = 4, max_events: int = 3, max_branches: int = 3):
    """Random valid task files (text in the task language, ``advance_case`` with first-match
    branches); they compile to the automata :func:`tasks` pairs them with."""
    return tasks(max_states, max_events, max_branches).map(lambda pair: pair[0])
