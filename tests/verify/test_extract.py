"""Extraction: L* on the system recovers the spec when it is right, a real cex when not."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from clare.verify import extract
from clare.verify import strategies as cst
from clare.verify.emulator import DFAEmulator
from clare.verify.pair import Pair
from clare.verify.sul import DFASUL

from .conftest import TupleStateSUL


def test_extraction_of_an_exact_emulator_is_the_spec(flag_return_automaton):
    a = flag_return_automaton
    x = extract.extract(Pair(a, DFAEmulator(a).sul()))
    assert x.verdict.passed
    assert x.automaton.num_states == a.num_states
    assert [s.name for s in x.automaton.states] == [s.name for s in a.states]
    assert x.difference(a) is None


@settings(max_examples=20, deadline=None)
@given(st.data())
def test_extraction_agrees_exactly_when_the_system_is_the_spec(data):
    a = data.draw(cst.automata(max_states=4, max_events=2, descriptions=None))
    x = extract.extract(Pair(a, DFASUL(a)))
    assert x.verdict.passed
    assert x.difference(a) is None


def test_extracted_machine_of_a_corrupted_model_shows_the_fault(flag_return_automaton):
    a = flag_return_automaton
    model = DFAEmulator(a)
    with torch.no_grad():
        model.transition.weight[2, model.unit("navigate_home", 4)] = 2.0
    x = extract.extract(Pair(a, model.sul()))
    cex = x.verdict.counterexample
    assert cex.word == (frozenset({"found_flag"}), frozenset({"flag_dropped"}))
    # the extracted machine follows the tracker on the counterexample, not the spec
    path = x.automaton.run([set(s) for s in cex.word])
    assert x.outputs[path[-1]] == cex.got
    assert x.difference(a) == list(cex.word)


# -- the verdict, the extracted automaton and its guards, exactly (mutation survivors) ---------


def test_extraction_verdict_records_parameters_counts_and_statement(flag_return_automaton):
    from clare.verify.sul import Start

    a = flag_return_automaton
    x = extract.extract(Pair(a, DFASUL(a)), start=Start("explore"), max_rounds=7,
                        extra_states=1, conformance_words=4, seed=2)
    v = x.verdict
    assert v.passed and v.method == "extract"
    assert v.parameters == {
        "algorithm": "L* (Angluin 1987, AALpy), Moore outputs = decoded state",
        "conformance": "W-method, 1 extra state(s), then 4 statistical words after every "
                       "state's access word",
        "extra_states": 1, "conformance_words": 4,
        "start": {"state": "explore", "sentence": None}, "max_rounds": 7}
    states = len(extract.access_words(Pair(a, DFASUL(a)), Start("explore")))
    assert v.counts["extracted_states"] == a.num_states == x.automaton.num_states
    assert v.counts["conformance_walks"] == 4 * states
    assert v.counts["rounds"] >= 1 and v.counts["refuted_hypotheses"] == v.counts["rounds"] - 1
    assert v.counts["membership_queries"] > 0 and v.counts["steps"] > 0
    assert v.counts["conformance_words"] > 0
    assert v.statement == (
        f"the Moore machine learned from the tracker ({a.num_states} states) is equivalent to "
        "the spec (exact product check), and the tracker passes the W-method suite for up to 1 "
        "extra state(s) and 4 statistical words from every state")
    assert v.extra == {"extracted_states": [s.name for s in x.automaton.states]}
    assert x.automaton.name == f"{a.name}_extracted" and x.automaton.task == a.task
    assert extract.extract(Pair(a, DFASUL(a)), name="mine").automaton.name == "mine"


def test_no_statistical_conformance_words_when_asked_for_none(flag_return_automaton):
    a = flag_return_automaton
    v = extract.check(Pair(a, DFASUL(a)), conformance_words=0)
    assert v.passed and v.counts["conformance_walks"] == 0
    assert v.parameters["conformance_words"] == 0


def test_extracted_automaton_keeps_the_specs_descriptions_acceptance_and_initial_state(
        flag_return_automaton):
    a = flag_return_automaton
    x = extract.extract(Pair(a, DFASUL(a)))
    assert x.automaton.initial == 0 and x.outputs[0] == a.states[a.initial].name
    for s in x.automaton.states:
        spec = a.states[a.state_index(s.name)]
        assert (s.description, s.accepting) == (spec.description, spec.accepting)
    # the extracted guards mean what the spec's classes mean: the same runs
    for w in ([], [{"found_flag"}], [{"found_flag"}, {"on_base"}], [{"found_flag", "on_base"}]):
        assert x.outputs[x.automaton.run(w)[-1]] == a.names(a.run(w))[-1]


def test_access_words_are_shortest_class_words_to_every_reachable_state(flag_return_automaton):
    a = flag_return_automaton
    pair = Pair(a, DFASUL(a))
    access = extract.access_words(pair, None)
    table = np.asarray(a.table)
    assert set(access) == set(range(a.num_states))
    assert access[a.initial].tolist() == []
    for q, word in access.items():
        s = a.initial
        for c in word:
            s = int(table[s, c])
        assert s == q
    # breadth-first: no state is reached by a shorter word than its access word
    depth = {a.initial: 0}
    frontier = [a.initial]
    while frontier:
        nxt = []
        for s in frontier:
            for t in table[s]:
                if int(t) not in depth:
                    depth[int(t)] = depth[s] + 1
                    nxt.append(int(t))
        frontier = nxt
    assert {q: len(w) for q, w in access.items()} == depth


def test_class_guard_is_true_exactly_on_the_minterms_of_its_classes(flag_return_automaton):
    a = flag_return_automaton
    class_of = np.asarray(a.alphabet.class_of)
    read = a.alphabet.read
    from clare.automata.guards import TRUE, evaluate

    assert extract.class_guard(a, list(range(a.alphabet.size))) == TRUE
    for classes in ([0], [1], [0, 2], list(range(1, a.alphabet.size))):
        guard = extract.class_guard(a, classes)
        for m in range(len(class_of)):
            values = {e: bool((m >> i) & 1) for i, e in enumerate(read)}
            assert evaluate(guard, values) == (int(class_of[m]) in classes), (classes, m)


def test_cover_gives_prime_implicants_covering_exactly_the_on_set():
    # f(x0, x1, x2) = x0 or (x1 and x2): primes x0 (care 001) and x1 x2 (care 110)
    on = [m for m in range(8) if m & 1 or (m & 6) == 6]
    cover = extract._cover(on, 3)
    assert sorted(cover) == [(0b001, 0b001), (0b110, 0b110)]
    assert extract._cover([0b101], 3) == [(0b111, 0b101)]
    assert sorted(extract._cover(list(range(8)), 3)) == [(0, 0)]
    # x1 x2 or (not x2, not x1, x0): 001 alone is prime though 111 = 110 ^ 001 merges
    assert sorted(extract._cover([0b111, 0b110, 0b001], 3)) == [(0b110, 0b110),
                                                                (0b111, 0b001)]



def test_access_words_start_at_the_start_they_are_given(flag_return_automaton):
    from clare.verify.sul import Start

    a = flag_return_automaton
    access = extract.access_words(Pair(a, DFASUL(a)), Start("navigate_home"))
    assert access[a.state_index("navigate_home")].tolist() == []
    assert len(access[a.initial]) >= 1


def test_conformance_from_a_start_compares_the_system_from_that_start(flag_return_automaton):
    from clare.verify.sul import Start

    a = flag_return_automaton
    cex, counts = extract.conformance(Pair(a, DFASUL(a)), Start("navigate_home"), 1)
    # an exact system: not even a candidate disagreement to confirm
    assert cex is None and counts["unconfirmed"] == 0 and counts["words"] > 0


def test_conformance_counterexamples_are_named_after_extraction(flag_return_automaton):
    a = flag_return_automaton
    bad = Pair(a, DFASUL(a, corrupt={("navigate_home", 4): "navigate_home"}))
    cex, _ = extract.conformance(bad, None, 1)
    assert cex is not None and cex.method == "extract" and cex.confirmed
    walk_cex, counts = extract.walk_conformance(bad, None, 8, seed=0)
    # the fault needs a non-empty event vector: the walks must carry their events
    assert walk_cex is not None and walk_cex.method == "extract"
    assert any(walk_cex.word) and counts["words"] == 8 * a.num_states


def test_refuted_hypotheses_are_every_round_but_the_last(flag_return_automaton):
    from clare.dsl import check_text

    tasks = Path(__file__).resolve().parents[2] / "examples" / "tasks"
    for name in ("three_switches", "hit_the_switch", "flag_return"):
        a = check_text((tasks / f"{name}.clare").read_text(encoding="utf-8")).automaton
        v = extract.check(Pair(a, DFASUL(a)), conformance_words=0)
        assert v.passed and v.counts["refuted_hypotheses"] == v.counts["rounds"] - 1


def test_check_and_counterexample_pass_every_option_on(monkeypatch):
    seen = []

    def spy(pair, start=None, max_rounds=50, name="", extra_states=3, conformance_words=256,
            seed=0):
        seen.append((pair, start, max_rounds, extra_states, conformance_words))
        return type("X", (), {"verdict": type("V", (), {"counterexample": "cex"})()})()

    monkeypatch.setattr(extract, "extract", spy)
    extract.check("pair", "start", 7, extra_states=2, conformance_words=5)
    assert seen[-1] == ("pair", "start", 7, 2, 5)
    assert extract.counterexample("pair", "start") == "cex"
    assert seen[-1][:2] == ("pair", "start")



def test_extraction_seconds_are_a_float_of_milliseconds(flag_return_automaton):
    a = flag_return_automaton
    secs = extract.check(Pair(a, DFASUL(a)), conformance_words=0).counts["seconds"]
    assert isinstance(secs, float) and round(secs, 3) == secs


# -- the oracle's refutation count and the names of split states (mutation survivors) ----------


def _moore(pair: Pair, outputs: list[str], delta: list[list[int]]):
    """An AALpy Moore machine over ``pair``'s classes: state i outputs ``outputs[i]``."""
    from aalpy.automata import MooreMachine, MooreState

    states = [MooreState(f"s{i}", out) for i, out in enumerate(outputs)]
    for s, row in zip(states, delta, strict=True):
        for c, t in enumerate(row):
            s.transitions[c] = states[t]
    return MooreMachine(states[0], states)


