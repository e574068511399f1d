"""Shared automata for the verification tests, built with the IR directly (no DSL needed), and
the brute-force oracle the checkers' property tests compare with."""

from __future__ import annotations

import itertools
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import strategies as st

from clare.automata.automaton import Automaton, Edge, State
from clare.automata.guards import TRUE, AllOf, Has, Not, NotHas
from clare.threads import torch_threads
from clare.verify import strategies as cst
from clare.verify.sul import DFASUL

# test modules import helpers of this folder (external_models) under --import-mode=importlib
sys.path.insert(0, str(Path(__file__).parent))

FLAG_EVENTS = ("found_flag", "spotted_enemy", "on_base", "flag_dropped")


def flag_return() -> Automaton:
    """The thesis' "find the flag and return" task (4.6.1), as in examples/tasks."""
    return Automaton(
        events=FLAG_EVENTS,
        states=(
            State("explore", "Explore the environment to find the flag."),
            State("navigate_home", "Navigate back to base with the flag."),
            State("idle_at_base", "Stay idle at base.", accepting=True),
        ),
        initial=0,
        edges=(
            (Edge(Has("found_flag"), 1), Edge(NotHas("found_flag"), 0)),
            (
                Edge(Has("on_base"), 2),
                Edge(AllOf((Has("flag_dropped"), Not(Has("on_base")))), 0),
                Edge(AllOf((NotHas("on_base"), NotHas("flag_dropped"))), 1),
            ),
            (Edge(TRUE, 2),),
        ),
        task="Find the flag and bring it back to base.",
        name="flag_return",
    )


def flag_defend() -> Automaton:
    return Automaton(
        events=FLAG_EVENTS,
        states=(
            State("explore", "Explore the environment to find the flag."),
            State("defend_wide", "Defend the flag in a wide formation.", accepting=True),
            State("defend_tight", "Defend the flag in a tight formation.", accepting=True),
        ),
        initial=0,
        edges=(
            (Edge(Has("found_flag"), 1), Edge(NotHas("found_flag"), 0)),
            (Edge(Has("spotted_enemy"), 2), Edge(NotHas("spotted_enemy"), 1)),
            (Edge(Has("spotted_enemy"), 2), Edge(NotHas("spotted_enemy"), 1)),
        ),
        task="Find the flag and defend it.",
        name="flag_defend",
    )


@pytest.fixture
def flag_return_automaton() -> Automaton:
    return flag_return()


@pytest.fixture
def flag_defend_automaton() -> Automaton:
    return flag_defend()


class TinyGRU:
    """A small torch GRU tracker with the low-level API (``initial_hidden``, ``step_hidden``,
    ``decode``), trained here for a few seconds at most: deliberately under-trained."""

    def __init__(self, automaton: Automaton, hidden: int = 16, seed: int = 0) -> None:
        import torch

        torch.manual_seed(seed)
        self.automaton = automaton
        self.events = automaton.events
        self.labels = tuple(s.name for s in automaton.states)
        self.cell = torch.nn.GRUCell(len(self.events), hidden)
        self.head = torch.nn.Linear(hidden, automaton.num_states)
        self.hidden = hidden

    def initial_hidden(self, batch: int, sentence: str | None = None):
        import torch

        if sentence is not None:
            raise ValueError("this tiny GRU has no NL initialisation")
        return torch.zeros(batch, self.hidden)

    def step_hidden(self, h, events):
        return self.cell(events.float(), h)

    def decode(self, h):
        return self.head(h).argmax(dim=1)

    def train(self, steps: int, batch: int = 64, length: int = 8, seed: int = 0) -> float:
        """Adam on random words labelled by the automaton; returns the last loss."""
        import numpy as np

        rng = np.random.default_rng(seed)
        with torch_threads(1):  # tiny ops: the OpenMP pool only spins on a busy machine
            return self._train(steps, batch, length, rng)

    def _train(self, steps, batch, length, rng) -> float:
        import numpy as np
        import torch

        params = list(self.cell.parameters()) + list(self.head.parameters())
        opt = torch.optim.Adam(params, lr=0.02)
        loss = torch.tensor(0.0)
        table = np.asarray(self.automaton.table)
        reps = self.automaton.vectors(self.automaton.alphabet.representatives)
        for _ in range(steps):
            cls = rng.integers(0, self.automaton.alphabet.size, size=(batch, length))
            q = np.full(batch, self.automaton.initial)
            labels = []
            for t in range(length):
                q = table[q, cls[:, t]]
                labels.append(q)
            x = torch.as_tensor(reps[cls], dtype=torch.float32)
            y = torch.as_tensor(np.stack(labels, 1), dtype=torch.long)
            h = self.initial_hidden(batch)
            loss = torch.tensor(0.0)
            for t in range(length):
                h = self.step_hidden(h, x[:, t])
                loss = loss + torch.nn.functional.cross_entropy(self.head(h), y[:, t])
            opt.zero_grad()
            loss.backward()
            opt.step()
        return float(loss.detach()) / length


@pytest.fixture(scope="session")
def tiny_gru():
    """The :class:`TinyGRU` class (test modules cannot import conftest)."""
    return TinyGRU


@pytest.fixture(scope="session")
def undertrained_gru() -> TinyGRU:
    """flag_return's GRU after 60 Adam steps: it decodes 89-100% of the steps of random walks
    correctly (70% of 8-step walks entirely), but it is not the automaton yet."""
    model = TinyGRU(flag_return())
    model.train(60)
    return model


def draw_one_fault(data: st.DataObject) -> tuple[Automaton, DFASUL]:
    """A random automaton and its DFA system with one transition redirected (maybe to where it
    already went, so maybe no fault at all)."""
    a = data.draw(cst.automata(max_states=4, max_events=2, descriptions=None))
    q = data.draw(st.integers(0, a.num_states - 1))
    c = data.draw(st.integers(0, a.alphabet.size - 1))
    wrong = data.draw(st.integers(0, a.num_states - 1))
    return a, DFASUL(a, corrupt={(a.states[q].name, c): a.states[wrong].name})


def brute_force_shortest(a: Automaton, table, depth: int) -> int | None:  # noqa: ANN001
    """Word by word, no prefix sharing: the shortest class-word length <= ``depth`` at which
    ``table`` (a corrupted copy of ``a.table``) ends in another state than ``a``, or None."""
    for d in range(depth + 1):
        for word in itertools.product(range(a.alphabet.size), repeat=d):
            q = r = a.initial
            for c in word:
                q, r = a.table[q, c], table[r, c]
            if q != r:
                return d
    return None


class TupleStateSUL(DFASUL):
    """An exact system whose hidden state is a pair of arrays, joined by its own ``concat``
    (as the bundle SUL's is): a checker must join states the system's way."""

    def initial(self, batch, start=None):
        h = super().initial(batch, start)
        return h, h.copy()

    def step(self, h, events):
        nxt = super().step(h[0], events)
        return nxt, nxt.copy()

    def output(self, h):
        return super().output(h[0])

    def take(self, h, idx):
        return h[0][idx], h[1][idx]

    def concat(self, hs):
        return np.concatenate([x[0] for x in hs]), np.concatenate([x[1] for x in hs])
