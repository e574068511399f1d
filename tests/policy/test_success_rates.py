"""Regression guards for the must-show figures (full size: docs/benchmarks.md).

Sized by the ``slow_scale`` fixture (1.0 = the 500 episodes of the issue; CI runs 0.1)."""

from __future__ import annotations

import pytest
from handmade import task

from clare.policy.runner import SimConfig, simulate


@pytest.mark.slow
@pytest.mark.parametrize("colour", ["red", "purple"])
def test_four_flags_scripted_dfa_success_at_least_95_percent(colour, slow_scale):
    n = max(20, int(500 * slow_scale))
    out = simulate(task(f"four_flags_{colour}"),
                   SimConfig("four_flags", robots=3, episodes=n, seed=0)).to_json()
    assert out["success_rate"] >= 0.95, out


@pytest.mark.slow
def test_hit_the_switch_team_events_cut_presses_and_length(slow_scale):
    n = max(20, int(500 * slow_scale))
    cfg = dict(robots=5, episodes=n, seed=0)
    on = simulate(task("hit_the_switch"), SimConfig("hit_the_switch", **cfg)).summary
    off = simulate(task("hit_the_switch"),
                   SimConfig("hit_the_switch", team_events=False, **cfg)).summary
    assert on["counters"]["redundant_presses"]["mean"] < off["counters"]["redundant_presses"][
        "mean"]
    assert on["length_mean"] < off["length_mean"]
