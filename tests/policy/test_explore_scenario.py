"""The ``explore`` scenario (thesis 3.3): resets, steps, observes; its rewards are eqs. 3.3-3.9."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from clare.errors import SimulationError
from clare.explore.labels import ExploreLabel
from clare.explore.rewards import RewardConfig, step_reward, visit_level
from clare.policy.scenarios.explore import Scenario


def make(n_envs=2, robots=2, **opts):
    from vmas import make_env

    return make_env(Scenario(), num_envs=n_envs, device="cpu", seed=0, clamp_actions=True,
                    n_robots=robots, **opts)


def corner_label(confidence="high", count=1):
    g = np.zeros((10, 10), dtype=int)
    g[0, 0] = g[0, 1] = 1
    return ExploreLabel.make(g, "red", count, confidence)


@pytest.mark.parametrize("side", [1.0, 2.0, 4.0])
def test_explore_resets_steps_and_observes_on_several_map_sizes(side):
    env = make(side=side)
    obs = env.reset()
    assert all(o.shape == (2, 12 + 2 * 9) and torch.isfinite(o).all() for o in obs)
    for _ in range(5):
        obs, rew, done, info = env.step([torch.rand(2, 3) * 2 - 1 for _ in range(2)])
    assert rew[0].shape == (2,) and torch.isfinite(rew[0]).all()
    assert env.scenario.events().shape == (2, 2, 2)
    assert env.scenario.visits.sum().item() == pytest.approx(5 * 2 * 2)


def test_high_confidence_targets_spawn_on_the_roi():
    env = make(n_envs=8, labels=[corner_label("high", 3)])
    env.reset()
    sc = env.scenario
    cells = sc.cells(sc.target_pos[:, :3])
    assert set(cells.flatten().tolist()) <= {0, 1}
    assert (sc.target_colour[:, :3] == 0).all() and (sc.target_colour[:, 3:6] != 0).all()


def test_first_step_reward_matches_equations_3_3_to_3_9():
    cfg = RewardConfig(alpha_new=1.0, alpha_exp=0.1, alpha_head=0.5, time_penalty=0.02)
    env = make(n_envs=1, robots=2, labels=[corner_label("high", 1)], reward=cfg)
    env.reset()
    sc = env.scenario
    target = sc.target_pos[0, 0].clone()
    sc.robots[0].set_pos(target[None], batch_index=None)      # robot 0 on the target
    sc.robots[1].set_pos(torch.tensor([[0.5, -0.5]]), batch_index=None)
    obs, rew, done, info = env.step([torch.zeros(1, 3), torch.zeros(1, 3)])
    pos = sc.robot_pos()[0]
    cell = sc.cells(pos)
    h = sc.head[0, cell].numpy()
    # the one instructed target is covered at once: the team terminates on this step
    want = step_reward(np.ones(2), h, np.array([1, 0]), np.array([0, 0]), 1, 1,
                       sc.robot_vel()[0].numpy(), True, 0.0, cfg)
    assert torch.tensor([rew[0][0], rew[1][0]]).numpy() == pytest.approx(want.total, abs=1e-5)
    assert done[0] and sc.events()[0, 0, 0] and not sc.events()[0, 1, 0]
    # by hand: A_exp = exp(1) + 0, shared mean over the 2 robots; r_term = 1 - 0.1 |v|^2
    v2 = (sc.robot_vel()[0] ** 2).sum(-1).numpy()
    hand = np.exp(1.0) / 2 + 1.0 * (1 - 0.1 * v2)
    assert want.total == pytest.approx(hand)
    assert visit_level(np.ones(1), cfg)[0] < cfg.nu_min


def test_exploration_reward_before_termination_and_without_language():
    cfg = RewardConfig()
    for language in (True, False):
        env = make(n_envs=1, robots=1, labels=[corner_label("high", 2)], reward=cfg,
                   language=language, distractors=0)
        env.reset()
        sc = env.scenario
        sc.robots[0].set_pos(torch.tensor([[-0.95, 0.95]]), batch_index=None)  # ROI cell 0
        sc.target_pos[0, :2] = torch.tensor([[0.9, -0.9], [0.8, -0.9]])
        obs, rew, done, info = env.step([torch.zeros(1, 3)])
        nu = visit_level(np.ones(1), cfg)[0]
        head = cfg.alpha_head * 1.0 if language else 0.0
        want = -cfg.alpha_exp * nu + cfg.alpha_new + head - cfg.time_penalty
        assert float(rew[0][0]) == pytest.approx(want, abs=1e-5)
        assert not done[0]


def test_bad_options_are_rejected():
    with pytest.raises(SimulationError, match="side"):
        make(side=0.1)
    with pytest.raises(SimulationError, match="window"):
        make(window=2)
    with pytest.raises(SimulationError, match="unknown scenario options"):
        make(colour="red")
