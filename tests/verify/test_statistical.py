"""Statistical check: the sample bound, the stated distribution, and shrinking."""

from __future__ import annotations

import math

import numpy as np
import pytest

from clare.errors import UsageError
from clare.verify import statistical
from clare.verify.pair import Pair
from clare.verify.sul import DFASUL
from clare.verify.walks import WalkSampler


def test_sample_size_is_ln_one_over_delta_over_epsilon():
    assert statistical.sample_size(1e-4, 1e-3) == math.ceil(math.log(1000) / 1e-4) == 69078
    with pytest.raises(UsageError):
        statistical.sample_size(0, 0.1)


def test_passing_check_draws_at_least_the_required_words(flag_return_automaton):
    a = flag_return_automaton
    verdict = statistical.check(Pair(a, DFASUL(a)), epsilon=1e-2, delta=1e-2, max_length=10)
    assert verdict.passed
    assert verdict.counts["words"] >= statistical.sample_size(1e-2, 1e-2)
    assert "at most 0.01" in verdict.statement and "0.99" in verdict.statement
    assert "coverage-biased" in verdict.parameters["distribution"]


def test_rare_fault_is_shrunk_to_a_shortest_counterexample(flag_return_automaton):
    a = flag_return_automaton
    # only {flag_dropped, found_flag} in navigate_home is wrong: found late in long walks
    sut = DFASUL(a, corrupt={("navigate_home", 5): "idle_at_base"})
    verdict = statistical.check(Pair(a, sut), epsilon=1e-2, delta=1e-2, max_length=30,
                                starts=[None])
    cex = verdict.counterexample
    assert cex is not None and cex.step == 2
    assert cex.word == (frozenset({"found_flag"}), frozenset({"found_flag", "flag_dropped"}))


def test_walks_cover_every_transition_and_follow_the_spec(flag_return_automaton):
    a = flag_return_automaton
    pair = Pair(a, DFASUL(a))
    words, lengths = WalkSampler(pair).sample(200, 12, np.random.default_rng(0), a.initial)
    seen = set()
    for w, n in zip(words, lengths, strict=True):
        path = a.run(list(w[:n]))
        seen |= {(p, c) for p, c in zip(path[:-1], a.classify(w[:n]), strict=True)}
        assert not w[n:].any()
    reachable = {(q, c) for q in range(a.num_states) for c in range(a.alphabet.size)}
    assert seen == reachable
    # the event the spec does not read is drawn as noise, about half the time
    assert 0.3 < words[..., a.events.index("spotted_enemy")].sum() / lengths.sum() < 0.7


# -- what a verdict records (mutation survivors of clare.verify.statistical) -------------------


def test_sample_size_refuses_every_bound_outside_the_open_unit_interval():
    for eps, delta in [(0, 0.1), (1, 0.1), (0.1, 0), (0.1, 1), (-0.5, 0.1), (0.1, 1.5)]:
        with pytest.raises(UsageError, match="epsilon and delta must lie in"):
            statistical.sample_size(eps, delta)
    assert statistical.sample_size(0.5, 0.5) == math.ceil(math.log(2) / 0.5) == 2


def test_verdict_records_its_parameters_counts_and_statement_exactly(flag_return_automaton):
    a = flag_return_automaton
    pair = Pair(a, DFASUL(a))
    n = statistical.sample_size(0.1, 0.1)  # 24 words
    v = statistical.check(pair, epsilon=0.1, delta=0.1, max_length=12, starts=[None, None],
                          seed=3, noise=0.25, batch=5, mean_length=None)
    per = math.ceil(n / 2)
    sampler = WalkSampler(pair, noise=0.25)
    assert v.parameters == {
        "epsilon": 0.1, "delta": 0.1, "samples_required": 2 * per, "mean_length": None,
        "max_length": 12, "run_fraction": 0.0, "run_mean": statistical.settings.RUN_MEAN,
        "noise": 0.25, "seed": 3,
        "distribution": sampler.describe(12) + f"; {per} words from each of 2 start(s)",
        "starts": [None, None]}
    assert v.counts["words"] == 2 * per and v.counts["unconfirmed"] == 0
    assert v.counts["per_start"] == [{"start": None, "words": per, "passed": True,
                                      "step": None}] * 2
    # the steps are the drawn lengths: batches of 5 from seed 3, start by start
    rng = np.random.default_rng(3)
    steps = 0
    for _ in range(2):
        left = per
        while left > 0:
            b = min(5, left)
            steps += int(sampler.sample(b, 12, rng, a.initial)[1].sum())
            left -= b
    assert v.counts["steps"] == steps
    assert v.statement == ("under P, the probability that a word is decoded wrongly at some "
                           f"step is at most 0.1, with confidence 0.9 ({2 * per} words drawn, "
                           "none failed)")
    assert v.passed and v.method == "statistical"


