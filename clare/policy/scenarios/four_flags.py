"""Four flags (thesis 4.1.2, 4.7, figure 4.2): the instructed flag on the switch opens the gate.

Layout (x in [-1.5, 1.5], y in [-1, 1]): a wall at x = 0 with a gate of half-width 0.2 at y = 0;
room A on the left holds four flags (red, green, blue, purple) in its four corners, colours
shuffled per environment, and a yellow switch near the room's centre; room B on the right holds
one randomised goal per robot. Robots start in room A.

Rules. A robot picks up a flag by gripping within reach (0.08) of it and carries it. Releasing
the *key* flag (the task's flag, see :meth:`Scenario.configure_task`) within the switch's zone
(radius 0.12) places it there for good and opens the gate. Releasing any flag elsewhere, a wrong
flag on the switch, or losing it (each step with probability ``drop_prob``) resets the flag to
its corner.

Events, per robot i, every step:

* ``found_<colour>``: robot i carries that flag or sees it (centre within ``sense_r`` = 0.25).
  So it stays true while a robot carries the flag (or stands by it, on the switch included) and
  becomes false for the carrier when the flag is dropped and reset to its far corner: exactly
  what the task's ``switch -> <colour>`` edge on ``not_has(found_<colour>)`` needs.
* ``found_switch``: robot i is within ``sense_r_switch`` (0.3) of the switch *and* the switch is
  active (the key flag lies on it). This is "at the switch with the right flag": the carrier
  gets it the step it puts the flag down, escorts standing by get it too. (A switch without the
  flag on it is not "found": otherwise a robot that merely passed the switch would head for a
  goal behind a closed gate.)

Default team events (thesis 4.4.1): every event ``any`` over the robot's connected component.
"""

from __future__ import annotations

import torch
from vmas.simulator.core import Sphere

from clare.errors import SimulationError
from clare.policy.scenarios.base import Flags, RenderItem, box
from clare.policy.scenarios.two_rooms import TwoRooms

COLOURS = ("red", "green", "blue", "purple")
RGB = {
    "red": (0.9, 0.2, 0.2),
    "green": (0.2, 0.7, 0.3),
    "blue": (0.2, 0.35, 0.9),
    "purple": (0.6, 0.3, 0.8),
}
SWITCH_RGB = (0.95, 0.8, 0.1)
CORNERS = ((-1.3, 0.8), (-1.3, -0.8), (-0.2, 0.8), (-0.2, -0.8))
#: room A's box for robots placed by ``prepare_subtask`` (low corner, high corner)
ROOM_A = ((-1.4, -0.9), (-0.1, 0.9))


