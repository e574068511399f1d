"""Laws every checker obeys on random automata: no false alarms on an exact system, and every
fault of a finite-state system that changes its behaviour is found by extraction."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from clare.verify import exhaustive, extract, robustness, statistical
from clare.verify import strategies as cst
from clare.verify.emulator import DFAEmulator
from clare.verify.pair import Pair
from clare.verify.sul import DFASUL

from .conftest import brute_force_shortest, draw_one_fault


# 3-state automata over 2 events: 60 draws cover the shapes (sinks, loops, several
# accepting states) the four checkers treat differently
@settings(max_examples=60, deadline=None)
@given(cst.automata(max_states=3, max_events=2, descriptions=None))
def test_no_checker_reports_a_counterexample_on_an_exact_system(a):
    for sut in (DFASUL(a), DFAEmulator(a).sul()):
        pair = Pair(a, sut)
        assert exhaustive.check(pair, 3).passed
        assert statistical.check(pair, 0.2, 0.2, max_length=8).passed
        assert robustness.check(pair, steps=30, words_per_start=1).passed
        assert extract.check(pair).passed


@settings(max_examples=30, deadline=None)
@given(st.data())
def test_extraction_finds_every_behaviour_changing_fault_of_a_finite_state_system(data):
    a, sut = draw_one_fault(data)
    cex = extract.check(Pair(a, sut), extra_states=0).counterexample
    # two n-state DFAs that differ do so on some word of length <= 2n
    assert (cex is not None) == (brute_force_shortest(a, sut.table, 2 * a.num_states) is not None)
    if cex is not None:
        assert cex.confirmed and cex.expected != cex.got
