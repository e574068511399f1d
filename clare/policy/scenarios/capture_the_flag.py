"""The capture-the-flag arena shared by ``flag_return`` and ``flag_defend`` (thesis 4.6.1).

Layout (x, y in [-1, 1], no walls): a base of radius 0.2 at the centre, a flag at a random place
at least 0.55 from the base, and an enemy that wanders by random waypoints (a kinematic,
non-colliding marker; it only matters to the ``spotted_enemy`` event), each of which lies near the
flag with probability ``ENEMY_TO_FLAG``. Robots start around the base.

Rules. A robot picks up the flag by gripping within reach (0.08) of it. Releasing it on the base
(within 0.2 of the centre) puts it down there for good: the flag is home. Releasing it anywhere
else, or losing it (each step with probability ``drop_prob``, default 0.01), resets it to where
it was found.

Events, per robot i, every step (both tasks produce the whole capture-the-flag alphabet):

* ``found_flag``: robot i carries the flag or sees it (centre within ``sense_r`` = 0.25).
* ``spotted_enemy``: the enemy is within ``enemy_r`` = 0.4 of robot i.
* ``on_base``: robot i is on the base (within 0.2 of its centre).
* ``flag_dropped``: the flag robot i carried was lost and reset *this step* (a one-step pulse).

Default team events: ``found_flag``, ``spotted_enemy`` and ``flag_dropped`` are ``any`` over the
connected component; ``on_base`` stays each robot's own (a team-mate on the base does not put
me there).

A task's file subclasses :class:`CaptureTheFlag` and says what success means.
"""

from __future__ import annotations

import torch
from vmas.simulator.core import Sphere

from clare.policy.scenarios.base import EventScenario, Flags, RenderItem, box

FLAG_RGB = (0.9, 0.2, 0.2)
BASE_RGB = (0.5, 0.6, 0.95)
ENEMY_RGB = (0.85, 0.1, 0.1)