def test_each_hypothesis_the_system_refutes_is_counted_and_its_word_goes_back_to_lstar(
        flag_return_automaton):
    """The system is the spec; a one-state hypothesis is wrong, the product search finds the
    word, the system agrees with the spec on it: refuted (not a counterexample), every time."""
    a = flag_return_automaton
    pair = Pair(a, DFASUL(a))
    system_sul, spec_oracle = extract._aalpy_classes()
    alphabet = list(range(pair.num_classes))
    oracle = spec_oracle(alphabet, system_sul(pair, None), pair, None, 1, 0, 0)
    hypothesis = _moore(pair, [a.states[a.initial].name], [[0] * pair.num_classes])
    word = extract.product_difference(hypothesis, pair, None)
    assert word is not None
    assert oracle.find_cex(hypothesis) == tuple(word)
    assert (oracle.refuted, oracle.rounds, oracle.real) == (1, 1, None)
    assert oracle.find_cex(hypothesis) == tuple(word)
    assert (oracle.refuted, oracle.rounds, oracle.real) == (2, 2, None)


def test_extracted_states_that_decode_the_same_state_are_numbered_from_0(flag_return_automaton):
    a = flag_return_automaton
    pair = Pair(a, DFASUL(a))
    first, second = a.states[0].name, a.states[1].name
    k = pair.num_classes
    hypothesis = _moore(pair, [first, second, second, first, second],
                        [[1] * k, [2] * k, [3] * k, [4] * k, [0] * k])
    automaton, outputs = extract.to_automaton(hypothesis, pair, "x")
    assert outputs == (first, second, second, first, second)
    assert [s.name for s in automaton.states] == [
        f"{first}_0", f"{second}_0", f"{second}_1", f"{first}_1", f"{second}_2"]
    assert [s.description for s in automaton.states] == [
        a.states[0].description, a.states[1].description, a.states[1].description,
        a.states[0].description, a.states[1].description]


