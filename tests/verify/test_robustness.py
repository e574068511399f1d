"""Robustness: long runs catch drift; NL initialisation from a file of sentences."""

from __future__ import annotations

import json

import numpy as np
import pytest

from clare.errors import UsageError
from clare.verify import robustness
from clare.verify.emulator import DFAEmulator
from clare.verify.pair import Pair
from clare.verify.sul import DFASUL, Start

from .conftest import TupleStateSUL


class DriftingSUL(DFASUL):
    """Exact for ``after`` steps, then decodes the wrong state: hidden = (state, steps taken)."""

    def __init__(self, automaton, after):
        super().__init__(automaton)
        self.after = after

    def initial(self, batch, start=None):
        return np.stack([super().initial(batch, start), np.zeros(batch, np.int64)], axis=1)

    def step(self, h, events):
        return np.stack([super().step(h[:, 0], events), h[:, 1] + 1], axis=1)

    def output(self, h):
        wrong = (h[:, 0] + 1) % len(self.labels)
        return np.where(h[:, 1] >= self.after, wrong, h[:, 0])

    def take(self, h, idx):
        return h[idx]


def test_long_run_catches_drift_that_short_checks_miss(flag_return_automaton):
    a = flag_return_automaton
    pair = Pair(a, DriftingSUL(a, after=1700))
    assert robustness.check(pair, steps=1600, words_per_start=1, starts=[None]).passed
    verdict = robustness.check(pair, steps=2000, words_per_start=1, starts=[None])
    assert verdict.counterexample.step == 1700
    assert verdict.counts["per_start"][0]["first_divergence"] == 1700


@pytest.mark.slow
def test_exact_emulator_survives_long_runs(flag_return_automaton, slow_scale):
    """10^4 steps at full size (slow_scale 1)."""
    steps = max(100, int(10_000 * slow_scale))
    a = flag_return_automaton
    verdict = robustness.check(Pair(a, DFAEmulator(a).sul()), steps=steps, words_per_start=2,
                               starts=[None, Start("navigate_home")])
    assert verdict.passed
    assert verdict.counts["steps"] == 8 * steps  # 2 starts x (2 coverage + 2 dwell walks)
    assert verdict.counts["h_norm"]["max"] == pytest.approx(1.0)


def test_sentences_file_in_both_formats(tmp_path, flag_return_automaton):
    a = flag_return_automaton
    text = tmp_path / "s.txt"
    text.write_text("# paraphrases\nexplore: Search the area for the flag.\n\n"
                    "navigate_home: Carry the flag back home.\nnowhere: Unknown state.\n")
    js = tmp_path / "s.json"
    js.write_text(json.dumps({"explore": ["Search the area for the flag."],
                              "navigate_home": ["Carry the flag back home."]}))
    assert robustness.load_sentences(text)["navigate_home"] == ["Carry the flag back home."]
    starts = robustness.starts_from_file(Pair(a, DFASUL(a)), js)
    assert starts == [None, Start("explore", "Search the area for the flag."),
                      Start("navigate_home", "Carry the flag back home.")]
    assert robustness.starts_from_file(Pair(a, DFASUL(a)), text) == starts


def test_bad_sentences_file_points_at_the_line(tmp_path):
    bad = tmp_path / "bad.txt"
    bad.write_text("explore: fine\nno colon here\n")
    with pytest.raises(UsageError, match=r"bad.txt:2:1"):
        robustness.load_sentences(bad)
    with pytest.raises(UsageError, match="cannot read"):
        robustness.load_sentences(tmp_path / "missing.txt")


def test_nl_initialisation_to_the_wrong_state_is_a_step_zero_counterexample(
    flag_return_automaton,
):
    a = flag_return_automaton
    model = DFAEmulator(a)
    model._sentences["Carry the flag back home."] = a.state_index("explore")  # mis-grounded
    verdict = robustness.check(Pair(a, model.sul()), steps=50, words_per_start=1,
                               starts=[Start("navigate_home", "Carry the flag back home.")])
    cex = verdict.counterexample
    assert cex.step == 0 and cex.word == () and cex.got == "explore"
    assert cex.expected == "navigate_home"


# -- what a verdict records, and the sentence files' errors (mutation survivors) --------------


