"""The episode runner with a real distilled tracker in the loop (not a test double).

A small GRU distilled from hit_the_switch (hash-32 encoder, seconds of training) is loaded from
disk with :func:`clare.policy.tracking.load_tracker`, as ``clare simulate --model`` does, and the
runner's success, milestones and counters are checked against the exact DFA run of the same
worlds; an undertrained flag_return/flag_defend tracker checks the agreement figure itself.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from clare.dsl import load_task
from clare.policy.runner import SimConfig, simulate
from clare.policy.tracking import load_tracker

TASKS = Path(__file__).resolve().parents[2] / "examples" / "tasks"


@pytest.fixture(scope="session")
def switch_model(tmp_path_factory) -> Path:
    """hit_the_switch distilled for 300 steps: enough to follow its two states in the scenario."""
    from clare.distill.dataset import DataConfig
    from clare.distill.runner import distill
    from clare.distill.train import TrainConfig
    from clare.distill.walks import WalkConfig

    out = tmp_path_factory.mktemp("switch") / "model"
    distill([load_task(TASKS / "hit_the_switch.clare")], out, encoder="hash-32",
            data=DataConfig(walks=WalkConfig(walks=200), val_walks=40),
            train=TrainConfig(max_steps=300, eval_every=100, batch_size=32, decoder_hidden=32,
                              threads=1),
            cache_dir=tmp_path_factory.mktemp("switch-cache"))
    return out


class Recording:
    """The real tracker, passed through, with every batch of events it is fed and every state
    it returns kept (the runner sees no difference)."""

    def __init__(self, tracker) -> None:
        self.tracker = tracker
        self.family = tracker.family
        self.events: list[np.ndarray] = []
        self.states: list[np.ndarray] = []

    def reset(self, task_text, init_text=None, batch=1, **kw):
        out = self.tracker.reset(task_text, init_text, batch=batch, **kw)
        self.events, self.states = [], [np.asarray(out[0]).reshape(-1)]
        return out

    def step(self, events):
        self.events.append(np.array(events, dtype=bool))
        out = self.tracker.step(events)
        self.states.append(np.asarray(out[0]).reshape(-1))
        return out


def _scored(result) -> dict:
    return {k: result.summary[k] for k in ("successes", "terminated", "length_mean",
                                           "length_success_median", "milestones", "counters")}


def test_a_tracker_that_follows_its_automaton_scores_exactly_the_dfa_run(switch_model):
    task = load_task(TASKS / "hit_the_switch.clare")
    config = SimConfig(scenario="hit_the_switch", robots=2, episodes=16, batch=16, horizon=80,
                       seed=3)
    tracked = simulate(task, config, tracker=load_tracker(str(switch_model)))
    exact = simulate(task, config)
    assert tracked.layer == "tracker" and exact.layer == "dfa"
    assert tracked.extra["tracker_dfa_agreement"] == 1.0
    assert tracked.extra["tracker_unknown_state_steps"] == 0
    assert exact.summary["successes"] >= 2  # the comparison covers finished episodes
    assert _scored(tracked) == _scored(exact)


def test_tracker_dfa_agreement_is_the_share_of_robot_steps_where_they_agree(tiny_model):
    """With an undertrained tracker (60 steps) agreement is below 1; it must equal the share of
    robot-steps where the tracker's decoded state names the automaton's state after the same
    events (recorded as fed to the tracker, in the family's event order)."""
    task = load_task(TASKS / "flag_return.clare")
    recording = Recording(load_tracker(str(tiny_model)))
    config = SimConfig(scenario="flag_return", robots=2, episodes=6, batch=6, horizon=20,
                       seed=5)
    result = simulate(task, config, tracker=recording)
    assert result.summary["terminated"] == 0  # every episode ran all 20 steps: all were live
    names = list(recording.family["events"])
    cols = [names.index(e) for e in task.events]
    states = list(recording.family["states"])
    q = np.full(12, task.initial)
    agree = 0
    for ev, got in zip(recording.events, recording.states[1:], strict=True):
        q = task.batch_step(q, ev[:, cols])
        agree += sum(states[int(g)] == task.states[int(s)].name for g, s in zip(got, q,
                                                                                strict=True))
    expected = agree / (12 * len(recording.events))
    assert len(recording.events) == 20
    assert 0 < expected < 1
    assert result.extra["tracker_dfa_agreement"] == pytest.approx(expected)
