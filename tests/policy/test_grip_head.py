"""The release as its own decision (``NetConfig.grip = "bernoulli"``,
clare.policy.grip_head): the initial P(release), the composite log-probability and entropy,
the deterministic action, the NaN path, and old configs."""

from __future__ import annotations

import math

import pytest
import torch
from tensordict import TensorDict

from clare.errors import SimulationError
from clare.policy.grip_head import ForceAndGrip
from clare.policy.network import (
    ActorNet,
    NetConfig,
    build,
    env_action,
    release_probability,
)

NET = {"obs_dim": 28, "h_dim": 8, "hidden": 16, "heads": 2, "critic_hidden": 32}


def _td(g: torch.Generator, b: int = 64) -> TensorDict:
    return TensorDict({"robot": TensorDict(
        {"observation": 3 * torch.randn(b, 3, 28, generator=g),
         "h": torch.randn(b, 3, 8, generator=g)}, batch_size=[b, 3])}, batch_size=[b])


def test_a_fresh_bernoulli_grip_lets_go_with_release_p_everywhere():
    """The grip row of the head's last layer starts at weight 0 and bias log((1 - p) / p): on
    any input a fresh actor lets go with probability ``release_p``, and its samples do so."""
    torch.manual_seed(0)
    for p in (0.015, 0.2):
        cfg = NetConfig(grip="bernoulli", release_p=p, **NET)
        loc, scale = ActorNet(cfg)(3 * torch.randn(512, 3, 28), torch.randn(512, 3, 8))
        assert torch.allclose(release_probability(loc, scale, cfg), torch.full((512, 3), p),
                              atol=1e-6)
        a = ForceAndGrip(loc, scale).sample((8,))
        assert set(a[..., 2].unique().tolist()) == {-1.0, 1.0}
        share = float((a[..., 2] < 0).float().mean())  # 12,288 draws
        assert abs(share - p) < 4 * math.sqrt(p * (1 - p) / a[..., 2].numel())
    # the default is the sign grip, whose initial leak (bias 1.5, scale 0.69) is about the same
    assert NetConfig(obs_dim=28).grip == "sign"


def test_log_prob_of_a_composite_action_is_the_sum_of_its_parts():
    from torchrl.modules import TanhNormal

    g = torch.Generator().manual_seed(3)
    loc = torch.randn(200, 3, 3, generator=g)
    scale = 0.1 + torch.rand(200, 3, 3, generator=g)
    dist = ForceAndGrip(loc, scale)
    a = dist.sample()
    hold = a[..., 2] > 0
    assert 0 < int(hold.sum()) < hold.numel()  # both grip values are in the batch
    force = TanhNormal(loc[..., :2], scale[..., :2], low=-1.0, high=1.0).log_prob(a[..., :2])
    p_hold = 1.0 / (1.0 + torch.exp(-loc[..., 2]))
    grip = torch.where(hold, torch.log(p_hold), torch.log(1.0 - p_hold))
    assert torch.allclose(dist.log_prob(a), force + grip, atol=1e-5)
    # the grip's scale output plays no part
    other = ForceAndGrip(loc, torch.cat([scale[..., :2], 5 * scale[..., 2:]], -1))
    assert torch.allclose(other.log_prob(a), dist.log_prob(a))


def test_entropy_is_the_force_estimate_plus_the_bernoulli_entropy():
    from torchrl.modules import TanhNormal

    g = torch.Generator().manual_seed(4)
    loc, scale = torch.randn(50, 3, 3, generator=g), 0.1 + torch.rand(50, 3, 3, generator=g)
    dist = ForceAndGrip(loc, scale)
    torch.manual_seed(7)
    got = dist.entropy()
    torch.manual_seed(7)
    force = TanhNormal(loc[..., :2], scale[..., :2], low=-1.0, high=1.0)
    p = torch.sigmoid(loc[..., 2])
    bern = -(p * torch.log(p) + (1 - p) * torch.log(1 - p))
    assert torch.allclose(got, -force.log_prob(force.rsample()) + bern, atol=1e-5)


def test_the_deterministic_action_holds_where_the_logit_says_hold():
    """TorchRL's DETERMINISTIC action is (tanh(loc_f), the Bernoulli's mode), and it is what
    ``clare simulate`` sends (env_action of tanh(loc))."""
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    torch.manual_seed(1)
    cfg = NetConfig(grip="bernoulli", **NET)
    actor, _ = build(cfg)
    net = actor.module[0].module
    with torch.no_grad():  # a grip that says "let go" on about half the inputs
        net.head[-1].weight[2].normal_()
        net.head[-1].bias[2] = 0.0
    g = torch.Generator().manual_seed(2)
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        out = actor(_td(g))
    a, loc = out["robot", "action"], out["robot", "loc"]
    let_go = loc[..., 2] < 0
    assert 0 < int(let_go.sum()) < let_go.numel()
    assert torch.equal(a[..., 2], torch.where(let_go, -1.0, 1.0))
    assert torch.allclose(a[..., :2], torch.tanh(loc[..., :2]))
    assert torch.equal(env_action(torch.tanh(loc), cfg), a)
    # a stochastic draw from a fresh (release_p 0.015) actor holds in most robot-steps
    fresh, _ = build(cfg)
    with set_exploration_type(ExplorationType.RANDOM):
        drawn = fresh(_td(g, 256))
    assert float((drawn["robot", "action"][..., 2] < 0).float().mean()) < 0.04
    lp = ForceAndGrip(drawn["robot", "loc"], drawn["robot", "scale"]).log_prob(
        drawn["robot", "action"])
    assert torch.allclose(drawn["robot", "action_log_prob"], lp, atol=1e-5)


def test_a_nan_logit_gives_a_nan_grip_not_a_release():
    loc = torch.zeros(4, 3, 3)
    loc[0, 1, 2] = float("nan")
    dist = ForceAndGrip(loc, torch.ones(4, 3, 3))
    for a in (dist.sample(), dist.deterministic_sample):
        assert torch.isnan(a[0, 1, 2]) and int(torch.isnan(a).sum()) == 1


def test_old_configs_keep_their_grip_and_bad_ones_are_refused():
    assert NetConfig.from_json({"obs_dim": 28}).grip == "box"  # before the grip field
    old = {k: v for k, v in NetConfig(obs_dim=28).to_json().items() if k != "release_p"}
    assert NetConfig.from_json(old).grip == "sign"  # before release_p: unchanged
    assert NetConfig(obs_dim=28, grip="bernoulli").to_json()["release_p"] == 0.015
    with pytest.raises(SimulationError, match="grip must be"):
        NetConfig(obs_dim=28, grip="coin")
    with pytest.raises(SimulationError, match="3-d action"):
        NetConfig(obs_dim=28, grip="bernoulli", action_dim=2)
    with pytest.raises(SimulationError, match="release_p"):
        NetConfig(obs_dim=28, grip="bernoulli", release_p=0.0)
