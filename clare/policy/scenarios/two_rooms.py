"""The two-room layout shared by ``hit_the_switch`` and ``four_flags`` (thesis figures 4.2, 4.4).

x in [-1.5, 1.5], y in [-1, 1]: a wall at x = 0 with a gate of half-width ``GATE_HALF`` = 0.2 at
y = 0 (colliding landmarks; the gate is moved away per environment when it opens, see
:class:`~clare.policy.scenarios.base.Gate`). Room A (left) is where the robots start; room B
(right) holds one randomised goal per robot. What opens the gate is the scenario's business.
"""

from __future__ import annotations

import torch
from vmas.simulator.core import Sphere

from clare.policy.scenarios.base import EventScenario, Gate, RenderItem, box

WALL_RGB = (0.3, 0.3, 0.3)
GATE_RGB = (0.55, 0.35, 0.2)
GOAL_RGB = (0.4, 0.8, 0.4)


class TwoRooms(EventScenario):
    """Walls, gate and goals; subclasses add the switch, flags, events and rules."""

    SEMIDIMS = (1.5, 1.0)
    GATE_HALF = 0.2
    WALL_T = 0.06

    def _build_rooms(self, world, device: torch.device) -> None:
        """Landmarks for the goals (radius ``self.goal_r``), the two wall segments and the gate."""
        self.goal_marks = [
            self._landmark(world, f"goal_{i}", Sphere(self.goal_r), GOAL_RGB)
            for i in range(self.n_robots)
        ]
        seg = self.SEMIDIMS[1] - self.GATE_HALF
        self.walls = [
            self._landmark(world, "wall_top", box(self.WALL_T, seg), WALL_RGB, collide=True),
            self._landmark(world, "wall_bottom", box(self.WALL_T, seg), WALL_RGB, collide=True),
        ]
        self.wall_y = (self.GATE_HALF + seg / 2, -(self.GATE_HALF + seg / 2))
        gate = self._landmark(world, "gate", box(self.WALL_T, 2 * self.GATE_HALF), WALL_RGB,
                              collide=True)
        self.gate = Gate(gate, (0.0, 0.0))
        self.goal_pos = torch.zeros(world.batch_dim, self.n_robots, 2, device=device)

    def _reset_walls(self, mask: torch.Tensor, env_index: int | None) -> None:
        """Put the walls in place and close the gate in the masked environments."""
        w = self.world
        for mark, y in zip(self.walls, self.wall_y, strict=True):
            mark.set_pos(torch.tensor([0.0, y], device=w.device), batch_index=env_index)
        self.gate.reset(w, mask)

    def _reset_goals(self, mask: torch.Tensor) -> None:
        """Draw new goals in room B for the masked environments."""
        goals = self._spawn_points(self.n_robots, (0.35, 1.3), (-0.8, 0.8), 0.22)
        self.goal_pos = torch.where(mask[:, None, None], goals, self.goal_pos)

    def _sync_goals(self) -> None:
        for i, mark in enumerate(self.goal_marks):
            mark.set_pos(self.goal_pos[:, i], batch_index=None)

    def at_goals(self) -> torch.Tensor:
        """[B, N]: robot i is on its own goal."""
        d = torch.linalg.vector_norm(self.robot_pos() - self.goal_pos, dim=-1)
        return d <= self.goal_r

    def success(self) -> torch.Tensor:
        return self.at_goals().all(dim=1)

    def door_pos(self) -> torch.Tensor:
        """(envs, 2) the doorway's centre."""
        return torch.zeros(self.world.batch_dim, 2, device=self.world.device)

    def route_length(self, pos: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        """Path length from ``pos`` to ``target`` (..., 2), through the doorway when they lie
        in different rooms (a straight line through the wall would shape towards the wall)."""
        straight = torch.linalg.vector_norm(target - pos, dim=-1)
        door = torch.zeros_like(pos)
        via = (torch.linalg.vector_norm(door - pos, dim=-1)
               + torch.linalg.vector_norm(target - door, dim=-1))
        cross = (pos[..., 0] * target[..., 0]) < 0
        return torch.where(cross, via, straight)

    def _wall_items(self, env: int) -> list[RenderItem]:
        items = [RenderItem("box", 0.0, y, (self.WALL_T, self.SEMIDIMS[1] - self.GATE_HALF),
                            WALL_RGB) for y in self.wall_y]
        if not bool(self.gate.open[env]):
            items.append(RenderItem("box", 0.0, 0.0, (self.WALL_T, 2 * self.GATE_HALF),
                                    GATE_RGB))
        return items

    def _goal_items(self, env: int) -> list[RenderItem]:
        return [RenderItem("circle", *self.goal_pos[env, i].tolist(), self.goal_r, GOAL_RGB,
                           f"g{i}", filled=False) for i in range(self.n_robots)]
