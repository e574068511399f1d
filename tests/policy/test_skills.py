"""The oracle skills' motion layer: the force it asks for lies in the unit disc and points
where the skill wants to go."""

from __future__ import annotations

import torch

from clare.policy import skills
from clare.policy.runner import make_scenario_env


def test_motion_force_is_clamped_to_the_unit_disc_keeping_its_direction():
    env = make_scenario_env("hit_the_switch", 4, 2, 0, {})
    env.reset()
    sc = env.scenario
    pos = sc.robot_pos()
    # far targets in four directions (robot 1 two metres off, robot 0 close): unclamped, the
    # P-controller's force would be many times the force limit 1
    offsets = torch.tensor([[1.5, 0.0], [0.0, -1.5], [-1.0, 1.0], [0.7, 0.3]])
    target = pos + offsets[:, None, :]
    force = skills.motion(sc, pos, target)
    norm = torch.linalg.vector_norm(force, dim=-1)
    assert (norm <= 1.0 + 1e-5).all(), norm
    assert (norm >= 1.0 - 1e-5).all(), norm  # saturated, not shrunk further
    # the clamp scales the vector (a per-component clamp would turn it)
    cos = torch.nn.functional.cosine_similarity(force, offsets[:, None, :].expand_as(force),
                                                dim=-1)
    assert (cos > 0.99).all(), cos


def test_motion_force_below_the_limit_is_left_alone():
    env = make_scenario_env("hit_the_switch", 1, 1, 0, {})
    env.reset()
    sc = env.scenario
    pos = sc.robot_pos()
    target = pos + torch.tensor([1e-3, 0.0])
    force = skills.motion(sc, pos, target)
    # the force that reaches v = K_P * err in one step under drag, from rest
    expected = (skills.K_P * 1e-3) / sc.world.dt
    assert torch.allclose(force[0, 0], torch.tensor([expected, 0.0]), atol=1e-5)
