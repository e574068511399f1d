"""Capture the flag, task 1: find the flag and bring it home (thesis 4.6.1, figures 4.5, 4.8).

The arena, rules and events are :mod:`clare.policy.scenarios.capture_the_flag`'s.

World success: the flag is home and every robot is on the base.
"""

from __future__ import annotations

import torch

from clare.policy.scenarios.capture_the_flag import CaptureTheFlag


class Scenario(CaptureTheFlag):
    NAME = "flag_return"
    ENEMY_TO_FLAG = 0.3

    def success(self) -> torch.Tensor:
        return self.flags.placed[:, 0] & self.on_base().all(dim=1)

    def progress(self) -> dict[str, torch.Tensor]:
        return {
            "flag_found": self._events[..., 0].any(dim=1),
            "flag_home": self.flags.placed[:, 0],
            "team_home": self.on_base().all(dim=1),
        }

    def subtask_names(self) -> tuple[str, ...]:
        return ("explore", "navigate_home", "idle_at_base")

    def subtask_cost(self, state: str) -> torch.Tensor:
        """``explore``: distance to the flag; ``navigate_home``: the flag's distance to base
        plus half the robot's distance to the flag; ``idle_at_base``: distance to base."""
        pos = self.robot_pos()
        flag = self.flags.pos[:, 0]
        to_base = torch.linalg.vector_norm(pos - self.base_pos[:, None], dim=-1)
        if state == "explore":
            return torch.linalg.vector_norm(pos - flag[:, None], dim=-1)
        if state == "navigate_home":
            home = torch.linalg.vector_norm(flag - self.base_pos, dim=-1)
            return home[:, None] + 0.5 * torch.linalg.vector_norm(pos - flag[:, None], dim=-1)
        if state == "idle_at_base":
            return to_base
        return super().subtask_cost(state)

    def prepare_subtask(self, state: str, mask: torch.Tensor) -> None:
        """``navigate_home``: a robot by the flag (carrying it in half the environments), the
        team around it; ``idle_at_base``: the flag home, the team on the base's rim."""
        if state == "navigate_home":
            self._flag_near(mask, 0.5)
        elif state == "idle_at_base":
            self.flags.placed[:, 0] = self.flags.placed[:, 0] | mask
            self.flags.pos[:, 0] = torch.where(mask[:, None], self.base_pos, self.flags.pos[:, 0])
            self._move_robots(self._cluster(self.base_pos, 0.3, (-0.95, -0.95), (0.95, 0.95)),
                              mask)
        self._sync()
        self._compute_events()

    def counters(self) -> dict[str, torch.Tensor]:
        return {"flag_drops": self.flags.dropped.sum(dim=1)}
