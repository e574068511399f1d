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

    #: ``idle_at_base``: cost of the flag not being home yet (the release on the base is a step
    #: still to do: paid when the carrier lets go there, charged if it lets go elsewhere)
    RELEASE_COST = 0.25
    #: ``idle_at_base``: a robot this close to the base's centre is on it (cost 0): the base is
    #: a disc (``on_base`` within ``base_r``), not a point all robots should crowd into
    BASE_SLACK = 0.1

    def subtask_cost(self, state: str) -> torch.Tensor:
        """``explore``: distance to the flag; ``navigate_home``: the flag's distance to base
        plus half the robot's distance to the flag; ``idle_at_base``: the robot's distance to
        the base's inner disc (radius ``BASE_SLACK``) plus, while the flag is not home, the
        flag's distance to base and ``RELEASE_COST``."""
        pos = self.robot_pos()
        flag = self.flags.pos[:, 0]
        to_base = torch.linalg.vector_norm(pos - self.base_pos[:, None], dim=-1)
        home = torch.linalg.vector_norm(flag - self.base_pos, dim=-1)
        if state == "explore":
            return torch.linalg.vector_norm(pos - flag[:, None], dim=-1)
        if state == "navigate_home":
            return home[:, None] + 0.5 * torch.linalg.vector_norm(pos - flag[:, None], dim=-1)
        if state == "idle_at_base":
            away = (~self.flags.placed[:, 0]).float() * (home + self.RELEASE_COST)
            return (to_base - self.BASE_SLACK).clamp(min=0.0) + away[:, None]
        return super().subtask_cost(state)

    def subtask_done(self, state: str) -> torch.Tensor:
        """``navigate_home`` is done by the robot that brings the flag onto the base, or by any
        robot once the flag is home; stepping onto the base without it is not."""
        if state == "navigate_home":
            carrying = self.flags.carrying(self.n_robots)[..., 0]
            return carrying | self.flags.placed[:, 0, None]
        return super().subtask_done(state)

    def prepare_subtask(self, state: str, mask: torch.Tensor) -> None:
        """``navigate_home``: a robot by the flag (carrying it in half of the other
        environments), the team around it, or, in a third of them, a robot that has just seen
        the flag from up to ``sense_r`` away (the whole task's entry into this sub-task: the
        flag must still be fetched); ``idle_at_base``: the world when a robot has just stepped
        onto the base: the team on the base's rim, and in half the environments one robot just
        inside it still carrying the flag (it must let go there), in the other half the flag
        home."""
        if state == "navigate_home":
            self._flag_near(mask, 0.5, seen_p=1 / 3)
        elif state == "idle_at_base":
            b = self.world.batch_dim
            dev = self.world.device
            pos = self._cluster(self.base_pos, 0.3, (-0.95, -0.95), (0.95, 0.95))
            carry = mask & (torch.rand(b, device=dev) < 0.5)
            j = torch.randint(0, self.n_robots, (b,), device=dev)
            rows = torch.arange(b, device=dev)
            inside = self.base_pos + (pos[rows, j] - self.base_pos) * (0.15 / 0.3)
            pos[rows, j] = torch.where(carry[:, None], inside, pos[rows, j])
            self._move_robots(pos, mask)
            home = mask & ~carry
            self.flags.placed[:, 0] = self.flags.placed[:, 0] | home
            self.flags.pos[:, 0] = torch.where(home[:, None], self.base_pos, self.flags.pos[:, 0])
            self.flags.carrier[:, 0] = torch.where(carry, j, self.flags.carrier[:, 0])
            self.flags._follow(self.robot_pos())
        self._sync()
        self._compute_events()

    def counters(self) -> dict[str, torch.Tensor]:
        return {"flag_drops": self.flags.dropped.sum(dim=1)}
