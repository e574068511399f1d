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

from clare.automata.walks import (
    LeastUsedWalks,
    TransitionTables,
    least_used,
    least_used_step,
    minterm_bits,
    rng_choosers,
)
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


# -- the parts of P that the digests above do not reach (mutation survivors, issue 17) ---------


CYCLE = """TASK = "Go round the ring until told to leave."
EVENTS = ["x", "y"]
STATES = {"s0": "Ring 0.", "s1": "Ring 1.", "s2": "Ring 2.", "s3": "Ring 3.", "s4": "Ring 4.",
          "out": "Left the ring."}
INITIAL = "s0"
ACCEPTING = ["out"]
DELTA = {
    "s0": advance_if(has(x), "s1", "s0"),
    "s1": advance_if(has(x), "s2", "s1"),
    "s2": advance_if(has(x), "s3", "s2"),
    "s3": advance_if(has(x), "s4", "s3"),
    "s4": advance_case((has(y), "out"), (has(x), "s0"), default="s4"),
    "out": "out",
}
"""

IDLE = """TASK = "Wait."
EVENTS = ["ping"]
STATES = {"idle": "Wait here."}
INITIAL = "idle"
ACCEPTING = ["idle"]
DELTA = {"idle": "idle"}
"""


def test_exits_are_the_transitions_leaving_a_strongly_connected_component():
    """A five-state ring (two squarings of the one-step reachability to close it) left by one
    transition: that one alone starts as used once."""
    a = check_text(CYCLE).automaton
    tb = TransitionTables(a)
    names = [s.name for s in a.states]
    exits = {(names[q], names[t]) for q, t in zip(*np.nonzero(tb.exits), strict=True)}
    assert exits == {("s4", "out")}
    assert tb.exits.dtype == np.float64 and set(np.unique(tb.exits).tolist()) == {0.0, 1.0}


@pytest.mark.parametrize("name", ["flag_return", "three_switches", "hit_the_switch",
                                  "four_flags_blue"])
def test_successors_are_the_targets_of_at_least_one_class(name):
    a = _load(name)
    tb = TransitionTables(a)
    table = np.asarray(a.table)
    for q in range(a.num_states):
        assert np.flatnonzero(tb.successor[q]).tolist() == sorted(set(table[q].tolist()))
        assert tb.num_minterms.tolist() == [len(m) for m in tb.minterms]


def test_minterm_bits_are_the_read_events_values_as_bools_in_read_order():
    bits = minterm_bits(np.array([5, 2]), 3)
    assert bits.dtype == bool
    assert bits.tolist() == [[True, False, True], [False, True, False]]


def test_described_distribution_names_every_setting_and_the_default_noise():
    a = _load("flag_return")
    s = LeastUsedWalks(a, a.events + ("other",))
    assert s.noise == 0.5
    head = "coverage-biased walks (least-used transition first), "
    tail = ", class and minterm uniform"
    noise = ", unread events true with probability 0.5"
    assert s.describe(40) == head + "length uniform on 1..40" + tail + noise
    assert s.describe(40, run_mean=1.0) == s.describe(40)
    assert s.describe(300, 2, 48, 8.0) == (
        head + "length geometric with mean 48 (at least 2, cut at 300)" + tail
        + ", read events repeated in runs of geometric length, mean 8" + noise)
    assert s.describe(40, run_mean=1.5) == (
        head + "length uniform on 1..40" + tail
        + ", read events repeated in runs of geometric length, mean 1.5" + noise)


def test_uniform_words_are_max_length_wide_and_geometric_ones_as_wide_as_the_longest():
    a = _load("flag_return")
    s = LeastUsedWalks(a, a.events)
    words, lengths = s.sample(2, 40, np.random.default_rng(0), a.initial)
    assert words.shape == (2, 40, len(a.events)) and lengths.max() < 40
    words, lengths = s.sample(5, 400, np.random.default_rng(0), a.initial, mean_length=6)
    assert words.shape == (5, int(lengths.max()), len(a.events)) and lengths.max() < 400
    words, lengths = s.sample(0, 400, np.random.default_rng(0), a.initial, mean_length=6)
    assert words.shape == (0, 0, len(a.events)) and lengths.shape == (0,)


def test_lengths_start_at_one_by_default_and_are_the_minimum_when_the_mean_is():
    rng = np.random.default_rng(0)
    assert set(LeastUsedWalks.lengths(500, 3, rng).tolist()) == {1, 2, 3}
    assert set(LeastUsedWalks.lengths(500, 100, rng, min_length=3, mean_length=3).tolist()) == {3}
    assert LeastUsedWalks.lengths(500, 100, rng, min_length=3, mean_length=4).max() > 4


def test_words_of_automata_reading_every_event_or_none():
    """No unread event (hit_the_switch reads its one event) or no read one (a task that waits):
    the words still follow the spec, and the unread event is noise."""
    a = _load("hit_the_switch")
    words, lengths = LeastUsedWalks(a, a.events).sample(50, 8, np.random.default_rng(0),
                                                        a.initial)
    # step 0 stays (the exit counts as used once), step 1 presses or not, as a tie
    assert words.shape == (50, 8, 1) and not words[:, 0].any()
    assert words[:, 1].any() and not words[:, 1].all()
    idle = check_text(IDLE).automaton
    assert idle.alphabet.read == ()
    words, lengths = LeastUsedWalks(idle, idle.events).sample(400, 8, np.random.default_rng(0),
                                                              idle.initial)
    assert 0.4 < words.sum() / lengths.sum() < 0.6
    assert not words[np.arange(8)[None, :] >= lengths[:, None]].any()


def _repeats(words: np.ndarray, lengths: np.ndarray, cols: np.ndarray) -> float:
    """The fraction of steps after the first whose read events equal the step before's."""
    same = (words[:, 1:, cols] == words[:, :-1, cols]).all(axis=2)
    inside = np.arange(1, words.shape[1])[None, :] < lengths[:, None]
    return float(same[inside].mean())


def test_runs_repeat_the_read_events_already_at_a_run_mean_of_one_and_a_half():
    a = _load("three_switches")
    s = LeastUsedWalks(a, a.events)
    plain = _repeats(*s.sample(500, 30, np.random.default_rng(0), a.initial), s.read_cols)
    runs = _repeats(*s.sample(500, 30, np.random.default_rng(0), a.initial, run_mean=1.5),
                    s.read_cols)
    # a run of geometric length, mean 1.5, repeats a third of the steps on top of chance
    assert runs > plain + 0.2


@pytest.mark.parametrize("run_mean", [1.0, 2.0])
def test_mixed_words_are_the_plain_words_then_the_words_in_runs(run_mean):
    a = _load("flag_return")
    s = LeastUsedWalks(a, a.events)
    words, lengths = s.sample_mixed(10, np.random.default_rng(5), a.initial, 6.0, 50, 0.3,
                                    run_mean)
    rng = np.random.default_rng(5)
    k = 3 if run_mean > 1 else 0
    parts = [s.sample(10 - k, 50, rng, a.initial, mean_length=6.0)]
    if k:
        parts.append(s.sample(k, 50, rng, a.initial, mean_length=6.0, run_mean=run_mean))
    assert lengths.tolist() == [n for _, ln in parts for n in ln.tolist()]
    assert words.shape == (10, int(lengths.max()), len(a.events))
    row = 0
    for w, _ in parts:
        assert (words[row : row + len(w), : w.shape[1]] == w).all()
        assert not words[row : row + len(w), w.shape[1]:].any()
        row += len(w)