def test_no_statistical_walks_are_drawn_when_asked_for_none(flag_return_automaton, monkeypatch):
    # conformance_words=0 means the W-method only: walk_conformance is never entered (not
    # entered with zero words per state either)
    def no_walks(*args, **kwargs):
        raise AssertionError("walk_conformance called with conformance_words=0")

    monkeypatch.setattr(extract, "walk_conformance", no_walks)
    a = flag_return_automaton
    assert extract.check(Pair(a, DFASUL(a)), conformance_words=0).passed


def test_the_spec_oracle_is_an_aalpy_oracle_over_the_learning_alphabet(flag_return_automaton):
    # AALpy's wrapping oracles (BBCEqOracle) read and set the wrapped oracle's alphabet
    a = flag_return_automaton
    pair = Pair(a, DFASUL(a))
    system_sul, spec_oracle = extract._aalpy_classes()
    alphabet = list(range(pair.num_classes))
    sul = system_sul(pair, None)
    oracle = spec_oracle(alphabet, sul, pair, None, 1, 0, 0)
    assert oracle.alphabet == alphabet and oracle.sul is sul


def test_cover_takes_the_larger_implicant_among_those_covering_as_many_new_minterms():
    # on {0, 1, 3, 4, 5, 7, 8, 10} of 4 variables: primes (care, value) (9, 1), (10, 0) and
    # (13, 8) suffice; taking the smaller (7, 0) on the tie with (10, 0) costs a fourth term
    on = [0, 1, 3, 4, 5, 7, 8, 10]
    cover = extract._cover(on, 4)
    assert sorted(cover) == [(9, 1), (10, 0), (13, 8)]
    assert {m for m in range(16) if any(m & c == v for c, v in cover)} == set(on)