class CaptureTheFlag(EventScenario):
    """The arena, its rules and its events; subclasses add success, progress and counters."""

    EVENTS = ("found_flag", "spotted_enemy", "on_base", "flag_dropped")
    TEAM_EVENTS = {"found_flag": "any", "spotted_enemy": "any", "flag_dropped": "any",
                   "on_base": "self"}
    SEMIDIMS = (1.0, 1.0)
    HORIZON = 400
    DROP_PROB = 0.01
    ENEMY_SPEED = 0.02
    ENEMY_TO_FLAG = 0.3  # chance that the enemy's next waypoint is near the flag

    def _task_kwargs(self, kwargs: dict) -> None:
        """Pop the task's own options from ``kwargs`` (none by default)."""

    def make_world(self, batch_dim: int, device: torch.device, **kwargs):
        world = self._base_world(batch_dim, device, kwargs)
        self.reach = float(kwargs.pop("reach", 0.08))
        self.sense_r = float(kwargs.pop("sense_r", 0.25))
        self.enemy_r = float(kwargs.pop("enemy_r", 0.4))
        self.base_r = float(kwargs.pop("base_r", 0.2))
        self._task_kwargs(kwargs)
        self._check_kwargs(self.NAME, kwargs)
        self.base_mark = self._landmark(world, "base", Sphere(self.base_r), BASE_RGB)
        self.flag_mark = self._landmark(world, "flag", box(0.06, 0.06), FLAG_RGB)
        self.enemy_mark = self._landmark(world, "enemy", Sphere(0.05), ENEMY_RGB)
        self.flags = Flags(world, 1)
        b = batch_dim
        self.base_pos = torch.zeros(b, 2, device=device)
        self.enemy_pos = torch.zeros(b, 2, device=device)
        self.enemy_goal = torch.zeros(b, 2, device=device)
        self._events = torch.zeros(b, self.n_robots, len(self.EVENTS), dtype=torch.bool,
                                   device=device)
        return world

    def _far_points(self, r_min: float) -> torch.Tensor:
        b = self.world.batch_dim
        pts = self._uniform((b, 2), -0.85, 0.85)
        for _ in range(64):
            bad = torch.linalg.vector_norm(pts, dim=-1) < r_min
            if not bad.any():
                break
            pts = torch.where(bad[:, None], self._uniform((b, 2), -0.85, 0.85), pts)
        return pts

    def reset_world_at(self, env_index: int | None = None):
        mask = self._env_mask(env_index)
        self.base_pos = torch.where(mask[:, None], 0.0, self.base_pos)
        self.flags.reset(mask, self._far_points(0.55)[:, None])
        self.enemy_pos = torch.where(mask[:, None], self._far_points(0.6), self.enemy_pos)
        self.enemy_goal = torch.where(mask[:, None], self._enemy_waypoint(), self.enemy_goal)
        robots = self._spawn_points(self.n_robots, (-0.3, 0.3), (-0.3, 0.3), 0.15)
        self._place_robots(robots, env_index)
        self._sync()
        self._compute_events()

    def _enemy_waypoint(self) -> torch.Tensor:
        b = self.world.batch_dim
        near_flag = self.flags.origin[:, 0] + self._uniform((b, 2), -0.3, 0.3)
        anywhere = self._uniform((b, 2), -0.9, 0.9)
        pick = torch.rand(b, device=self.world.device) < self.ENEMY_TO_FLAG
        return torch.where(pick[:, None], near_flag, anywhere).clamp(-0.9, 0.9)

    def post_step(self):
        self.flags.update(self.robot_pos(), self.grip(), self.reach, self.base_pos,
                          self.base_r, torch.ones_like(self.flags.placed), self.drop_prob)
        step = self.enemy_goal - self.enemy_pos
        dist = torch.linalg.vector_norm(step, dim=-1, keepdim=True)
        self.enemy_pos = self.enemy_pos + step * torch.clamp(
            self.ENEMY_SPEED / dist.clamp(min=1e-9), max=1.0)
        arrived = dist[:, 0] <= self.ENEMY_SPEED
        self.enemy_goal = torch.where(arrived[:, None], self._enemy_waypoint(), self.enemy_goal)
        self._sync()
        self._compute_events()

    def _sync(self) -> None:
        self.flags.sync([self.flag_mark])
        self.base_mark.set_pos(self.base_pos, batch_index=None)
        self.enemy_mark.set_pos(self.enemy_pos, batch_index=None)

    def _compute_events(self) -> None:
        pos = self.robot_pos()
        d_flag = torch.linalg.vector_norm(pos - self.flags.pos[:, 0, None], dim=-1)
        found = (d_flag <= self.sense_r) | self.flags.carrying(self.n_robots)[..., 0]
        enemy = torch.linalg.vector_norm(pos - self.enemy_pos[:, None], dim=-1) <= self.enemy_r
        on_base = self.on_base()
        dropped = self.flags.lost_by(self.n_robots)[..., 0]
        self._events = torch.stack([found, enemy, on_base, dropped], dim=-1)

    def on_base(self) -> torch.Tensor:
        d = torch.linalg.vector_norm(self.robot_pos() - self.base_pos[:, None], dim=-1)
        return d <= self.base_r

    def observation(self, agent):
        """15-d: own position and velocity (2+2), flag carried (1), flag, base and enemy
        relative (2+2+2), own events (4)."""
        p = agent.state.pos
        i = self.robots.index(agent)
        return torch.cat([p, agent.state.vel, self.flags.carrying(self.n_robots)[:, i].float(),
                          self.flags.pos[:, 0] - p, self.base_pos - p, self.enemy_pos - p,
                          self._events[:, i].float()], dim=-1)

    # -- sub-tasks (thesis 4.3) ------------------------------------------------------------

    def _flag_near(self, mask: torch.Tensor, carry_p: float, seen_p: float = 0.0) -> None:
        """A robot by the flag (carrying it with probability ``carry_p``), the team around it;
        with probability ``seen_p`` instead (never carrying) a robot that has only just seen
        the flag (:meth:`~clare.policy.scenarios.base.EventScenario._team_at_flag`), as the
        whole task enters the flag's sub-task (``found_flag`` fires at ``sense_r``)."""
        b, dev = self.world.batch_dim, self.world.device
        pos, j, seen = self._team_at_flag(self.flags.origin[:, 0], self.sense_r, seen_p,
                                          (-0.95, -0.95), (0.95, 0.95))
        self._move_robots(pos, mask)
        carry = mask & ~seen & (torch.rand(b, device=dev) < carry_p)
        self.flags.carrier[:, 0] = torch.where(carry, j, self.flags.carrier[:, 0])
        self.flags._follow(self.robot_pos())

    def _ring_cost(self, radius: float) -> torch.Tensor:
        """Distance of each robot to its slot on a ring of ``radius`` around the flag."""
        import math

        n = self.n_robots
        ang = torch.arange(n, device=self.world.device) * (2 * math.pi / n)
        ring = torch.stack([torch.cos(ang), torch.sin(ang)], -1) * radius
        slots = self.flags.pos[:, 0, None] + ring[None]
        return torch.linalg.vector_norm(self.robot_pos() - slots, dim=-1)

    def render_items(self, env: int) -> list[RenderItem]:
        items = [RenderItem("circle", *self.base_pos[env].tolist(), self.base_r, BASE_RGB,
                            "base")]
        items.append(RenderItem("box", *self.flags.pos[env, 0].tolist(), (0.07, 0.07),
                                FLAG_RGB, "flag"))
        items.append(RenderItem("circle", *self.enemy_pos[env].tolist(), 0.05, ENEMY_RGB,
                                "enemy"))
        return items
