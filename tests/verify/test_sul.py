"""The systems under test: the exact DFA system and the hand-built emulator follow the IR."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from clare.errors import AlphabetMismatch
from clare.verify import strategies as cst
from clare.verify.emulator import DFAEmulator
from clare.verify.pair import Pair
from clare.verify.sul import DFASUL, Start, projection


def _outputs(sul, vectors, start=None):
    h = sul.initial(1, start)
    out = [int(sul.output(h)[0])]
    for v in vectors:
        h = sul.step(h, v[None, :])
        out.append(int(sul.output(h)[0]))
    return out


@settings(max_examples=40, deadline=None)
@given(st.data())
def test_dfa_sul_and_emulator_reproduce_automaton_runs(data):
    a = data.draw(cst.automata(max_states=4, max_events=3, descriptions=None))
    word = data.draw(cst.words(a, max_length=10))
    vectors = a.vectors(word)
    expected = a.run(word)
    assert _outputs(DFASUL(a), vectors) == expected
    assert _outputs(DFAEmulator(a).sul(), vectors) == expected


def test_dfa_sul_reads_a_wider_event_order(flag_return_automaton):
    a = flag_return_automaton
    wide = ("noise",) + tuple(reversed(a.events))
    sul = DFASUL(a, wide)
    v = np.zeros((1, len(wide)), dtype=bool)
    v[0, wide.index("found_flag")] = True
    v[0, 0] = True
    assert sul.step(sul.initial(1), v)[0] == a.state_index("navigate_home")


def test_projection_names_missing_events():
    with pytest.raises(AlphabetMismatch, match="spotted"):
        projection(("a", "b"), ("a", "spotted"))


def test_emulator_starts_from_a_description(flag_return_automaton):
    a = flag_return_automaton
    sul = DFAEmulator(a).sul()
    h = sul.initial(3, Start("navigate_home"))
    assert sul.output(h).tolist() == [1, 1, 1]


def test_take_repeats_rows_of_a_batch(flag_return_automaton):
    a = flag_return_automaton
    sul = DFAEmulator(a).sul()
    h = sul.step(sul.initial(2), torch.tensor([[1, 0, 0, 0], [0, 0, 0, 0]]).numpy().astype(bool))
    assert sul.output(sul.take(h, np.array([1, 0, 0]))).tolist() == [0, 1, 1]


def test_pair_compares_by_label_across_event_orders(flag_return_automaton):
    a = flag_return_automaton
    wide = tuple(reversed(a.events)) + ("extra",)
    pair = Pair(a, DFASUL(a, wide))
    words = np.zeros((2, 3, len(wide)), dtype=bool)
    words[0, 0, wide.index("found_flag")] = True
    words[0, 1, wide.index("on_base")] = True
    words[:, :, wide.index("extra")] = True
    first, expected, got = pair.run(words)
    assert first.tolist() == [-1, -1]
    assert expected[0].tolist() == [0, 1, 2, 2]
