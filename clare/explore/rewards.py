"""The exploration rewards of thesis 3.3, equations 3.3-3.9, as plain array functions.

Every coefficient is a field of :class:`RewardConfig`. The functions take numpy arrays (one
value per agent unless said otherwise) and are what the ``explore`` scenario computes each
step; they are tested against hand-computed values on tiny grids.

- (3.3) visit level ``nu = sigmoid(v_cell - theta_visit)`` of the cell an agent is in, ``v_cell``
  its visit count; a cell is *new* when ``nu < nu_min``.
- (3.4) ``r_explore = -alpha_exp * nu + alpha_new * 1[nu < nu_min]``.
- (3.5) ``r_head = alpha_head * h * 1[nu < nu_min]``, ``h`` in [0, 1] the heading potential of
  the cell (:func:`heading_potential`: 1 on the ROI, ``exp(-d / head_decay)`` at distance ``d``
  cells from its nearest ROI cell).
- (3.6) ``A_exp = exp(a * n_team / n_max) + b``, ``n_team`` the team's count of correctly covered
  targets after this step (the thesis's ``n_team,k+1``).
- (3.7) ``r_cover_i = n_i_correct * A_exp - beta_false * n_i_wrong`` (targets of the instructed
  class, of the other classes, newly covered by agent ``i`` this step).
- (3.8) ``r_cover = mean_j r_cover_j``, shared by the team.
- (3.9) once the team has covered all ``n_max`` instructed targets:
  ``r_term_i = rho_term * (1 - s - rho_move * |v_i|^2)``, ``s`` the team's termination flag;
  exploration, heading and the time penalty are masked after termination.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from clare.errors import SimulationError


@dataclass(frozen=True)
class RewardConfig:
    """The coefficients of equations 3.3-3.9 (defaults: a small, balanced setting)."""

    #: (3.3) visit threshold theta_visit, in visits (1.5: a cell's first visit, v = 1, is new,
    #: nu = 0.38; its second, v = 2, is not, nu = 0.62)
    theta_visit: float = 1.5
    #: (3.3) a cell is new when its visit level is below nu_min
    nu_min: float = 0.5
    #: (3.4) weight of the revisit penalty
    alpha_exp: float = 0.05
    #: (3.4) bonus for a new cell
    alpha_new: float = 0.2
    #: (3.5) weight of the heading bonus
    alpha_head: float = 0.3
    #: (3.5) decay length (cells) of the heading potential outside the ROI
    head_decay: float = 1.5
    #: (3.6) growth a and offset b of the exponential shaping
    shaping_a: float = 1.0
    shaping_b: float = 0.0
    #: (3.7) penalty per covered target of a wrong class
    beta_false: float = 0.5
    #: (3.9) terminal bonus and the movement penalty's weight
    rho_term: float = 1.0
    rho_move: float = 0.1
    #: per-step time penalty (masked after termination, thesis 3.3)
    time_penalty: float = 0.01

    def __post_init__(self) -> None:
        if self.head_decay <= 0:
            raise SimulationError("head_decay must be > 0")
        if not 0 < self.nu_min <= 1:
            raise SimulationError("nu_min must be in (0, 1]")


def visit_level(visits: np.ndarray, cfg: RewardConfig) -> np.ndarray:
    """Equation 3.3: ``sigmoid(v - theta_visit)``."""
    return 1.0 / (1.0 + np.exp(-(np.asarray(visits, dtype=np.float64) - cfg.theta_visit)))


def is_new(nu: np.ndarray, cfg: RewardConfig) -> np.ndarray:
    return np.asarray(nu) < cfg.nu_min


def explore_reward(nu: np.ndarray, cfg: RewardConfig) -> np.ndarray:
    """Equation 3.4."""
    nu = np.asarray(nu, dtype=np.float64)
    return -cfg.alpha_exp * nu + cfg.alpha_new * is_new(nu, cfg)


def heading_potential(roi: np.ndarray, cfg: RewardConfig) -> np.ndarray:
    """``h`` per cell of a ROI grid: 1 on the ROI, ``exp(-d / head_decay)`` off it, ``d`` the
    Euclidean distance in cells to the nearest ROI cell (all zeros without an ROI)."""
    roi = np.asarray(roi) > 0
    if not roi.any():
        return np.zeros(roi.shape)
    ys, xs = np.nonzero(roi)
    rr, cc = np.indices(roi.shape)
    d = np.sqrt((rr[..., None] - ys) ** 2 + (cc[..., None] - xs) ** 2).min(axis=-1)
    return np.exp(-d / cfg.head_decay)


def heading_reward(h: np.ndarray, nu: np.ndarray, cfg: RewardConfig) -> np.ndarray:
    """Equation 3.5."""
    return cfg.alpha_head * np.asarray(h, dtype=np.float64) * is_new(nu, cfg)


def shaping(n_team: int | np.ndarray, n_max: int | np.ndarray,
            cfg: RewardConfig) -> np.ndarray:
    """Equation 3.6 (elementwise over environments)."""
    n_max = np.asarray(n_max, dtype=np.float64)
    if np.any(n_max < 1):
        raise SimulationError("n_max must be >= 1")
    return np.exp(cfg.shaping_a * np.asarray(n_team, dtype=np.float64) / n_max) + cfg.shaping_b


def cover_reward(n_correct: np.ndarray, n_wrong: np.ndarray, a_exp: float,
                 cfg: RewardConfig) -> np.ndarray:
    """Equation 3.7 per agent (``n_wrong``: the sum over the other classes)."""
    return (np.asarray(n_correct, dtype=np.float64) * a_exp
            - cfg.beta_false * np.asarray(n_wrong, dtype=np.float64))


def team_cover(r_cover: np.ndarray) -> np.ndarray:
    """Equation 3.8: every agent gets the team mean (agents on the last axis)."""
    r = np.asarray(r_cover, dtype=np.float64)
    return np.broadcast_to(r.mean(axis=-1, keepdims=True), r.shape).copy()


def terminal_reward(velocity: np.ndarray, s: float, cfg: RewardConfig) -> np.ndarray:
    """Equation 3.9 per agent (``velocity`` ``[N, 2]``)."""
    v2 = (np.asarray(velocity, dtype=np.float64) ** 2).sum(axis=-1)
    return cfg.rho_term * (1.0 - s - cfg.rho_move * v2)


@dataclass(frozen=True)
class StepReward:
    """Each term of one step's reward per agent, and the total."""

    explore: np.ndarray
    head: np.ndarray
    cover: np.ndarray
    term: np.ndarray
    time: np.ndarray
    total: np.ndarray