def test_distribution_names_the_share_in_runs_only_when_there_are_runs(flag_return_automaton):
    a = flag_return_automaton
    pair = Pair(a, DFASUL(a))
    plain = WalkSampler(pair).describe(40, mean_length=8)

    def dist(**kw):
        v = statistical.check(pair, 0.2, 0.2, max_length=40, starts=[None], mean_length=8, **kw)
        return v.parameters["distribution"]

    assert dist(run_fraction=0.5, run_mean=4) == (
        f"{plain}; a share 0.5 of the words in runs (mean 4); 9 words from each of 1 start(s)")
    assert dist(run_fraction=0.0, run_mean=4) == f"{plain}; 9 words from each of 1 start(s)"
    assert dist(run_fraction=0.5, run_mean=1) == f"{plain}; 9 words from each of 1 start(s)"
    v = statistical.check(pair, 0.2, 0.2, max_length=40, starts=[None], mean_length=8,
                          run_fraction=0.5, run_mean=4)
    assert v.parameters["run_fraction"] == 0.5 and v.parameters["mean_length"] == 8


def test_a_failing_start_stops_early_and_the_earliest_counterexample_is_reported(
        flag_return_automaton):
    from clare.verify.sul import Start

    a = flag_return_automaton
    sut = DFASUL(a, corrupt={("navigate_home", 5): "idle_at_base"})
    pair = Pair(a, sut)
    v = statistical.check(pair, epsilon=1e-2, delta=1e-2, max_length=30,
                          starts=[None, Start("navigate_home")], batch=64)
    rows = v.counts["per_start"]
    assert [r["passed"] for r in rows] == [False, False]
    # from navigate_home the fault is one step away; the reported one is the earliest
    assert rows[1]["step"] == 1 and rows[0]["step"] >= 2
    assert v.counterexample.step == 1 and v.counterexample.start == Start("navigate_home")
    # a start stops at the batch that found its fault: fewer words than N/2
    assert all(r["words"] % 64 == 0 and r["words"] < math.ceil(
        statistical.sample_size(1e-2, 1e-2) / 2) for r in rows)
    assert v.counts["words"] == sum(r["words"] for r in rows)
    assert statistical.counterexample(pair, 1e-2, 1e-2, max_length=30,
                                      starts=[None, Start("navigate_home")],
                                      batch=64) == v.counterexample


class _RecordingSUL(DFASUL):
    """An exact system that keeps every start and every batch of event vectors it is given."""

    def __init__(self, automaton):
        super().__init__(automaton)
        self.starts, self.steps = [], []

    def initial(self, batch, start=None):
        self.starts.append(start)
        return super().initial(batch, start)

    def step(self, h, events):
        self.steps.append(np.asarray(events).copy())
        return super().step(h, events)


@pytest.mark.parametrize("mean_length", [None, 6.0])
def test_the_words_of_a_start_are_drawn_from_that_start_and_run_from_it(
        flag_return_automaton, mean_length):
    from clare.verify.sul import Start

    a = flag_return_automaton
    sut = _RecordingSUL(a)
    pair = Pair(a, sut)
    start = Start("navigate_home")
    v = statistical.check(pair, epsilon=0.2, delta=0.2, max_length=12, starts=[start], seed=4,
                          mean_length=mean_length, run_fraction=0.5, run_mean=3.0)
    assert v.passed and sut.starts == [start]
    n = statistical.sample_size(0.2, 0.2)
    rng = np.random.default_rng(4)
    sampler = WalkSampler(pair)
    q = a.state_index("navigate_home")
    if mean_length is None:
        words, lengths = sampler.sample(n, 12, rng, q)
    else:
        words, lengths = sampler.sample_mixed(n, rng, q, mean_length, 12, 0.5, 3.0)
    # the system saw, step by step, exactly these words (longest first), up to their lengths
    order = np.argsort(-lengths, kind="stable")
    for t, batch in enumerate(sut.steps):
        running = order[lengths[order] > t]
        assert np.array_equal(batch, words[running, t])
    assert len(sut.steps) == int(lengths.max())


