"""The actor's bounded TanhNormal scale (clare.policy.scale, network.action_scale)."""

from __future__ import annotations

import math

import pytest
import torch

from clare.errors import SimulationError
from clare.policy.network import NetConfig, action_scale


def test_the_bounded_scale_starts_where_softplus_did_and_never_exceeds_its_bound():
    cfg = NetConfig(obs_dim=4, h_dim=2)
    raw = torch.tensor([-1e4, -50.0, -1.0, 0.0, 1.0, 50.0, 1e4])
    s = action_scale(raw, cfg)
    assert (s >= cfg.min_scale).all() and (s <= cfg.max_scale).all()
    assert (s[1:] >= s[:-1]).all()  # monotone in raw
    assert s[3].item() == pytest.approx(math.log(2) + cfg.min_scale, abs=1e-6)
    assert s[-1].item() == pytest.approx(cfg.max_scale, abs=1e-6)
    unbounded = NetConfig(obs_dim=4, h_dim=2, max_scale=None)
    assert torch.allclose(action_scale(raw, unbounded),
                          torch.nn.functional.softplus(raw) + cfg.min_scale)
    assert action_scale(raw, unbounded)[-1] > 100  # what the bound is for


def test_a_bound_below_the_initial_scale_is_refused():
    with pytest.raises(SimulationError, match="max_scale"):
        NetConfig(obs_dim=4, h_dim=2, max_scale=0.5)


def test_a_checkpoint_written_before_the_bound_loads_unbounded(tmp_path):
    from clare.policy.checkpoint import save_policy
    from clare.policy.learned import LearnedPolicy
    from clare.policy.network import ActorNet

    cfg = NetConfig(obs_dim=9, h_dim=4, hidden=16, heads=2, max_scale=None)
    weights = {f"actor.{k}": v for k, v in ActorNet(cfg).state_dict().items()}
    net = cfg.to_json()
    del net["max_scale"]
    save_policy(tmp_path, weights, {"scenario": "four_flags", "tasks": [], "net": net})
    assert LearnedPolicy.load(tmp_path).config.max_scale is None
