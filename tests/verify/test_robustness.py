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
