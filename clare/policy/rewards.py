"""Sub-task rewards from automaton progress: one rule, written once (thesis 4.3).

A scenario declares, next to its layout, a *cost-to-go* per sub-task (automaton state name) and
robot: the distance to the object the state's skill moves to or holds around
(``EventScenario.subtask_cost``). Everything else is generic and lives here, so a new task file
over an existing scenario needs no new reward code:

* progress is measured on the automaton: ``d(q)``, the number of steps from state q to an
  accepting state (:func:`clare.automata.paths.distance_to_accept`);
* reward of robot i for one step from world s to s', robot i's automaton in state ``k`` before
  the step (its own sub-task: per-robot automata move on at different steps)::

      r_i = w (c_k,i(s) - gamma c_k,i(s'))          potential-based shaping, Phi = -c (Ng 1999;
                                                    gamma = 1 by default, see RewardConfig);
                                                    the same state's cost at both ends, so a
                                                    step that changes the state pays no jump
                                                    between two states' costs
            + B [some robot's d(q) decreased]       the automaton left the state forward
            - P [some robot's d(q) increased]       it regressed, or moved forward on an event
                                                    while the world says the sub-task is not
                                                    done (``EventScenario.subtask_done``)
            + S [world success in an accepting state]
            - a |u_i|^2 - k (collisions of robot i)

The forward / regress terms are team terms (team events move a connected component together).

On a step that ends the episode (a segment terminated: lost, done or won; not a time-out, whose
value is bootstrapped), the shaping's next potential is 0, not the cost of the state the world is
left in: ``r_i = w c_k,i(s) + ...`` (:func:`terminal_shaping`). Ng et al. (1999) need the
potential of every absorbing state to be the same constant for the shaping to leave the optimal
policy unchanged. Without it a segment lost in a world that resets an object pays the cost of
the reset world, which depends on where the robots stood when it was lost: four flags' carry
cost has each robot's distance to the key flag in it and a dropped flag goes back to its
corner, so a carry lost after a distance x had been paid ``w x`` and was charged about
``1.5 w x``, and a carrier that could not yet deliver learned to walk the flag *away* from the
switch, towards the corner where losing it costs least (docs/benchmarks.md, "fifth session").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch


@dataclass(frozen=True)
class RewardConfig:
    """Weights of the sub-task reward (module docstring)."""

    shaping: float = 2.0
    #: discount of the shaping term. 1 (the plain distance difference, as VMAS's own
    #: navigation reward): with gamma < 1 a robot idling far away earns (1 - gamma) c per
    #: step, and a segment that terminates forfeits that stream, which cancels most of the
    #: progress bonus (a 160k-frame pilot on four flags with 0.99 showed no rise in reward;
    #: other settings differed too, so the cause was not isolated).
    gamma: float = 1.0
    progress_bonus: float = 3.0
    regress_penalty: float = 3.0
    success_bonus: float = 3.0
    action_cost: float = 0.005
    collision_cost: float = 0.02
    #: only the success bonus (the vanilla single-stage baseline, thesis figure 4.14)
    sparse: bool = False


def all_costs(scenario, names: tuple[str, ...]) -> torch.Tensor:
    """(states, envs, robots): every sub-task's cost-to-go in the current world."""
    return torch.stack([scenario.subtask_cost(name) for name in names])


def of_own_state(per_state: torch.Tensor, q: torch.Tensor) -> torch.Tensor:
    """(envs, robots) entry of each robot's own state ``q`` (envs, robots) from a
    (states, envs, robots) stack: :func:`all_costs`'s costs, or the scenario's ``subtask_done``."""
    return torch.gather(per_state, 0, q[None]).squeeze(0)


def terminal_shaping(config: RewardConfig, reward: torch.Tensor, cost_now: torch.Tensor,
                     terminated: torch.Tensor) -> torch.Tensor:
    """``reward`` (envs, robots) of :func:`subtask_reward` with the potential of a terminal state
    set to 0 where ``terminated`` (envs,) (module docstring): the shaping term ``w (c(s) -
    gamma c(s'))`` becomes ``w c(s)``. ``cost_now`` is the ``cost_now`` given to
    :func:`subtask_reward`. Time-outs are not terminations: do not pass them."""
    if config.sparse:
        return reward
    return reward + config.shaping * config.gamma * cost_now * terminated.float()[:, None]


def collisions(pos: torch.Tensor, radius: float) -> torch.Tensor:
    """(envs, robots) number of other robots overlapping each robot (centres < 2 radius)."""
    d = torch.cdist(pos, pos)
    eye = torch.eye(pos.shape[1], dtype=torch.bool, device=pos.device)
    return ((d < 2 * radius) & ~eye).sum(-1).float()


@dataclass(frozen=True)
class StepReward:
    """One step's rewards and the automaton's verdict per environment."""

    reward: torch.Tensor  # (envs, robots)
    forward: torch.Tensor  # (envs,) some robot's automaton moved closer to acceptance
    regress: torch.Tensor  # (envs,) some robot's moved away from it
    changed: torch.Tensor  # (envs,) some robot's state changed
    #: (envs,) some robot's automaton moved forward while the world says its sub-task is not
    #: done (counted in ``regress`` too)
    hollow: torch.Tensor


def subtask_reward(config: RewardConfig, dist: np.ndarray | torch.Tensor, q_prev: torch.Tensor,
                   q_now: torch.Tensor, cost_prev: torch.Tensor, cost_now: torch.Tensor,
                   success: torch.Tensor, actions: torch.Tensor,
                   pos: torch.Tensor, robot_radius: float,
                   backed: torch.Tensor | None = None) -> StepReward:
    """The rule of the module docstring. ``q_*`` (envs, robots) state indices, ``dist`` the
    automaton's :func:`distance_to_accept`, ``success`` (envs,) the world's goal condition with
    every robot in an accepting state; ``backed`` (envs, robots), the scenario's
    ``subtask_done`` of each robot's state before the step (default: all): a forward move the
    world does not back counts as a regress."""
    d = torch.as_tensor(np.asarray(dist), device=q_now.device)
    d_prev, d_now = d[q_prev], d[q_now]
    ahead = d_now < d_prev
    hollow = ahead & ~backed if backed is not None else torch.zeros_like(ahead)
    forward = (ahead & ~hollow).any(-1)
    regress = ((d_now > d_prev) | hollow).any(-1)
    changed = (q_now != q_prev).any(-1)
    hollow_any = hollow.any(-1)
    c = config
    if c.sparse:
        r = c.success_bonus * success.float()[:, None].expand_as(cost_now).clone()
        return StepReward(r, forward, regress, changed, hollow_any)
    r = c.shaping * (cost_prev - c.gamma * cost_now)
    team = c.progress_bonus * forward.float() - c.regress_penalty * regress.float()
    team = team + c.success_bonus * success.float()
    r = r + team[:, None]
    r = r - c.action_cost * (actions[..., :2] ** 2).sum(-1)
    r = r - c.collision_cost * collisions(pos, robot_radius)
    return StepReward(r, forward, regress, changed, hollow_any)
