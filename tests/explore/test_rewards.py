"""Equations 3.3-3.9 against values computed by hand on tiny grids; the ROI spawn prior."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from clare.errors import SimulationError
from clare.explore import prior
from clare.explore.rewards import (
    RewardConfig,
    cover_reward,
    explore_reward,
    heading_potential,
    heading_reward,
    shaping,
    step_reward,
    team_cover,
    terminal_reward,
    visit_level,
)

CFG = RewardConfig(theta_visit=2.0, nu_min=0.5, alpha_exp=0.1, alpha_new=1.0, alpha_head=0.5,
                   head_decay=1.0, shaping_a=2.0, shaping_b=-1.0, beta_false=0.3,
                   rho_term=2.0, rho_move=0.5, time_penalty=0.01)


def sig(x):
    return 1 / (1 + math.exp(-x))


def test_visit_level_is_equation_3_3():
    nu = visit_level(np.array([0, 1, 2, 5]), CFG)
    assert nu == pytest.approx([sig(-2), sig(-1), 0.5, sig(3)])


def test_explore_reward_is_equation_3_4():
    # visits 1: nu = sig(-1) = 0.2689 < 0.5 (new); visits 3: nu = sig(1) = 0.7311 (not new);
    # visits 2: nu = 0.5, not < nu_min (not new)
    r = explore_reward(visit_level(np.array([1, 3, 2]), CFG), CFG)
    assert r == pytest.approx([-0.1 * sig(-1) + 1.0, -0.1 * sig(1), -0.05])


def test_heading_potential_on_a_3x3_grid():
    roi = np.array([[1, 0, 0], [0, 0, 0], [0, 0, 0]])
    h = heading_potential(roi, CFG)
    want = np.exp(-np.array([[0, 1, 2], [1, math.sqrt(2), math.sqrt(5)],
                             [2, math.sqrt(5), math.sqrt(8)]]))
    assert h == pytest.approx(want)
    assert heading_potential(np.zeros((2, 2)), CFG) == pytest.approx(np.zeros((2, 2)))


def test_heading_reward_is_equation_3_5_only_on_new_cells():
    nu = visit_level(np.array([0, 4]), CFG)  # new, not new
    r = heading_reward(np.array([0.8, 1.0]), nu, CFG)
    assert r == pytest.approx([0.5 * 0.8, 0.0])


def test_shaping_is_equation_3_6():
    assert float(shaping(0, 3, CFG)) == pytest.approx(math.exp(0) - 1)
    assert float(shaping(2, 3, CFG)) == pytest.approx(math.exp(4 / 3) - 1)
    with pytest.raises(SimulationError):
        shaping(1, 0, CFG)


def test_cover_rewards_are_equations_3_7_and_3_8():
    a = float(shaping(2, 4, CFG))  # exp(1) - 1
    r = cover_reward(np.array([1, 0, 2]), np.array([0, 1, 1]), a, CFG)
    assert r == pytest.approx([a, -0.3, 2 * a - 0.3])
    shared = team_cover(r)
    assert shared == pytest.approx([(3 * a - 0.6) / 3] * 3)


def test_terminal_reward_is_equation_3_9():
    v = np.array([[0.0, 0.0], [0.3, 0.4]])  # |v|^2 = 0, 0.25
    assert terminal_reward(v, 0.0, CFG) == pytest.approx([2.0, 2 * (1 - 0.125)])
    assert terminal_reward(v, 1.0, CFG) == pytest.approx([0.0, 2 * (-0.125)])


def test_step_reward_sums_the_terms_and_masks_after_termination():
    visits = np.array([1, 3])
    h = np.array([1.0, 0.2])
    v = np.array([[0.0, 0.0], [1.0, 0.0]])
    live = step_reward(visits, h, np.array([1, 0]), np.array([0, 0]), 1, 2, v, False, 0.0, CFG)
    a = math.exp(1) - 1
    assert live.explore == pytest.approx([-0.1 * sig(-1) + 1, -0.1 * sig(1)])
    assert live.head == pytest.approx([0.5, 0.0])
    assert live.cover == pytest.approx([a / 2, a / 2])
    assert live.term == pytest.approx([0, 0]) and live.time == pytest.approx([-0.01, -0.01])
    assert live.total == pytest.approx(live.explore + live.head + live.cover + live.time)
    done = step_reward(visits, h, np.array([0, 1]), np.array([0, 0]), 2, 2, v, True, 0.0, CFG)
    assert done.explore == pytest.approx([0, 0]) and done.head == pytest.approx([0, 0])
    assert done.time == pytest.approx([0, 0])
    assert done.term == pytest.approx([2.0, 2 * (1 - 0.5)])
    assert done.cover == pytest.approx([(math.exp(2) - 1) / 2] * 2)
    plain = step_reward(visits, h, np.array([0, 0]), np.array([0, 0]), 0, 2, v, False, 0.0,
                        CFG, language=False)
    assert plain.head == pytest.approx([0, 0])


def test_spawn_distribution_mixes_roi_and_map_by_confidence():
    roi = np.zeros((10, 10))
    roi[0, :4] = 1
    for q, w in prior.BROADEN.items():
        p = prior.spawn_distribution(roi, q)
        assert p.sum() == pytest.approx(1.0)
        assert p[0, 0] == pytest.approx((1 - w) / 4 + w / 100)
        assert p[5, 5] == pytest.approx(w / 100)
    with pytest.raises(SimulationError):
        prior.spawn_distribution(roi, "total")


@pytest.mark.parametrize("confidence", ["high", "moderate", "low"])
def test_spawned_cells_follow_the_roi_prior_chi_square(confidence):
    roi = np.zeros((10, 10))
    roi[2:4, 6:9] = 1
    p = prior.spawn_distribution(roi, confidence).reshape(-1)
    n = 20_000
    cells = prior.spawn_cells(roi, confidence, n, np.random.default_rng(7))
    # pool the off-ROI cells (expected counts are small or zero) into one bin
    on = p > p.min() if confidence != "high" else p > 0
    counts = np.bincount(cells, minlength=100)
    obs = np.append(counts[on], counts[~on].sum())
    exp = np.append(p[on], p[~on].sum()) * n
    keep = exp > 0
    assert obs[~keep].sum() == 0
    _, pvalue = stats.chisquare(obs[keep], exp[keep])
    assert pvalue > 1e-3
    # and a wrong prior (the other confidence's) is rejected
    if confidence == "high":
        alt = prior.spawn_distribution(roi, "low").reshape(-1)
        exp_alt = np.append(alt[on], alt[~on].sum()) * n
        assert stats.chisquare(obs, exp_alt).pvalue < 1e-6


def test_low_confidence_puts_more_targets_outside_the_roi():
    roi = np.zeros((10, 10))
    roi[4:6, 4:6] = 1
    rng = np.random.default_rng(0)
    out = {q: (roi.reshape(-1)[prior.spawn_cells(roi, q, 5000, rng)] == 0).mean()
           for q in ("high", "moderate", "low")}
    assert out["high"] == 0 < out["moderate"] < out["low"]


def test_cell_to_xy_lands_inside_its_cell():
    rng = np.random.default_rng(0)
    xy = prior.cell_to_xy(np.array([0, 9, 90, 99]), 10, 2.0, rng)
    assert (xy[0, 0] < -0.8) and (xy[0, 1] > 0.8)   # north-west
    assert (xy[1, 0] > 0.8) and (xy[1, 1] > 0.8)    # north-east
    assert (xy[2, 0] < -0.8) and (xy[2, 1] < -0.8)  # south-west
    assert (xy[3, 0] > 0.8) and (xy[3, 1] < -0.8)   # south-east