def step_reward(visits: np.ndarray, h: np.ndarray, n_correct: np.ndarray,
                n_wrong: np.ndarray, n_team: int | np.ndarray, n_max: int | np.ndarray,
                velocity: np.ndarray, terminated: bool | np.ndarray, s: float | np.ndarray,
                cfg: RewardConfig, language: bool = True) -> StepReward:
    """One step's reward per agent (agents on the last axis; any leading axes are
    environments, with ``n_team``, ``n_max``, ``terminated`` and ``s`` one per environment):
    from its cell's visit count (after the visit) and heading potential, its newly covered
    targets, the team count and the team's termination. ``language`` False drops the heading
    term (the no-prompt baseline of figure 3.6)."""
    nu = visit_level(visits, cfg)
    live = 1.0 - np.asarray(terminated, dtype=np.float64)[..., None]
    r_exp = live * explore_reward(nu, cfg)
    r_head = live * heading_reward(h, nu, cfg) if language else np.zeros_like(nu)
    r_time = -live * cfg.time_penalty * np.ones_like(nu)
    a_exp = shaping(n_team, n_max, cfg)[..., None]
    r_cov = team_cover(cover_reward(n_correct, n_wrong, a_exp, cfg))
    s_ = np.asarray(s, dtype=np.float64)[..., None]
    r_term = (1.0 - live) * terminal_reward(velocity, s_, cfg)
    return StepReward(r_exp, r_head, r_cov, r_term, r_time,
                      r_exp + r_head + r_cov + r_term + r_time)