def test_extracted_numbering_does_not_depend_on_the_order_aalpy_lists_its_states(
        flag_return_automaton):
    from aalpy.automata import MooreMachine

    a = flag_return_automaton
    pair = Pair(a, DFASUL(a))
    k = pair.num_classes
    names = [a.states[i].name for i in range(3)]
    hypothesis = _moore(pair, names, [[1] * k, [2] * k, [0] * k])
    s0, s1, s2 = hypothesis.states
    shuffled = MooreMachine(s0, [s0, s2, s1])
    automaton, outputs = extract.to_automaton(hypothesis, pair, "x")
    assert outputs == tuple(names)  # the initial state, then by AALpy's state id
    assert extract.to_automaton(shuffled, pair, "x") == (automaton, outputs)


# -- starts, the system's own concat and the walks' seed (a fresh sample of mutants) -----------


def test_extraction_from_a_start_learns_the_system_from_that_start(flag_return_automaton):
    from clare.verify.sul import Start

    a = flag_return_automaton
    assert a.states[a.initial].name != "navigate_home"
    x = extract.extract(Pair(a, DFASUL(a)), start=Start("navigate_home"), max_rounds=5,
                        conformance_words=0)
    assert x.verdict.passed and x.verdict.counterexample is None
    assert x.outputs[0] == "navigate_home"  # the learned machine starts where the runs start


def test_conformance_from_a_start_confirms_its_counterexample_from_that_start(
        flag_return_automaton):
    from clare.verify.sul import Start

    a = flag_return_automaton
    bad = Pair(a, DFASUL(a, corrupt={("navigate_home", 4): "navigate_home"}))
    cex, _ = extract.conformance(bad, Start("navigate_home"), 1)
    assert cex is not None and cex.confirmed and cex.start == Start("navigate_home")
    assert cex.path[0] == "navigate_home"


def test_conformance_joins_the_access_words_states_with_the_systems_own_concat(
        flag_return_automaton):
    a = flag_return_automaton
    cex, counts = extract.conformance(Pair(a, TupleStateSUL(a)), None, 1)
    assert cex is None and counts["words"] > 0


def test_walk_conformance_draws_its_walks_from_its_seed(flag_return_automaton, monkeypatch):
    a = flag_return_automaton
    batches, run = [], Pair.run

    def spy(self, words, start=None, lengths=None):
        batches.append(np.array(words))
        return run(self, words, start, lengths)

    monkeypatch.setattr(Pair, "run", spy)
    for seed in (3, 3, 4):
        cex, _ = extract.walk_conformance(Pair(a, DFASUL(a)), None, 4, seed=seed)
        assert cex is None
    same, other = batches[1], batches[2]
    assert np.array_equal(batches[0], same)
    assert not (same.shape == other.shape and np.array_equal(same, other))
