"""Capture the flag, task 2: find the flag and defend it (thesis 4.6.1, figures 4.6, 4.9).

The same open arena as ``flag_return`` (x, y in [-1, 1], base of radius 0.2 at the centre, a
flag at a random place at least 0.55 from the base), but the enemy is drawn to the flag: each of
its random waypoints lies near the flag with probability 0.7. Defending never "ends", so this is
a continuing scenario: success is judged at the horizon.

Rules. The flag can be carried and dropped exactly as in ``flag_return`` (so the whole
capture-the-flag alphabet is produced); the defending skills simply never pick it up.

Events and default team events: those of :mod:`clare.policy.scenarios.capture_the_flag`.

Formations (read by the skills): wide ring radius ``wide_r`` = 0.45, tight ring ``tight_r`` =
0.2. World success at the horizon: every robot within ``wide_r`` + 0.1 of the flag (guarded).
Counters: ``threat_steps`` (the enemy within ``enemy_r`` of the flag) and ``tight_steps`` (of
those, steps with every robot within ``tight_r`` + 0.1 of the flag).
"""

from __future__ import annotations

import torch

from clare.policy.scenarios.capture_the_flag import CaptureTheFlag


class Scenario(CaptureTheFlag):
    NAME = "flag_defend"
    CONTINUING = True
    ENEMY_TO_FLAG = 0.7

    def _task_kwargs(self, kwargs: dict) -> None:
        self.wide_r = float(kwargs.pop("wide_r", 0.45))
        self.tight_r = float(kwargs.pop("tight_r", 0.2))

    def _flag_dist(self) -> torch.Tensor:
        return torch.linalg.vector_norm(self.robot_pos() - self.flags.pos[:, 0, None], dim=-1)

    def threatened(self) -> torch.Tensor:
        d = torch.linalg.vector_norm(self.enemy_pos - self.flags.pos[:, 0], dim=-1)
        return d <= self.enemy_r

    def success(self) -> torch.Tensor:
        return (self._flag_dist() <= self.wide_r + 0.1).all(dim=1)

    def progress(self) -> dict[str, torch.Tensor]:
        return {"flag_found": self._events[..., 0].any(dim=1), "guarded": self.success()}

    def counters(self) -> dict[str, torch.Tensor]:
        threat = self.threatened()
        tight = (self._flag_dist() <= self.tight_r + 0.1).all(dim=1)
        return {"threat_steps": threat.long(), "tight_steps": (threat & tight).long()}

    def subtask_names(self) -> tuple[str, ...]:
        return ("explore", "defend_wide", "defend_tight")

    def subtask_cost(self, state: str) -> torch.Tensor:
        """``explore``: distance to the flag; ``defend_wide``/``defend_tight``: distance to
        the robot's slot on the ring of ``wide_r``/``tight_r`` around the flag."""
        if state == "explore":
            return self._flag_dist()
        if state == "defend_wide":
            return self._ring_cost(self.wide_r)
        if state == "defend_tight":
            return self._ring_cost(self.tight_r)
        return super().subtask_cost(state)

    def prepare_subtask(self, state: str, mask: torch.Tensor) -> None:
        """Both defend states: the team by the flag (nobody carries it); ``defend_tight``: the
        enemy close to it too."""
        if state in ("defend_wide", "defend_tight"):
            self._flag_near(mask, 0.0)
            if state == "defend_tight":  # entered on spotted_enemy: the enemy by the flag
                near = self.flags.origin[:, 0] + self._uniform(self.enemy_pos.shape, -0.2, 0.2)
                self.enemy_pos = torch.where(mask[:, None], near.clamp(-0.9, 0.9),
                                             self.enemy_pos)
            self._sync()
            self._compute_events()

    def done(self) -> torch.Tensor:
        return torch.zeros(self.world.batch_dim, dtype=torch.bool, device=self.world.device)
