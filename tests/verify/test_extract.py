"""Extraction: L* on the system recovers the spec when it is right, a real cex when not."""

from __future__ import annotations

import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from clare.verify import extract
from clare.verify import strategies as cst
from clare.verify.emulator import DFAEmulator
from clare.verify.pair import Pair
from clare.verify.sul import DFASUL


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
