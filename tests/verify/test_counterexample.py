"""Counterexample values: round trip and human-readable lines."""

from __future__ import annotations

from clare.verify.counterexample import Counterexample
from clare.verify.sul import Start


def _long(n: int) -> Counterexample:
    word = tuple(frozenset({"a"} if t % 2 else set()) for t in range(n))
    return Counterexample(word=word, step=n, expected="idle", got="home",
                          path=("x",) * (n + 1), start=Start("home"), method="robustness")


def test_describe_of_a_3367_step_robustness_word_stays_short():
    # regression: `clare verify` printed all 3367 steps of a robustness counterexample (60 kB)
    cex = _long(3367)
    line = cex.describe()
    assert len(line) < 400
    assert "after 3367 step(s)" in line and "(3343 more steps)" in line
    assert line.endswith("spec is in 'idle', tracker decodes 'home'")
    # the whole word is kept for machines
    assert Counterexample.from_dict(cex.to_dict()) == cex
    assert cex.describe(max_steps=0).count("{") == 3367


def test_describe_of_a_short_word_shows_every_step():
    line = _long(5).describe()
    assert line.count("{") == 5 and "more steps" not in line