class Scenario(TwoRooms):
    NAME = "four_flags"
    EVENTS = tuple(f"found_{c}" for c in COLOURS) + ("found_switch",)
    TEAM_EVENTS = {e: "any" for e in EVENTS}
    DROP_PROB = 0.01
    HORIZON = 400
    #: ``switch`` sub-task: cost of the key flag not being held yet (see ``subtask_cost``)
    PICKUP_COST = 0.25
    #: share of the ``switch`` training starts later in the carry (``prepare_subtask``)
    CARRY_START_P = 0.5
    #: share of the other ``switch`` starts where a robot has only just sensed the key flag
    SEEN_P = 1 / 3

    def make_world(self, batch_dim: int, device: torch.device, **kwargs):
        world = self._base_world(batch_dim, device, kwargs)
        key = kwargs.pop("key_flag", "red")
        self.reach = float(kwargs.pop("reach", 0.08))
        self.sense_r = float(kwargs.pop("sense_r", 0.25))
        self.sense_r_switch = float(kwargs.pop("sense_r_switch", 0.3))
        self.switch_r = float(kwargs.pop("switch_r", 0.12))
        self.goal_r = float(kwargs.pop("goal_r", 0.08))
        self.carry_start_p = float(kwargs.pop("carry_start_p", self.CARRY_START_P))
        if not 0.0 <= self.carry_start_p <= 1.0:
            raise SimulationError(f"four_flags: carry_start_p must be in [0, 1], got "
                                  f"{self.carry_start_p}")
        self._check_kwargs(self.NAME, kwargs)
        self.set_key(key)
        self.flag_marks = [
            self._landmark(world, f"flag_{c}", box(0.06, 0.06), RGB[c]) for c in COLOURS
        ]
        self.switch_mark = self._landmark(world, "switch", Sphere(self.switch_r), SWITCH_RGB)
        self._build_rooms(world, device)
        self.flags = Flags(world, len(COLOURS))
        b = batch_dim
        self.switch_pos = torch.zeros(b, 2, device=device)
        self._events = torch.zeros(b, self.n_robots, len(self.EVENTS), dtype=torch.bool,
                                   device=device)
        return world

    def set_key(self, key: str) -> None:
        if key not in COLOURS:
            raise SimulationError(f"four_flags: key_flag must be one of {COLOURS}, got {key!r}")
        self.key = COLOURS.index(key)

    def configure_task(self, automaton) -> None:
        """The key flag is the one whose ``found_<colour>`` the task's initial state reads."""
        from clare.automata.guards import events_read

        read = set()
        for edge in automaton.edges[automaton.initial]:
            read |= events_read(edge.guard)
        colours = [c for c in COLOURS if f"found_{c}" in read]
        if len(colours) != 1:
            raise SimulationError(
                f"four_flags: cannot tell which flag task {automaton.name!r} asks for: its "
                f"initial state reads {sorted(read)}",
                hint="the initial state should wait for exactly one found_<colour> event",
            )
        self.set_key(colours[0])

    def reset_world_at(self, env_index: int | None = None):
        w = self.world
        mask = self._env_mask(env_index)
        b = w.batch_dim
        self._reset_walls(mask, env_index)
        corners = torch.tensor(CORNERS, device=w.device)
        perm = torch.argsort(torch.rand(b, len(COLOURS), device=w.device), dim=1)
        origin = corners[perm] + self._uniform((b, len(COLOURS), 2), -0.05, 0.05)
        self.flags.reset(mask, origin)
        switch = torch.stack(
            [self._uniform((b,), -0.9, -0.6), self._uniform((b,), -0.25, 0.25)], dim=-1
        )
        self.switch_pos = torch.where(mask[:, None], switch, self.switch_pos)
        self._reset_goals(mask)
        robots = self._spawn_points(
            self.n_robots, (-1.15, -0.35), (-0.55, 0.55), 0.15, avoid=self.switch_pos[:, None]
        )
        self._place_robots(robots, env_index)
        self._sync()
        self._compute_events()

    # -- per step ------------------------------------------------------------------------

    def post_step(self):
        key_onehot = torch.zeros(len(COLOURS), dtype=torch.bool, device=self.world.device)
        key_onehot[self.key] = True
        placeable = key_onehot[None].expand(self.world.batch_dim, -1)
        self.flags.update(self.robot_pos(), self.grip(), self.reach, self.switch_pos,
                          self.switch_r, placeable, self.drop_prob)
        self.gate.set_open(self.world, self.flags.placed[:, self.key])
        self._sync()
        self._compute_events()

    def _sync(self) -> None:
        self.flags.sync(self.flag_marks)
        self.switch_mark.set_pos(self.switch_pos, batch_index=None)
        self._sync_goals()

    def _compute_events(self) -> None:
        pos = self.robot_pos()
        d_flag = torch.linalg.vector_norm(pos[:, :, None] - self.flags.pos[:, None], dim=-1)
        found = (d_flag <= self.sense_r) | self.flags.carrying(self.n_robots)
        d_switch = torch.linalg.vector_norm(pos - self.switch_pos[:, None], dim=-1)
        active = self.flags.placed[:, self.key]
        at_switch = (d_switch <= self.sense_r_switch) & active[:, None]
        self._events = torch.cat([found, at_switch[..., None]], dim=-1)

    # -- goal and metrics ----------------------------------------------------------------

    def progress(self) -> dict[str, torch.Tensor]:
        key_held = (self.flags.carrier[:, self.key] >= 0) | self.flags.placed[:, self.key]
        return {
            "correct_flag_found": key_held,
            "flag_on_switch": self.flags.placed[:, self.key],
            "team_at_goals": self.success(),
        }

    def counters(self) -> dict[str, torch.Tensor]:
        return {"flag_drops": self.flags.dropped.sum(dim=1)}

    def observation(self, agent):
        """28-d: own position and velocity (2+2), flags carried (4), flags relative by colour
        (8), switch and own goal relative (2+2), gate open (1), own events (5), doorway
        relative (2)."""
        i = self.robots.index(agent)
        p = agent.state.pos
        held = self.flags.carrying(self.n_robots)[:, i].float()
        rel_flags = (self.flags.pos - p[:, None]).flatten(1)
        return torch.cat([
            p, agent.state.vel, held, rel_flags, self.switch_pos - p, self.goal_pos[:, i] - p,
            self.gate.open[:, None].float(), self._events[:, i].float(), self.door_pos() - p,
        ], dim=-1)

    # -- sub-tasks (thesis 4.3): what each state's skill moves to ------------------------

    def subtask_names(self) -> tuple[str, ...]:
        return (*COLOURS, "switch", "goal")

    def subtask_cost(self, state: str) -> torch.Tensor:
        """Cost-to-go per robot: ``<colour>`` the distance to that flag; ``switch`` the key
        flag's path to the switch plus half the robot's distance to the flag (the carrier's is
        0, escorts stay close) plus ``PICKUP_COST`` while nobody holds the flag (picking it up
        is a step still to do: paid on pick-up, charged on a drop); ``goal`` the path to the
        robot's own goal."""
        pos = self.robot_pos()
        if state in COLOURS:
            flag = self.flags.pos[:, COLOURS.index(state), None]
            return torch.linalg.vector_norm(pos - flag, dim=-1)
        if state == "switch":
            flag = self.flags.pos[:, self.key]
            carry = self.route_length(flag, self.switch_pos)
            held = (self.flags.carrier[:, self.key] >= 0) | self.flags.placed[:, self.key]
            return (carry[:, None] + 0.5 * torch.linalg.vector_norm(pos - flag[:, None], dim=-1)
                    + self.PICKUP_COST * (~held).float()[:, None])
        if state == "goal":
            return self.route_length(pos, self.goal_pos)
        return super().subtask_cost(state)

    def prepare_subtask(self, state: str, mask: torch.Tensor) -> None:
        """``switch``: a robot by the key flag (carrying it in half the environments), the team
        around it, or, in a third of them, a robot that has only just sensed the flag from up
        to ``sense_r`` away, as the whole task enters this sub-task (it used to stand within
        reach, so a trained policy had never approached a flag to grip it); or, with
        probability ``carry_start_p``, the same team later in the carry: the robot holding the
        flag at a uniform point of the way from the flag's corner to the switch, or (half of
        these) on the switch, where it must let go. (Every carry used to start at the corner:
        a trained carrier took the flag towards the switch but was not seen to let go on it,
        docs/benchmarks.md, "the carry segment"; a release off the switch sends the flag home
        and loses the segment, so the release is rarely explored unless some starts put the
        flag on the switch.) ``goal``: the key flag on the switch, the gate open, the team
        around it."""
        if state == "switch":
            b, dev = self.world.batch_dim, self.world.device
            flag = self.flags.origin[:, self.key]
            late = torch.zeros(b, dtype=torch.bool, device=dev)
            where = flag
            if self.carry_start_p > 0:  # drawn only then: with 0 the random stream is as it was
                late = torch.rand(b, device=dev) < self.carry_start_p
                on_switch = torch.rand(b, device=dev) < 0.5
                u = torch.where(on_switch, 1.0, torch.rand(b, device=dev))[:, None]
                where = torch.where(late[:, None], flag + u * (self.switch_pos - flag), flag)
            pos, j, seen = self._team_at_flag(where, self.sense_r, self.SEEN_P, *ROOM_A,
                                              eligible=~late, toward=self.switch_pos)
            self._move_robots(pos, mask)
            carry = mask & ~seen & (late | (torch.rand(b, device=dev) < 0.5))
            self.flags.carrier[:, self.key] = torch.where(carry, j,
                                                          self.flags.carrier[:, self.key])
            self.flags._follow(self.robot_pos())
        elif state == "goal":
            k = self.key
            self.flags.placed[:, k] = self.flags.placed[:, k] | mask
            self.flags.pos[:, k] = torch.where(mask[:, None], self.switch_pos,
                                               self.flags.pos[:, k])
            self.gate.set_open(self.world, self.gate.open | mask)
            self._move_robots(self._cluster(self.switch_pos, 0.2, *ROOM_A),
                              mask)
        self._sync()
        self._compute_events()

    def render_items(self, env: int) -> list[RenderItem]:
        items = self._wall_items(env)
        s = self.switch_pos[env].tolist()
        items.append(RenderItem("circle", *s, self.switch_r, SWITCH_RGB, "switch"))
        items += self._goal_items(env)
        for f, c in enumerate(COLOURS):
            x, y = self.flags.pos[env, f].tolist()
            items.append(RenderItem("box", x, y, (0.07, 0.07), RGB[c],
                                    "key" if f == self.key else ""))
        return items

    # -- oracle knowledge for the scripted skills ----------------------------------------

    def flag_index(self, colour: str) -> int:
        return COLOURS.index(colour)
