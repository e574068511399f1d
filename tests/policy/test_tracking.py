"""The automaton layer: exact DFA and tracker adapters, and the event contract."""

from __future__ import annotations

import numpy as np
import pytest
from handmade import HANDMADE, TASKS, flag_return, four_flags, hit_the_switch

from clare.errors import SimulationError, UsageError
from clare.policy.tracking import DfaLayer, TrackerLayer, load_tracker


def test_task_with_events_the_scenario_lacks_is_an_error():
    with pytest.raises(SimulationError, match="does not produce"):
        DfaLayer(four_flags("red"), ("switch_pressed",), "hit_the_switch")


def test_dfa_layer_matches_automaton_run():
    a = flag_return()
    produced = ("flag_dropped", "on_base", "spotted_enemy", "found_flag")  # another order
    layer = DfaLayer(a, produced, "flag_return")
    rng = np.random.default_rng(0)
    words = rng.random((5, 30, 4)) < 0.3  # 5 robots, 30 steps, columns in `produced` order
    q = layer.reset(5)
    for t in range(30):
        q = layer.step(words[:, t])
    for r in range(5):
        steps = [{e: bool(words[r, t, produced.index(e)]) for e in a.events} for t in range(30)]
        assert a.run(steps)[-1] == q[r]


class FakeTracker:
    """A test double with the Tracker interface that follows a given automaton exactly, over a
    family that also has an event and a state of another task."""

    def __init__(self, a):
        self.a = a
        self.family = {"events": ("other_event",) + a.events,
                       "states": ("other_state",) + tuple(s.name for s in a.states)}

    def reset(self, task_text, init_text=None, batch=1, step_snap=None):
        assert task_text == self.a.task
        assert step_snap is False  # policies are trained on raw steps
        self.q = np.full(batch, self.a.initial)
        return self.q + 1, None, None

    def step(self, events):
        ev = np.asarray(events)
        assert ev.shape[1] == len(self.family["events"]) and not ev[:, 0].any()
        self.q = self.a.batch_step(self.q, ev[:, 1:])
        return self.q + 1, None, None


def test_tracker_layer_maps_family_states_to_the_automaton():
    a = hit_the_switch()
    layer = TrackerLayer(FakeTracker(a), a, ("switch_pressed",), "hit_the_switch")
    q = layer.reset(3)
    assert q.tolist() == [0, 0, 0]
    q = layer.step(np.array([[True], [False], [False]]))
    assert [a.states[i].name for i in q] == ["goal", "find_switch", "find_switch"]


def test_tracker_state_outside_the_task_is_unknown():
    a = hit_the_switch()
    fake = FakeTracker(a)
    layer = TrackerLayer(fake, a, ("switch_pressed",), "hit_the_switch")
    layer.reset(2)
    fake.step = lambda ev: (np.array([0, 1]), None, None)  # "other_state" for robot 0
    assert layer.step(np.zeros((2, 1), bool)).tolist() == [-1, 0]
    assert layer.unknown_steps == 1


def test_tracker_must_know_the_task_events():
    a = hit_the_switch()
    fake = FakeTracker(flag_return())
    with pytest.raises(SimulationError, match="does not know events"):
        TrackerLayer(fake, a, ("switch_pressed",), "hit_the_switch")


def test_missing_model_dir_is_usage_error(tmp_path):
    with pytest.raises((UsageError, SimulationError)):
        load_tracker(str(tmp_path / "nope"))


@pytest.mark.parametrize("name", sorted(HANDMADE))
def test_handmade_tasks_equal_the_compiled_examples(name):
    dsl = pytest.importorskip("clare.dsl")
    if not hasattr(dsl, "load_task"):
        pytest.skip("clare.dsl.load_task not available")
    compiled = dsl.load_task(TASKS / f"{name}.clare")
    mine = HANDMADE[name]()
    assert compiled.events == mine.events
    rng = np.random.default_rng(1)
    for _ in range(50):
        word = rng.random((12, len(mine.events))) < 0.4
        assert compiled.names(compiled.run(list(word))) == mine.names(mine.run(list(word)))


def test_tracker_gets_the_instruction_when_given():
    a = hit_the_switch()
    fake = FakeTracker(a)
    seen = []
    real_reset = fake.reset

    def reset(task_text, init_text=None, batch=1, step_snap=None):
        seen.append(task_text)
        return real_reset(a.task, init_text, batch, step_snap)

    fake.reset = reset
    TrackerLayer(fake, a, ("switch_pressed",), "hit_the_switch", instruction="Hit it.").reset(2)
    TrackerLayer(fake, a, ("switch_pressed",), "hit_the_switch").reset(2)
    assert seen == ["Hit it.", a.task]


# -- the real distilled tracker in the loop ------------------------------------------------------

@pytest.fixture(scope="module")
def hts_tracker(tmp_path_factory):
    """A tracker distilled from hit_the_switch alone (hashing encoder, about 10 s); the fixture
    checks that it learnt the automaton on its validation walks."""
    pytest.importorskip("clare.distill")
    from clare.distill.dataset import DataConfig
    from clare.distill.runner import distill
    from clare.distill.tracker import Tracker
    from clare.distill.train import TrainConfig
    from clare.distill.walks import WalkConfig

    out = tmp_path_factory.mktemp("hts-model")
    result = distill(
        [hit_the_switch()], out, encoder="hash-32",
        data=DataConfig(walks=WalkConfig(walks=100, max_length=8), val_walks=40),
        train=TrainConfig(max_steps=100, batch_size=32, decoder_hidden=32, lr=5e-3,
                          eval_every=50, threads=1),
        cache_dir=out / "cache", progress=False)
    assert result.metrics["final"]["val"]["state_acc"] == 1.0, result.metrics["final"]
    return Tracker.load(out, cache_dir=out / "cache")


def test_real_tracker_in_the_loop_runs_the_episodes_the_dfa_runs(hts_tracker):
    from clare.policy.runner import SimConfig, simulate

    a = hit_the_switch()
    cfg = SimConfig("hit_the_switch", robots=3, episodes=4, seed=1)
    learnt = simulate(a, cfg, tracker=hts_tracker).to_json()
    exact = simulate(a, cfg).to_json()
    assert learnt["layer"] == "tracker" and exact["layer"] == "dfa"
    assert learnt["tracker_dfa_agreement"] == 1.0
    assert learnt["tracker_unknown_state_steps"] == 0
    for k in ("success_rate", "length_mean", "milestones", "counters"):
        assert learnt[k] == exact[k], k
    assert learnt["success_rate"] > 0


class EventBlind:
    """The real tracker, fed no events: its robots never learn the switch was pressed."""

    def __init__(self, tracker):
        self.tracker, self.family = tracker, tracker.family

    def reset(self, *args, **kw):
        return self.tracker.reset(*args, **kw)

    def step(self, events):
        return self.tracker.step(np.zeros_like(events))


def test_tracker_in_the_loop_is_measured_against_the_dfa(hts_tracker):
    from clare.policy.runner import SimConfig, simulate

    a = hit_the_switch()
    cfg = SimConfig("hit_the_switch", robots=3, episodes=2, horizon=150, seed=1)
    out = simulate(a, cfg, tracker=EventBlind(hts_tracker)).to_json()
    assert out["success_rate"] == 0.0  # nobody ever heads for the goal
    assert out["milestones"]["switch_pressed"] == 1.0  # though the switch was pressed
    assert out["tracker_dfa_agreement"] < 1.0
