"""One least-used-transition walk generator (clare.automata.walks) behind the verifier's words,
distillation's training walks and the Hypothesis strategy: the same seed still gives exactly the
walks of the three separate generators it replaced (digests recorded from them, on bundled
examples, before the merge), and the step obeys its rule."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import Phase, given, settings

from clare.automata.walks import TransitionTables, least_used, least_used_step, rng_choosers
from clare.distill.walks import WalkConfig, random_walks
from clare.dsl import check_text
from clare.verify import strategies as cst
from clare.verify.pair import Pair
from clare.verify.sul import DFASUL
from clare.verify.walks import WalkSampler

TASKS = Path(__file__).resolve().parents[2] / "examples" / "tasks"

#: sha256[:16] of the arrays each generator gave before the merge (commit 418aaef's code; the
#: Hypothesis one by this file's test run against 418aaef's clare/verify/strategies.py:
#: derandomized Hypothesis seeds from the test function's source, so it is this test's value)
BEFORE = {
    "flag_return/uniform": "36822935ee01b734",
    "flag_return/geometric_runs": "f02ec46319b27bb7",
    "flag_return/mixed": "28fa0aa8c7611e56",
    "three_switches/uniform": "b20fe373cfe00a30",
    "three_switches/geometric_runs": "0945b1e017aea053",
    "three_switches/mixed": "b0f3bf2a62893364",
    "distill/default": "9d8eac2160ae79aa",
    "distill/spread": "7905f6be4368ec36",
    "hypothesis/flag_return": "8b631aa806fc82b7",
}


def _load(name: str):
    return check_text((TASKS / f"{name}.clare").read_text(encoding="utf-8")).automaton


def _digest(*arrays: np.ndarray) -> str:
    d = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        d.update(str(a.dtype).encode())
        d.update(str(a.shape).encode())
        d.update(a.tobytes())
    return d.hexdigest()[:16]


@pytest.mark.parametrize("name", ["flag_return", "three_switches"])
def test_verification_words_of_a_seed_are_those_of_the_old_generator(name):
    a = _load(name)
    pair = Pair(a, DFASUL(a))
    s = WalkSampler(pair)
    got = {
        "uniform": _digest(*s.sample(64, 40, np.random.default_rng(0), a.initial)),
        "geometric_runs": _digest(*s.sample(32, 300, np.random.default_rng(1), a.initial,
                                            min_length=2, mean_length=48, run_mean=8.0)),
        "mixed": _digest(*WalkSampler(pair, noise=0.0).sample_mixed(
            50, np.random.default_rng(2), a.num_states - 1, 48, 512, 0.5, 8.0)),
    }
    assert got == {k.split("/")[1]: v for k, v in BEFORE.items() if k.startswith(name + "/")}


@pytest.mark.parametrize("label, config", [("default", WalkConfig(walks=200)),
                                           ("spread", WalkConfig(walks=100, spread=1.0,
                                                                 runs=0.5))])
def test_training_walks_of_a_seed_are_those_of_the_old_generator(label, config):
    family = [_load(n) for n in ("four_flags_blue", "four_flags_red", "flag_return")]
    events = sorted({e for a in family for e in a.events})
    b, _ = random_walks(family, events, config, np.random.default_rng(3))
    assert _digest(b.task, b.states, b.events, b.lengths, b.random_start) == BEFORE[
        f"distill/{label}"]


def test_hypothesis_walks_of_a_derandomized_run_are_those_of_the_old_strategy():
    a = _load("flag_return")
    seen: list = []

    @settings(max_examples=40, derandomize=True, database=None, phases=[Phase.generate],
              deadline=None)
    @given(cst.walks(a, max_length=10, events=a.events + ("other",)))
    def collect(word):
        seen.append(tuple(tuple(sorted(s)) for s in word))

    collect()
    assert len(seen) == 40
    assert hashlib.sha256(repr(seen).encode()).hexdigest()[:16] == BEFORE["hypothesis/flag_return"]


def test_least_used_picks_only_least_used_entries_and_every_one_of_them():
    rng = np.random.default_rng(0)
    used = np.array([[2.0, 1.0, 1.0, np.inf, 3.0]] * 400)
    picks = least_used(used, rng)
    assert set(picks.tolist()) == {1, 2}  # the two least used, never inf or more used
    assert 150 < int((picks == 1).sum()) < 250  # uniform between the tied two


def test_least_used_step_takes_every_transition_of_a_state_before_any_twice():
    a = _load("flag_return")
    tables = TransitionTables(a)
    rng = np.random.default_rng(0)
    for q in range(a.num_states):
        used: dict[tuple[int, int], int] = {}
        targets = tables.targets[q]
        taken = []
        for _ in range(len(targets)):
            t, c = least_used_step(tables, q, used, *rng_choosers(rng))
            assert int(tables.table[q, c]) == t  # the class drawn leads to the target
            taken.append(t)
        assert sorted(taken) == targets
        assert all(used[(q, t)] == 1 for t in targets)


def test_transition_tables_list_each_states_successors_and_the_classes_leading_there():
    a = _load("three_switches")
    tb = TransitionTables(a)
    table = np.asarray(a.table)
    for q in range(a.num_states):
        assert tb.targets[q] == sorted(set(table[q].tolist()))
        for t in tb.targets[q]:
            assert tb.to[q][t].tolist() == np.flatnonzero(table[q] == t).tolist()
            k = tb.num_classes_to[q, t]
            assert sorted(tb.classes[q, t, :k].tolist()) == tb.to[q][t].tolist()
            assert (tb.classes[q, t, k:] == -1).all()
        assert tb.successor[q].tolist() == [t in tb.targets[q] for t in range(a.num_states)]
    class_of = np.asarray(a.alphabet.class_of)
    for c, m in enumerate(tb.minterms):
        assert (class_of[m] == c).all() and len(m) == tb.num_minterms[c]


@pytest.mark.parametrize("name", ["flag_return", "three_switches"])
def test_vectorised_walks_take_a_least_used_transition_of_the_state_they_are_in(name):
    """The law of P along each word's own path: every step takes, among the transitions of the
    state it is in, one this word has used least (a transition leaving the state's strongly
    connected component counting as used once from the start)."""
    a = _load(name)
    s = WalkSampler(Pair(a, DFASUL(a)))
    tb = s.tables
    words, lengths = s.sample(100, 30, np.random.default_rng(7), a.initial, min_length=30)
    local = [a.events.index(e) for e in a.events]
    for w, n in zip(words, lengths, strict=True):
        path = a.run(list(w[:n, local]))
        used = tb.exits.astype(np.int64).copy()
        for q, t in zip(path[:-1], path[1:], strict=True):
            assert used[q, t] == min(used[q, u] for u in tb.targets[q])
            used[q, t] += 1
    assert {int(q) for w, n in zip(words, lengths, strict=True)
            for q in a.run(list(w[:n, local]))} == set(range(a.num_states))