def test_verdict_records_parameters_counts_and_statement_exactly(flag_return_automaton):
    from clare.verify.walks import WalkSampler

    a = flag_return_automaton
    pair = Pair(a, DFASUL(a))
    v = robustness.check(pair, steps=40, words_per_start=3, starts=[None, Start("explore")],
                         seed=5, noise=0.2, dwell_mean=4.0)
    assert v.passed and v.method == "robustness"
    base = WalkSampler(pair, noise=0.2).describe(40, 40)
    assert v.parameters == {
        "steps": 40, "words_per_start": 3, "seed": 5, "noise": 0.2, "dwell_mean": 4.0,
        "distribution": base + "; as many again in runs of geometric length, mean 4",
        "starts": [None, {"state": "explore", "sentence": None}]}
    assert v.counts["words"] == 12 and v.counts["steps"] == 480
    assert v.counts["unconfirmed"] == 0
    assert v.counts["h_norm"] == {"first": 0.0, "max": 0.0, "last": 0.0}  # no float state
    assert v.counts["per_start"] == [
        {"start": None, "words_agreeing": 6, "first_divergence": None, "passed": True,
         "step": None},
        {"start": {"state": "explore", "sentence": None}, "words_agreeing": 6,
         "first_divergence": None, "passed": True, "step": None}]
    assert v.statement == ("3 coverage walks and 3 dwell walks (runs of mean 4) of 40 steps "
                           "from each of 2 start(s) are decoded as the spec's state at every step")


@pytest.mark.parametrize("dwell_mean", [None, 1.0])
def test_no_dwell_walks_without_a_dwell_mean_above_one(flag_return_automaton, dwell_mean):
    from clare.verify.walks import WalkSampler

    a = flag_return_automaton
    pair = Pair(a, DFASUL(a))
    v = robustness.check(pair, steps=20, words_per_start=2, starts=[None],
                         dwell_mean=dwell_mean)
    assert v.counts["words"] == 2 and v.counts["steps"] == 40
    assert v.parameters["dwell_mean"] is None
    assert v.parameters["distribution"] == WalkSampler(pair).describe(20, 20)
    assert v.statement.startswith("2 coverage walks of 20 steps from each of 1 start(s)")


def test_hidden_state_norms_are_recorded_at_the_first_and_last_step_and_their_max(
        flag_return_automaton):
    a = flag_return_automaton
    v = robustness.check(Pair(a, DFAEmulator(a).sul()), steps=30, words_per_start=2,
                         starts=[None], dwell_mean=None)
    assert v.passed
    # the emulator's hidden state is a one-hot of the spec's state: norm 1 at every step
    assert v.counts["h_norm"] == {"first": 1.0, "max": 1.0, "last": 1.0}


def test_a_divergent_start_counts_its_agreeing_words_and_the_earliest_divergence(
        flag_return_automaton):
    a = flag_return_automaton
    pair = Pair(a, DriftingSUL(a, after=25))
    v = robustness.check(pair, steps=30, words_per_start=2, starts=[None], dwell_mean=None)
    (row,) = v.counts["per_start"]
    assert row == {"start": None, "words_agreeing": 0, "first_divergence": 25, "passed": False,
                   "step": 25}
    assert v.counterexample.step == 25 and v.counterexample.method == "robustness"
    assert not robustness.check(pair, steps=20, words_per_start=2, starts=[None]).counts[
        "per_start"][0]["first_divergence"]


def test_sentence_files_errors_name_the_file_the_place_and_the_fix(tmp_path):
    def err(text: str, name: str = "s.txt") -> str:
        p = tmp_path / name
        p.write_text(text, encoding="utf-8")
        with pytest.raises(UsageError) as e:
            robustness.load_sentences(p)
        return str(e.value)

    assert err('{"explore": ["a",\n  ]}', "j.json").startswith(f"{tmp_path / 'j.json'}:2:3: "
                                                              "invalid JSON: ")
    assert err('{"explore": "not a list"}', "k.json") == (
        f"{tmp_path / 'k.json'}: expected an object mapping state names to lists of strings")
    assert err('{"explore": [1]}', "l.json").endswith("lists of strings")
    assert err("explore: ok\n: no state\n").startswith(f"{tmp_path / 's.txt'}:2:1: expected "
                                                       "'state: sentence'")
    assert err("explore:   \n").startswith(f"{tmp_path / 's.txt'}:1:1: ")
    missing = tmp_path / "none.txt"
    with pytest.raises(UsageError) as e:
        robustness.load_sentences(missing)
    assert str(e.value).startswith(f"{missing}: cannot read sentences file (")