def test_counterexample_passes_its_bounds_and_options_to_the_check(flag_return_automaton,
                                                                   monkeypatch):
    seen = {}

    def spy(pair, epsilon, delta, **kw):
        seen.update(epsilon=epsilon, delta=delta, **kw)
        return type("V", (), {"counterexample": "cex"})()

    monkeypatch.setattr(statistical, "check", spy)
    assert statistical.counterexample("pair", 0.02, 0.05, max_length=9, seed=1) == "cex"
    assert seen == {"epsilon": 0.02, "delta": 0.05, "max_length": 9, "seed": 1}


def test_a_start_draws_exactly_its_share_even_when_the_last_batch_holds_one_word(
        flag_return_automaton):
    from clare.verify.sul import Start

    a = flag_return_automaton
    n = statistical.sample_size(0.1, 0.1)  # 24: batches of 23 leave one word for the last
    v = statistical.check(Pair(a, DFASUL(a)), epsilon=0.1, delta=0.1, max_length=10,
                          starts=[Start("navigate_home")], batch=n - 1, mean_length=None)
    assert v.counts["words"] == n
    assert v.counts["per_start"] == [{"start": {"state": "navigate_home", "sentence": None},
                                      "words": n, "passed": True, "step": None}]
    assert v.parameters["starts"] == [{"state": "navigate_home", "sentence": None}]
    assert set(v.counts) == {"words", "steps", "unconfirmed", "per_start", "seconds"}
    secs = v.counts["seconds"]
    assert isinstance(secs, float) and 0 <= secs < 600 and round(secs, 3) == secs


def test_statistical_counterexamples_are_named_and_ties_keep_the_first_start(
        flag_return_automaton):
    from clare.verify.sul import Start

    a = flag_return_automaton
    explore = a.state_index("explore")
    # every class from explore goes wrong: every word fails at step 1, from either start
    sut = DFASUL(a, corrupt={("explore", c): "navigate_home" if int(a.table[explore, c]) !=
                             a.state_index("navigate_home") else "explore"
                             for c in range(a.alphabet.size)})
    v = statistical.check(Pair(a, sut), 0.2, 0.2, max_length=10, starts=[None, Start("explore")])
    assert [r["step"] for r in v.counts["per_start"]] == [1, 1]
    assert v.counterexample.start is None and v.counterexample.method == "statistical"


class _BatchedOnlyFault(DFASUL):
    """Wrong in navigate_home only when run in a batch: no candidate confirms alone."""

    def output(self, h):
        out = super().output(h)
        if len(h) > 1:
            home = self.automaton.state_index("navigate_home")
            out = np.where(np.asarray(h) == home, (out + 1) % len(self.labels), out)
        return out


def test_statistical_counts_every_batchs_unconfirmed_candidates(flag_return_automaton):
    a = flag_return_automaton
    v = statistical.check(Pair(a, _BatchedOnlyFault(a)), 0.1, 0.1, max_length=20, starts=[None],
                          batch=4, mean_length=None)
    assert v.passed
    assert v.counts["unconfirmed"] > 4  # more than one batch's worth: they add up


def test_runs_are_described_for_any_run_mean_above_one(flag_return_automaton):
    a = flag_return_automaton
    v = statistical.check(Pair(a, DFASUL(a)), 0.2, 0.2, max_length=40, starts=[None],
                          mean_length=8, run_fraction=0.5, run_mean=1.5)
    assert "a share 0.5 of the words in runs (mean 1.5)" in v.parameters["distribution"]
