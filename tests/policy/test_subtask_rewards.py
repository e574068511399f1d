"""Observations, sub-task costs and the one reward rule (clare.policy.rewards), every scenario."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from handmade import task

from clare.automata.paths import distance_to_accept, shortest_word
from clare.policy.rewards import RewardConfig, subtask_reward
from clare.policy.runner import make_scenario_env
from clare.policy.scenarios import NAMES
from clare.policy.scenarios.four_flags import COLOURS
from clare.policy.team_events import TeamEvents

TASK_OF = {
    "flag_return": "flag_return",
    "flag_defend": "flag_defend",
    "hit_the_switch": "hit_the_switch",
    "four_flags": "four_flags_red",
}
#: documented per-robot observation sizes (see each scenario's ``observation`` docstring)
OBS_DIM = {"four_flags": 28, "hit_the_switch": 12, "flag_return": 15, "flag_defend": 15}


@pytest.mark.parametrize("name", NAMES)
def test_observation_and_subtask_cost_shapes(name):
    env = make_scenario_env(name, n_envs=4, robots=3, seed=2, options={})
    sc = env.scenario
    sc.configure_task(task(TASK_OF[name]))
    env.reset()
    for _ in range(3):
        env.step([torch.rand(4, 3) * 2 - 1 for _ in range(3)])
    obs = torch.stack([sc.observation(r) for r in sc.robots], 1)
    assert obs.shape == (4, 3, OBS_DIM[name]) and torch.isfinite(obs).all()
    # positions first: the graph's pos
    assert torch.equal(obs[..., :2], sc.robot_pos())
    a = task(TASK_OF[name])
    assert {s.name for s in a.states} <= set(sc.subtask_names())
    for s in sc.subtask_names():
        c = sc.subtask_cost(s)
        assert c.shape == (4, 3) and torch.isfinite(c).all() and (c >= 0).all()


@pytest.mark.parametrize("name", NAMES)
def test_prepared_subtask_is_live(name):
    """After ``prepare_subtask(s)``, one step of every robot's DFA from s on the world's team
    events never moves away from acceptance: the sub-task is live in that world."""
    a = task(TASK_OF[name])
    dist = distance_to_accept(a)
    for q, state in enumerate(a.states):
        env = make_scenario_env(name, n_envs=8, robots=3, seed=q, options={"drop_prob": 0.0})
        sc = env.scenario
        sc.configure_task(a)
        env.reset()
        sc.prepare_subtask(state.name, torch.ones(8, dtype=torch.bool))
        team = TeamEvents.build(sc.EVENTS, sc.TEAM_EVENTS, sc.COMM_RADIUS)
        ev = team(sc.events(), sc.robot_pos()).reshape(24, -1).numpy()
        cols = [sc.EVENTS.index(e) for e in a.events]
        nxt = a.batch_step(np.full(24, q), ev[:, cols])
        assert (dist[nxt] <= dist[q]).all(), (state.name, a.names(nxt))


def test_distance_to_accept_and_shortest_words():
    a = task("four_flags_red")
    assert distance_to_accept(a).tolist() == [2, 1, 0]
    for q in range(3):
        word = shortest_word(a, q)
        assert len(word) == distance_to_accept(a)[0] - distance_to_accept(a)[q]
        assert a.run(word)[-1] == q
    assert [sorted(s) for s in shortest_word(a, 1)] == [["found_red"]]
    d = distance_to_accept(task("flag_defend"))
    assert d.tolist() == [1, 0, 0]


def _reward(q_prev, q_now, cost_prev=1.0, cost_now=1.0, success=False):
    dist = distance_to_accept(task("four_flags_red"))
    cfg = RewardConfig()
    q_prev = torch.tensor([q_prev])
    q_now = torch.tensor([q_now])
    return subtask_reward(cfg, dist, q_prev, q_now, torch.full((1, 3), cost_prev),
                          torch.full((1, 3), cost_now), torch.tensor([success]),
                          torch.zeros(1, 3, 3), torch.tensor([[[0, 0], [1, 0], [0, 1]]]).float(),
                          0.05)


def test_reward_rises_when_the_automaton_progresses_and_falls_when_it_regresses():
    same = _reward([1, 1, 1], [1, 1, 1])
    fwd = _reward([1, 1, 1], [2, 1, 1])
    back = _reward([1, 1, 1], [0, 1, 1])
    assert (fwd.reward > same.reward).all() and (back.reward < same.reward).all()
    assert bool(fwd.forward) and not bool(fwd.regress)
    assert bool(back.regress) and not bool(back.forward)
    assert not bool(same.changed) and bool(fwd.changed)


def test_shaping_rewards_getting_closer_and_success():
    closer = _reward([1, 1, 1], [1, 1, 1], cost_prev=1.0, cost_now=0.9)
    further = _reward([1, 1, 1], [1, 1, 1], cost_prev=1.0, cost_now=1.1)
    assert (closer.reward > further.reward).all()
    won = _reward([2, 2, 2], [2, 2, 2], success=True)
    idle = _reward([2, 2, 2], [2, 2, 2])
    assert (won.reward > idle.reward).all()


def test_sparse_reward_pays_only_success():
    dist = distance_to_accept(task("four_flags_red"))
    cfg = RewardConfig(sparse=True)
    args = dict(cost_prev=torch.ones(1, 3), cost_now=torch.zeros(1, 3),
                actions=torch.ones(1, 3, 3), pos=torch.zeros(1, 3, 2), robot_radius=0.05)
    r = subtask_reward(cfg, dist, torch.tensor([[0, 0, 0]]), torch.tensor([[1, 1, 1]]),
                       success=torch.tensor([False]), **args)
    assert (r.reward == 0).all()
    r = subtask_reward(cfg, dist, torch.tensor([[2, 2, 2]]), torch.tensor([[2, 2, 2]]),
                       success=torch.tensor([True]), **args)
    assert (r.reward > 0).all()


def test_flag_return_idle_at_base_trains_the_release_on_the_base():
    """``idle_at_base`` is entered when a robot steps onto the base, often the carrier still
    holding the flag: some prepared worlds must start so, and letting go there must pay more
    than holding on (the first version always started with the flag home, so the release on
    the base was never trained, and a cost blind to the flag paid nothing for it)."""
    env, sc = _flag_return_worlds(64)
    sc.prepare_subtask("idle_at_base", torch.ones(64, dtype=torch.bool))
    carried = sc.flags.carrier[:, 0] >= 0
    assert 0 < int(carried.sum()) < 64 and not bool(sc.flags.placed[carried, 0].any())
    carrier = sc.flags.carrier[carried, 0]
    assert bool(sc.on_base()[carried].gather(1, carrier[:, None]).all())
    before = sc.subtask_cost("idle_at_base")
    state = [(r.state.pos.clone(), r.state.vel.clone()) for r in sc.robots]

    def step(grip: float) -> torch.Tensor:
        for r, (p, v) in zip(sc.robots, state, strict=True):
            r.set_pos(p, batch_index=None)
            r.set_vel(v, batch_index=None)
        sc.flags.carrier[:, 0] = torch.where(carried, sc.flags.carrier[:, 0], -1)
        sc.flags.placed[:, 0] = ~carried
        env.step([torch.tensor([[0.0, 0.0, grip]]).expand(64, 3) for _ in sc.robots])
        return (before - sc.subtask_cost("idle_at_base"))[carried].sum(-1)

    hold, release = step(1.0), step(-1.0)
    assert bool(sc.flags.placed[carried, 0].all())
    assert (release > hold + 0.4).all()


def _switch_starts(b: int, seed: int, colour: str, **options):
    """A four-flags scenario of ``b`` worlds with every world prepared for ``switch``."""
    env = make_scenario_env("four_flags", n_envs=b, robots=3, seed=seed, options=options)
    sc = env.scenario
    sc.configure_task(task(f"four_flags_{colour}"))
    env.reset()
    sc.prepare_subtask("switch", torch.ones(b, dtype=torch.bool))
    return sc


def test_four_flags_carry_starts_include_the_flag_held_on_the_switch():
    """Every ``switch`` segment used to start at the key flag's corner, and a trained carrier
    took the flag towards the switch but never let go on it (a release off the switch loses the
    segment, docs/benchmarks.md, "the carry segment"). By default half of the starts are later
    in the carry: the flag held somewhere on the way, or (half of those) within the switch's
    zone, so that letting go there is tried; the rest as before, at the corner."""
    sc = _switch_starts(400, 5, "red")
    k = sc.key
    to_switch = torch.linalg.vector_norm(sc.flags.pos[:, k] - sc.switch_pos, dim=-1)
    from_corner = torch.linalg.vector_norm(sc.flags.pos[:, k] - sc.flags.origin[:, k], dim=-1)
    held = sc.flags.carrier[:, k] >= 0
    on_switch = held & (to_switch <= sc.switch_r)
    later = from_corner > 0.04 * 2**0.5 + 1e-6
    assert 60 <= int(on_switch.sum()) <= 140  # a quarter of 400
    assert 140 <= int(later.sum()) <= 260  # about half (a few on-the-way starts by the corner)
    assert bool(held[later].all())  # later in the carry: always carrying
    assert 0.15 < float(held[~later].float().mean()) < 0.85  # at the corner: about half
    assert not bool(sc.flags.placed[:, k].any())
    sc0 = _switch_starts(400, 5, "red", carry_start_p=0.0)
    off = torch.linalg.vector_norm(sc0.flags.pos[:, k] - sc0.flags.origin[:, k], dim=-1)
    assert bool((off <= 0.04 * 2**0.5 + 1e-6).all())  # carry_start_p = 0: all at the corner


def test_four_flags_switch_starts_include_a_key_flag_sensed_but_not_yet_fetched():
    """The whole task enters ``switch`` when a robot comes within ``sense_r`` of the key flag;
    training must start there too (before, a robot always stood within 0.04 of the flag, and a
    trained policy picked up the key flag in 8-39% of whole-task episodes). A third of the
    starts at the corner: the nearest robot 0.1-0.95 ``sense_r`` from the free flag, the team's
    ``found_<key>`` firing; the others as before."""
    sc = _switch_starts(600, 7, "blue", carry_start_p=0.0)
    k = sc.key
    nearest = torch.linalg.vector_norm(sc.robot_pos() - sc.flags.pos[:, k, None], dim=-1)
    nearest = nearest.min(dim=1).values
    free = sc.flags.carrier[:, k] < 0
    seen = free & (nearest > 0.04 * 2**0.5 + 1e-6)  # the others stand by the flag
    assert 150 <= int(seen.sum()) <= 250  # a third of 600
    assert bool((nearest[seen] <= 0.95 * sc.sense_r + 1e-6).all())
    # out of reach: the flag must still be fetched (a few seers clamped at a wall come nearer)
    assert float((nearest[seen] > sc.reach).float().mean()) >= 0.98
    assert 150 <= int((~free).sum()) <= 250  # half of the other two thirds carry it
    found = sc.events()[:, :, list(sc.EVENTS).index(f"found_{COLOURS[k]}")].any(dim=1)
    assert bool(found.all())
    assert not bool(sc.flags.placed[:, k].any())


def test_flag_return_navigate_home_starts_include_a_flag_seen_but_not_yet_fetched():
    """The whole task enters ``navigate_home`` when a robot comes within ``sense_r`` of the free
    flag; training must start there too (before, every segment began with a robot within 0.04
    of the flag, and a learned policy never fetched a flag it had only seen: 0/64 whole-task
    episodes). A third of the prepared worlds: a robot 0.1-``sense_r`` from a free flag, its
    ``found_flag`` firing; the others as before, the flag carried in about half of them."""
    env, sc = _flag_return_worlds(300)
    sc.prepare_subtask("navigate_home", torch.ones(300, dtype=torch.bool))
    nearest = torch.linalg.vector_norm(sc.robot_pos() - sc.flags.pos[:, 0, None], dim=-1)
    nearest = nearest.min(dim=1).values
    free = sc.flags.carrier[:, 0] < 0
    seen = free & (nearest >= 0.1 - 1e-6)
    assert 70 <= int(seen.sum()) <= 130  # a third of 300
    assert bool((nearest[seen] <= 0.95 * sc.sense_r + 1e-6).all())
    assert bool((nearest[~seen] <= 0.04 * 2**0.5 + 1e-6).all())  # the others by the flag
    carried = int((~free).sum())
    assert 70 <= carried <= 130  # half of the other two thirds
    found = sc.events()[:, :, list(sc.EVENTS).index("found_flag")].any(dim=1)
    assert bool(found.all())


def test_a_forward_move_the_world_does_not_back_is_a_regress():
    """``backed`` false for the robot that moved forward: the step is paid and judged as a
    regress (the automaton advanced on an event, the sub-task is not done)."""
    dist = distance_to_accept(task("four_flags_red"))
    args = dict(cost_prev=torch.ones(1, 3), cost_now=torch.ones(1, 3),
                success=torch.tensor([False]), actions=torch.zeros(1, 3, 3),
                pos=torch.tensor([[[0, 0], [1, 0], [0, 1]]]).float(), robot_radius=0.05)
    q_prev, q_now = torch.tensor([[1, 1, 1]]), torch.tensor([[2, 1, 1]])
    cfg = RewardConfig()
    backed = subtask_reward(cfg, dist, q_prev, q_now, **args,
                            backed=torch.tensor([[True, False, False]]))
    hollow = subtask_reward(cfg, dist, q_prev, q_now, **args,
                            backed=torch.tensor([[False, True, True]]))
    assert bool(backed.forward) and not bool(backed.regress)
    assert bool(hollow.regress) and not bool(hollow.forward)
    assert (hollow.reward < backed.reward).all()


def test_flag_return_backs_navigate_home_only_for_the_flag_brought_home():
    """Stepping onto the base in ``navigate_home`` leaves it on the automaton (``on_base``);
    the world backs that only for the robot carrying the flag, or for any once it is home."""
    _, sc = _flag_return_worlds(4)
    sc.flags.carrier[:, 0] = torch.tensor([1, -1, -1, 2])
    sc.flags.placed[:, 0] = torch.tensor([False, False, True, False])
    done = sc.subtask_done("navigate_home")
    assert done.tolist() == [[False, True, False], [False, False, False], [True, True, True],
                             [False, False, True]]
    assert bool(sc.subtask_done("explore").all()) and bool(sc.subtask_done("idle_at_base").all())


def _flag_return_worlds(n: int):
    """``n`` reset flag_return worlds of 3 robots that never drop the flag: (env, scenario)."""
    env = make_scenario_env("flag_return", n_envs=n, robots=3, seed=0,
                            options={"drop_prob": 0.0})
    env.scenario.configure_task(task("flag_return"))
    env.reset()
    return env, env.scenario
