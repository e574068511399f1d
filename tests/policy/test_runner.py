"""The loop: reproducible with a seed, NaN actions rejected, team events measurably help."""

from __future__ import annotations

import pytest
import torch
from handmade import hit_the_switch, task

from clare.errors import SimulationError
from clare.policy import skills
from clare.policy.runner import SimConfig, simulate


def test_same_seed_same_result():
    cfg = SimConfig("four_flags", robots=2, episodes=3, horizon=60, seed=7)
    a = simulate(task("four_flags_blue"), cfg).to_json()
    b = simulate(task("four_flags_blue"), cfg).to_json()
    for k in ("success_rate", "length_mean", "milestones", "counters"):
        assert a[k] == b[k]


def test_non_finite_actions_are_rejected(monkeypatch):
    real = skills.OracleSkills.act

    def bad(self, states):
        out = real(self, states)
        out[0, 0, 0] = float("nan")
        return out

    monkeypatch.setattr(skills.OracleSkills, "act", bad)
    with pytest.raises(SimulationError, match="non-finite action"):
        simulate(hit_the_switch(), SimConfig("hit_the_switch", robots=2, episodes=1, horizon=5))


def test_actions_are_clamped_to_their_range():
    from clare.policy.runner import make_scenario_env

    env = make_scenario_env("hit_the_switch", 2, 2, 0, {})
    env.reset()
    sk = skills.OracleSkills(env.scenario, ("find_switch", "goal"))
    act = sk.act(torch.zeros(2, 2, dtype=torch.long).numpy())
    assert act.abs().max() <= 1.0


def test_no_skill_for_a_sub_task_is_an_error():
    from clare.policy.runner import make_scenario_env

    env = make_scenario_env("hit_the_switch", 1, 1, 0, {})
    with pytest.raises(SimulationError, match="no skill"):
        skills.OracleSkills(env.scenario, ("find_switch", "dance"))


def test_team_events_cut_redundant_presses_same_seeds():
    cfg = dict(robots=4, episodes=12, seed=3)
    on = simulate(hit_the_switch(), SimConfig("hit_the_switch", team_events=True, **cfg))
    off = simulate(hit_the_switch(), SimConfig("hit_the_switch", team_events=False, **cfg))
    r_on = on.summary["counters"]["redundant_presses"]["mean"]
    r_off = off.summary["counters"]["redundant_presses"]["mean"]
    assert r_on < r_off
    # without team events every robot must press the switch itself
    assert off.summary["counters"]["presses"]["mean"] >= 3.5


# -- full-task success, on scripted episodes ---------------------------------------------------
# The world's goal condition is scripted (env k holds it from step SCHEDULE[k] on), so what is
# measured is the runner's definition alone: success = world goal AND every robot accepting.

SCHEDULE = (3, 7, 10**9)
HORIZON = 12


def _one_state(name: str, accepting: bool):
    from clare.automata.automaton import Automaton, Edge, State
    from clare.automata.guards import TRUE

    return Automaton(events=("switch_pressed",), states=(State(name, "Stay.", accepting),),
                     initial=0, edges=((Edge(TRUE, 0),),), task="Stay.", name=name)


@pytest.fixture
def scripted_world(monkeypatch):
    """hit_the_switch with its success() replaced by SCHEDULE and a step counter per env, and
    every robot counted once per step by an extra counter ``steps``."""
    from clare.policy.scenarios import scenario_class

    cls = scenario_class("hit_the_switch")
    real_reset, real_post = cls.reset_world_at, cls.post_step

    def reset_world_at(self, env_index=None):
        real_reset(self, env_index)
        self._t = 0

    def post_step(self):
        real_post(self)
        self._t += 1

    def success(self):
        return self._t >= torch.tensor(SCHEDULE[: self.world.batch_dim])

    real_counters = cls.counters
    monkeypatch.setattr(cls, "reset_world_at", reset_world_at)
    monkeypatch.setattr(cls, "post_step", post_step)
    monkeypatch.setattr(cls, "success", success)
    monkeypatch.setattr(cls, "counters", lambda self: {
        **real_counters(self), "steps": torch.ones(self.world.batch_dim, dtype=torch.long)})
    return cls


def _scripted_run(automaton):
    cfg = SimConfig("hit_the_switch", robots=2, episodes=len(SCHEDULE), horizon=HORIZON)
    return simulate(automaton, cfg).summary


def test_full_success_needs_the_world_goal_when_every_robot_accepts(scripted_world):
    out = _scripted_run(_one_state("goal", accepting=True))
    assert out["successes"] == 2 and out["terminated"] == 2
    # episodes end at the first step the world goal holds (3, 7) or at the horizon
    assert out["length_mean"] == (3 + 7 + HORIZON) / 3
    assert out["length_success_median"] == 5.0
    assert out["milestones"]["team_at_goals"] == 2 / 3
    # counters stop with the episode: 3 + 7 + 12 steps were measured
    assert out["counters"]["steps"]["total"] == 3 + 7 + HORIZON


def test_full_success_needs_every_robot_accepting_when_the_world_goal_holds(scripted_world):
    out = _scripted_run(_one_state("find_switch", accepting=False))
    assert out["successes"] == 0 and out["terminated"] == 0 and out["truncated"] == 3
    assert out["length_mean"] == HORIZON
    assert out["counters"]["steps"]["total"] == 3 * HORIZON


def test_full_success_needs_every_robot_not_just_one_accepting(scripted_world, monkeypatch):
    # robot 0 alone sees the switch pressed (team events off): it alone reaches "goal"
    def events(self):
        ev = torch.zeros(self.world.batch_dim, self.n_robots, 1, dtype=torch.bool)
        ev[:, 0] = True
        return ev

    monkeypatch.setattr(scripted_world, "events", events)
    cfg = SimConfig("hit_the_switch", robots=2, episodes=len(SCHEDULE), horizon=HORIZON,
                    team_events=False)
    out = simulate(hit_the_switch(), cfg).summary
    assert out["successes"] == 0 and out["length_mean"] == HORIZON
    cfg = SimConfig("hit_the_switch", robots=1, episodes=len(SCHEDULE), horizon=HORIZON,
                    team_events=False)
    assert simulate(hit_the_switch(), cfg).summary["successes"] == 2