def test_sentence_text_lines_are_stripped_and_grouped_by_state(tmp_path):
    p = tmp_path / "s.txt"
    p.write_text("  # a comment\n explore :  Look around. \nexplore: Search.\n\n"
                 "home: Go: now.\n", encoding="utf-8")
    assert robustness.load_sentences(p) == {"explore": ["Look around.", "Search."],
                                            "home": ["Go: now."]}
    j = tmp_path / "s.json"
    j.write_text('  {"explore": ["Look around."], "2": []}', encoding="utf-8")
    assert robustness.load_sentences(j) == {"explore": ["Look around."], "2": []}


def test_a_dwell_mean_just_above_one_still_adds_the_dwell_walks(flag_return_automaton):
    a = flag_return_automaton
    v = robustness.check(Pair(a, DFASUL(a)), steps=10, words_per_start=2, starts=[None],
                         dwell_mean=2.0)
    assert v.counts["words"] == 4 and v.parameters["dwell_mean"] == 2.0


def test_the_seed_fixes_the_walks(flag_return_automaton):
    a = flag_return_automaton

    class Recording(DFASUL):
        def __init__(self, automaton):
            super().__init__(automaton)
            self.steps = []

        def step(self, h, events):
            self.steps.append(np.asarray(events).copy())
            return super().step(h, events)

    def fed(seed):
        sut = Recording(a)
        robustness.check(Pair(a, sut), steps=30, words_per_start=3, starts=[None], seed=seed)
        return np.stack(sut.steps)

    assert np.array_equal(fed(11), fed(11))
    assert not np.array_equal(fed(11), fed(12))


def test_hidden_state_norms_are_per_row_of_a_float_tensor_and_none_otherwise():
    import torch

    h = torch.tensor([[3.0, 4.0], [0.0, 1.0], [1.0, 0.0]])
    assert robustness._norms(h).tolist() == [5.0, 1.0, 1.0]
    assert robustness._norms(torch.ones(2, 2, 3)).tolist() == pytest.approx([6**0.5] * 2)
    assert robustness._norms(torch.ones(3, 2, dtype=torch.int64)) is None
    assert robustness._norms(np.ones((3, 2))) is None


def test_a_line_without_a_state_suggests_the_json_form(tmp_path):
    p = tmp_path / "s.txt"
    p.write_text("no colon\n", encoding="utf-8")
    with pytest.raises(UsageError) as e:
        robustness.load_sentences(p)
    assert e.value.hint == "or give a JSON object"


class _Recording(DFASUL):
    def __init__(self, automaton):
        super().__init__(automaton)
        self.steps = []

    def step(self, h, events):
        self.steps.append(np.asarray(events).copy())
        return super().step(h, events)


def test_walks_are_drawn_from_each_start_for_exactly_the_steps_asked(flag_return_automaton):
    from clare.verify.walks import WalkSampler

    a = flag_return_automaton
    sut = _Recording(a)
    pair = Pair(a, sut)
    start = Start("navigate_home")
    v = robustness.check(pair, steps=25, words_per_start=2, starts=[start], seed=9,
                         dwell_mean=3.0)
    assert v.passed
    rng = np.random.default_rng(9)
    sampler = WalkSampler(pair)
    q = a.state_index("navigate_home")
    expected = np.concatenate([sampler.sample(2, 25, rng, q, min_length=25)[0],
                               sampler.sample(2, 25, rng, q, min_length=25, run_mean=3.0)[0]])
    assert np.array_equal(np.stack(sut.steps, axis=1), expected)


def test_robustness_ties_keep_the_first_start_and_step_zero_words_do_not_agree(
        flag_return_automaton):
    a = flag_return_automaton
    pair = Pair(a, DriftingSUL(a, after=12))
    v = robustness.check(pair, steps=20, words_per_start=1, starts=[None, Start("explore")],
                         dwell_mean=None)
    assert [r["first_divergence"] for r in v.counts["per_start"]] == [12, 12]
    assert v.counterexample.start is None
    model = DFAEmulator(a)
    model._sentences["Carry the flag back home."] = a.state_index("explore")
    w = robustness.check(Pair(a, model.sul()), steps=5, words_per_start=2,
                         starts=[Start("navigate_home", "Carry the flag back home.")])
    assert w.counts["per_start"][0]["first_divergence"] == 0
    assert w.counts["per_start"][0]["words_agreeing"] == 0


def test_robustness_joins_the_starts_hidden_states_with_the_systems_own_concat(
        flag_return_automaton):
    a = flag_return_automaton
    v = robustness.check(Pair(a, TupleStateSUL(a)), steps=10, words_per_start=1,
                         starts=[None, Start("navigate_home")], dwell_mean=None)
    assert v.passed and v.counts["words"] == 2
