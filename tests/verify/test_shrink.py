"""Shrinking: every counterexample locally minimal, however long the word it came from."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from clare.verify import robustness, statistical
from clare.verify.counterexample import format_word
from clare.verify.pair import Pair
from clare.verify.shrink import is_locally_minimal, shrink
from clare.verify.sul import DFASUL


class DwellDrift(DFASUL):
    """Exact, except after ``after`` consecutive steps in navigate_home it decodes explore
    (hidden = (state, steps spent in it)): the drift of a tracker trained on short dwells."""

    def __init__(self, automaton, after):
        super().__init__(automaton)
        self.after = after
        self.home = automaton.state_index("navigate_home")

    def initial(self, batch, start=None):
        return np.stack([super().initial(batch, start), np.zeros(batch, np.int64)], axis=1)

    def step(self, h, events):
        q = super().step(h[:, 0], events)
        return np.stack([q, np.where(q == h[:, 0], h[:, 1] + 1, 0)], axis=1)

    def output(self, h):
        return np.where((h[:, 0] == self.home) & (h[:, 1] >= self.after), 0, h[:, 0])

    def take(self, h, idx):
        return h[idx]


def test_robustness_cex_past_64_steps_is_shrunk_to_the_dwell_it_needs(flag_return_automaton):
    # regression (issue 18): robustness counterexamples over 64 steps were not shrunk (131 steps,
    # mostly irrelevant events)
    a = flag_return_automaton
    pair = Pair(a, DwellDrift(a, after=70))
    cex = robustness.check(pair, steps=2000, words_per_start=2, starts=[None]).counterexample
    assert cex is not None and cex.step == 71
    assert cex.word == (frozenset({"found_flag"}),) + (frozenset(),) * 70
    assert format_word(cex.word) == ["{found_flag}", "{}*70"]
    assert is_locally_minimal(pair, cex)


def test_statistical_cex_drops_the_events_the_task_ignores(flag_return_automaton):
    # regression (issue 18): a 24-step statistical counterexample full of spotted_enemy
    a = flag_return_automaton
    pair = Pair(a, DwellDrift(a, after=20))
    cex = statistical.check(pair, starts=[None], epsilon=0.05).counterexample
    assert cex is not None and cex.step == 21
    assert all("spotted_enemy" not in s for s in cex.word)
    assert is_locally_minimal(pair, cex)


@settings(max_examples=15, deadline=None)
@given(st.integers(3, 40), st.integers(0, 2**31 - 1))
def test_shrink_gives_a_locally_minimal_word_that_still_fails(after, seed):
    from external_models import flag_return

    a = flag_return()
    pair = Pair(a, DwellDrift(a, after=after))
    words, lengths = robustness.WalkSampler(pair).sample(
        64, 300, np.random.default_rng(seed), a.initial, min_length=300, run_mean=50.0)
    first, _, _ = pair.run(words, None, lengths)
    found, _ = pair.first_confirmed(words, first, None, "test")
    if found is None:
        return
    small = shrink(pair, found)
    assert small.confirmed and small.step <= found.step
    assert is_locally_minimal(pair, small)
    # it replays: the word alone, from the start, gives the reported outputs
    replay = pair.counterexample(pair.vectors(small.word), small.step, None, "test")
    assert replay is not None and (replay.expected, replay.got) == (small.expected, small.got)
