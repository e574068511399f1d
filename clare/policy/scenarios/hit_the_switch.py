"""Hit the switch (thesis 4.4, figure 4.4, 4.6.2): press the switch in room A, go to room B.

Layout (x in [-1.5, 1.5], y in [-1, 1]): a wall at x = 0 with a gate of half-width 0.2 at
y = 0. Room A (left) holds the robots and a switch at a random place; room B (right) holds one
randomised goal per robot. The gate opens the first time any robot presses the switch and then
stays open for the rest of the episode.

Events, per robot i, every step:

* ``switch_pressed``: robot i is on the switch (centre within ``press_r`` = 0.1 of it) now.

Default team events: ``switch_pressed`` is ``any`` over the robot's connected component
(thesis 4.4.1, e_team = OR_i e_i,switch), which is what lets a group that sees one of its
members press the switch head for the goals at once (thesis figure 4.13).

Counter ``redundant_presses``: robots that step onto the switch (a rising edge of their own
``switch_pressed``) after the gate has already been opened in that episode.
"""

from __future__ import annotations

import torch
from vmas.simulator.core import Sphere

from clare.policy.scenarios.base import RenderItem
from clare.policy.scenarios.two_rooms import TwoRooms

SWITCH_RGB = (0.95, 0.8, 0.1)


class Scenario(TwoRooms):
    NAME = "hit_the_switch"
    EVENTS = ("switch_pressed",)
    TEAM_EVENTS = {"switch_pressed": "any"}
    HORIZON = 300
    COMM_RADIUS = 0.5

    def make_world(self, batch_dim: int, device: torch.device, **kwargs):
        world = self._base_world(batch_dim, device, kwargs)
        self.press_r = float(kwargs.pop("press_r", 0.1))
        self.goal_r = float(kwargs.pop("goal_r", 0.08))
        self._check_kwargs(self.NAME, kwargs)
        self.switch_mark = self._landmark(world, "switch", Sphere(self.press_r), SWITCH_RGB)
        self._build_rooms(world, device)
        b = batch_dim
        self.switch_pos = torch.zeros(b, 2, device=device)
        self.pressed = torch.zeros(b, self.n_robots, dtype=torch.bool, device=device)
        self.rising = torch.zeros(b, self.n_robots, dtype=torch.bool, device=device)
        self.was_open = torch.zeros(b, dtype=torch.bool, device=device)
        self._events = torch.zeros(b, self.n_robots, 1, dtype=torch.bool, device=device)
        return world

    def reset_world_at(self, env_index: int | None = None):
        w = self.world
        mask = self._env_mask(env_index)
        b = w.batch_dim
        self._reset_walls(mask, env_index)
        switch = torch.stack(
            [self._uniform((b,), -1.3, -0.5), self._uniform((b,), -0.8, 0.8)], dim=-1
        )
        self.switch_pos = torch.where(mask[:, None], switch, self.switch_pos)
        self._reset_goals(mask)
        robots = self._spawn_points(self.n_robots, (-1.35, -0.25), (-0.85, 0.85), 0.15,
                                    avoid=self.switch_pos[:, None])
        # keep spawns off the switch itself (at least 0.3 away)
        d = torch.linalg.vector_norm(robots - self.switch_pos[:, None], dim=-1)
        away = (robots - self.switch_pos[:, None]) / d.clamp(min=1e-6)[..., None]
        robots = torch.where((d < 0.3)[..., None], self.switch_pos[:, None] + 0.3 * away, robots)
        lim = torch.tensor([self.SEMIDIMS[0] - 0.1, self.SEMIDIMS[1] - 0.1], device=w.device)
        robots = torch.maximum(torch.minimum(robots, lim), -lim)
        robots[..., 0] = robots[..., 0].clamp(max=-0.15)
        self._place_robots(robots, env_index)
        self.pressed = torch.where(mask[:, None], False, self.pressed)
        self.rising = torch.where(mask[:, None], False, self.rising)
        self.was_open = torch.where(mask, False, self.was_open)
        self._sync()
        self._compute_events()

    def post_step(self):
        self.was_open = self.gate.open.clone()
        self._compute_events()
        self.gate.set_open(self.world, self.gate.open | self.pressed.any(dim=1))
        self._sync()

    def _sync(self) -> None:
        self.switch_mark.set_pos(self.switch_pos, batch_index=None)
        self._sync_goals()

    def _compute_events(self) -> None:
        d = torch.linalg.vector_norm(self.robot_pos() - self.switch_pos[:, None], dim=-1)
        now = d <= self.press_r
        self.rising = now & ~self.pressed
        self.pressed = now
        self._events = now[..., None]

    def progress(self) -> dict[str, torch.Tensor]:
        return {"switch_pressed": self.gate.open, "team_at_goals": self.success()}

    def counters(self) -> dict[str, torch.Tensor]:
        return {
            "presses": self.rising.sum(dim=1),
            "redundant_presses": (self.rising & self.was_open[:, None]).sum(dim=1),
        }

    def observation(self, agent):
        """12-d: own position and velocity (2+2), switch and own goal relative (2+2), gate open
        (1), own event (1), doorway relative (2)."""
        i = self.robots.index(agent)
        p = agent.state.pos
        return torch.cat([p, agent.state.vel, self.switch_pos - p, self.goal_pos[:, i] - p,
                          self.gate.open[:, None].float(), self._events[:, i].float(),
                          self.door_pos() - p], dim=-1)

    # -- sub-tasks (thesis 4.3) ------------------------------------------------------------

    def subtask_names(self) -> tuple[str, ...]:
        return ("find_switch", "goal")

    def subtask_cost(self, state: str) -> torch.Tensor:
        """``find_switch``: distance to the switch; ``goal``: path to the robot's own goal."""
        pos = self.robot_pos()
        if state == "find_switch":
            return torch.linalg.vector_norm(pos - self.switch_pos[:, None], dim=-1)
        if state == "goal":
            return self.route_length(pos, self.goal_pos)
        return super().subtask_cost(state)

    def prepare_subtask(self, state: str, mask: torch.Tensor) -> None:
        """``goal``: the switch pressed (gate open), the team around it."""
        if state == "goal":
            self.gate.set_open(self.world, self.gate.open | mask)
            self.was_open = self.was_open | mask
            pos = self._cluster(self.switch_pos, 0.15, (-1.4, -0.9), (-0.1, 0.9))
            self._move_robots(pos, mask)
            self._sync()
            self._compute_events()

    def render_items(self, env: int) -> list[RenderItem]:
        items = self._wall_items(env)
        items.append(RenderItem("circle", *self.switch_pos[env].tolist(), self.press_r,
                                SWITCH_RGB, "switch"))
        return items + self._goal_items(env)
