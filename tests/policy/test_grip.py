"""The learned policy's grip: a hold intent thresholded at 0, starting at "hold" (network.py)."""

from __future__ import annotations

import torch
from handmade import task

from clare.policy.network import ActorNet, NetConfig, env_action
from clare.policy.runner import make_scenario_env


def test_env_action_sends_the_sign_of_the_grip():
    a = torch.tensor([[0.3, -0.2, 0.01], [0.0, 0.5, -0.01], [1.0, 1.0, 0.0]])
    out = env_action(a, NetConfig(obs_dim=4, h_dim=2))
    assert torch.equal(out[:, :2], a[:, :2])
    assert out[:, 2].tolist() == [1.0, -1.0, -1.0]
    # the scenario's three-zone rule sees a pick-up / hold or a release, never "between"
    assert (out[:, 2].abs() > 0.5).all()
    raw = env_action(a, NetConfig(obs_dim=4, h_dim=2, grip="box"))
    assert torch.equal(raw, a)


def test_a_fresh_actor_holds_what_it_touches():
    """At initialisation a sampled grip releases in a few percent of steps, not in 21% (the
    zero-mean TanhNormal with a 0.5 threshold that never learned to carry)."""
    torch.manual_seed(0)
    cfg = NetConfig(obs_dim=28, h_dim=8, hidden=32)
    actor = ActorNet(cfg)
    loc, scale = actor(torch.randn(256, 3, 28), torch.randn(256, 3, 8))
    sample = loc + scale * torch.randn_like(loc)
    release = (env_action(torch.tanh(sample), cfg)[..., 2] < 0).float().mean()
    assert release < 0.06
    old = ActorNet(NetConfig(obs_dim=28, h_dim=8, hidden=32, grip="box"))
    loc, _ = old(torch.randn(256, 3, 28), torch.randn(256, 3, 8))
    assert loc[..., 2].abs().mean() < 0.5  # the old initialisation: grip location near 0


def test_switch_cost_pays_the_pick_up():
    """four flags' ``switch`` cost falls by PICKUP_COST when a robot picks the key flag up and
    rises by it when the flag is dropped (the cost-to-go includes the pick-up)."""
    env = make_scenario_env("four_flags", n_envs=4, robots=3, seed=1,
                            options={"drop_prob": 0.0})
    sc = env.scenario
    sc.configure_task(task("four_flags_red"))
    env.reset()
    flag = sc.flags.pos[:, sc.key].clone()
    pos = sc.robot_pos().clone()
    pos[:, 0] = flag
    sc._move_robots(pos, torch.ones(4, dtype=torch.bool))
    before = sc.subtask_cost("switch")
    env.step([torch.tensor([[0.0, 0.0, 1.0]]).expand(4, 3)] * 3)  # grip, stand still
    assert (sc.flags.carrier[:, sc.key] == 0).all()
    after = sc.subtask_cost("switch")
    drop = after - before
    assert torch.allclose(drop[:, 0], torch.full((4,), -sc.PICKUP_COST), atol=0.02)
    env.step([torch.tensor([[0.0, 0.0, -1.0]]).expand(4, 3)] * 3)  # release off the switch
    assert (sc.flags.carrier[:, sc.key] < 0).all()
    assert (sc.subtask_cost("switch")[:, 1:] > after[:, 1:]).all()
