"""What every clare scenario shares: a VMAS ``BaseScenario`` that also emits per-robot events.

A clare scenario is a VMAS scenario (``make_world``, ``reset_world_at``, ``observation``,
``reward``, ``done``, ``info``) with holonomic robots that, after every reset and every step,
publishes a boolean event tensor ``events()`` of shape (envs, robots, len(EVENTS)). Event names
are the contract with the task files (thesis 4.1.1): the runner refuses a task that reads an
event the scenario does not produce.

Conventions shared by all scenarios (so that skills and the runner need no per-scenario glue):

* Robot actions are 3-dimensional: a holonomic force (x, y) and a *grip* command. ``grip > 0.5``
  picks up an object within reach (or keeps holding), ``grip < -0.5`` releases what is held,
  anything between keeps the current state. Actions are clamped to ``[-1, 1]``.
* Time-outs are not terminations: ``done()`` is the world's own success condition; a fixed
  horizon is the runner's business (thesis 2.1: an episode ends on success or at ``k_max``).
* VMAS's ``collide`` is per entity, not per environment: a gate that is open in some
  environments only is *moved away* in those environments (:class:`Gate`).

The helpers here (:class:`Flags`, :class:`Gate`) hold batched state as plain tensors; each
scenario file still owns its whole layout, events and success condition.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from vmas.simulator.core import Agent, Box, Landmark, Sphere, World
from vmas.simulator.scenario import BaseScenario

from clare.errors import SimulationError

#: Where an open gate is parked: far outside every arena, so it collides with nothing.
PARKED = (0.0, 50.0)
ROBOT_COLOR = (0.45, 0.7, 0.95)


@dataclass(frozen=True)
class RenderItem:
    """One thing to draw: a circle (``size`` = radius) or a box (``size`` = (length, width))."""

    kind: str  # "circle" | "box"
    x: float
    y: float
    size: float | tuple[float, float]
    color: tuple[float, float, float]
    label: str = ""
    filled: bool = True


class EventScenario(BaseScenario):
    """Base of clare's scenarios (see the module docstring)."""

    #: Scenario name (the CLI's SCENARIO argument).
    NAME: str = ""
    #: Event alphabet, in this order in ``events()``.
    EVENTS: tuple[str, ...] = ()
    #: Default team-event aggregation per event (``any``, ``all`` or ``self``; thesis 4.4.1).
    TEAM_EVENTS: dict[str, str] = {}
    #: Arena half-extents (x, y); robots are clamped inside.
    SEMIDIMS: tuple[float, float] = (1.0, 1.0)
    #: Default fixed horizon (steps) and communication radius of the proximity graph.
    HORIZON: int = 300
    COMM_RADIUS: float = 0.5
    #: A continuing task (no terminal success; judged at the horizon).
    CONTINUING: bool = False
    #: Default probability per step that a carried object is lost (and reset).
    DROP_PROB: float = 0.0

    robot_radius: float = 0.05
    max_speed: float = 0.35

    # -- construction helpers ------------------------------------------------------------

    def _base_world(self, batch_dim: int, device: torch.device, kwargs: dict) -> World:
        self.n_robots = int(kwargs.pop("n_robots", 3))
        if not 1 <= self.n_robots <= 16:
            raise SimulationError(f"{self.NAME}: n_robots must be in 1..16, got {self.n_robots}")
        self.drop_prob = float(kwargs.pop("drop_prob", self.DROP_PROB))
        world = World(
            batch_dim,
            device,
            dt=0.1,
            drag=0.25,
            x_semidim=self.SEMIDIMS[0] - self.robot_radius,
            y_semidim=self.SEMIDIMS[1] - self.robot_radius,
        )
        self.robots: list[Agent] = []
        for i in range(self.n_robots):
            robot = Agent(
                name=f"robot_{i}",
                shape=Sphere(self.robot_radius),
                collide=True,
                color=ROBOT_COLOR,
                u_range=1.0,
                action_size=3,
                rotatable=False,
            )
            world.add_agent(robot)
            self.robots.append(robot)
        return world

    @staticmethod
    def _landmark(world: World, name: str, shape, color, collide: bool = False) -> Landmark:
        mark = Landmark(name=name, shape=shape, collide=collide, color=color, movable=False)
        world.add_landmark(mark)
        return mark

    @staticmethod
    def _check_kwargs(name: str, kwargs: dict) -> None:
        if kwargs:
            raise SimulationError(f"{name}: unknown scenario options {sorted(kwargs)}")

    # -- batched views -------------------------------------------------------------------

    def robot_pos(self) -> torch.Tensor:
        """(envs, robots, 2) positions."""
        return torch.stack([r.state.pos for r in self.robots], dim=1)

    def robot_vel(self) -> torch.Tensor:
        return torch.stack([r.state.vel for r in self.robots], dim=1)

    def grip(self) -> torch.Tensor:
        """(envs, robots) grip commands of the last step (zeros before the first action)."""
        out = []
        for r in self.robots:
            u = r.action.u
            out.append(u[:, 2] if u is not None and u.shape[-1] > 2 else
                       torch.zeros(self.world.batch_dim, device=self.world.device))
        return torch.stack(out, dim=1)

    def _env_mask(self, env_index: int | None) -> torch.Tensor:
        mask = torch.zeros(self.world.batch_dim, dtype=torch.bool, device=self.world.device)
        if env_index is None:
            mask[:] = True
        else:
            mask[env_index] = True
        return mask

    def _uniform(self, shape, low, high) -> torch.Tensor:
        return torch.rand(*shape, device=self.world.device) * (high - low) + low

    def _spawn_points(self, n: int, x: tuple[float, float], y: tuple[float, float],
                      min_dist: float, avoid: torch.Tensor | None = None) -> torch.Tensor:
        """(envs, n, 2) random points in a box, pairwise at least ``min_dist`` apart (and from
        ``avoid`` (envs, k, 2)); rejection sampling batched over environments."""
        b = self.world.batch_dim
        pts = torch.zeros(b, n, 2, device=self.world.device)
        for i in range(n):
            cand = torch.stack([self._uniform((b,), *x), self._uniform((b,), *y)], dim=-1)
            for _ in range(64):
                others = [pts[:, :i]]
                if avoid is not None:
                    others.append(avoid)
                others = torch.cat(others, dim=1)
                if others.shape[1] == 0:
                    break
                bad = (torch.linalg.vector_norm(others - cand[:, None], dim=-1) < min_dist).any(1)
                if not bad.any():
                    break
                fresh = torch.stack([self._uniform((b,), *x), self._uniform((b,), *y)], dim=-1)
                cand = torch.where(bad[:, None], fresh, cand)
            pts[:, i] = cand
        return pts

    def _place_robots(self, pos: torch.Tensor, env_index: int | None) -> None:
        for i, r in enumerate(self.robots):
            if env_index is None:
                r.set_pos(pos[:, i], batch_index=None)
            else:
                r.set_pos(pos[env_index, i], batch_index=env_index)

    # -- the event interface -------------------------------------------------------------

    def events(self) -> torch.Tensor:
        """(envs, robots, len(EVENTS)) bool: the per-robot events of the current step."""
        return self._events

    def success(self) -> torch.Tensor:
        """(envs,) bool: the world's own goal condition holds now."""
        raise NotImplementedError

    def progress(self) -> dict[str, torch.Tensor]:
        """Sub-task milestones that hold now, each (envs,) bool (the metrics keep "ever")."""
        return {}

    def counters(self) -> dict[str, torch.Tensor]:
        """Per-step counts to sum over an episode, each (envs,) int."""
        return {}

    def configure_task(self, automaton) -> None:  # noqa: B027 - optional hook
        """Adapt to the task (e.g. which flag opens the gate); raise SimulationError if the
        task cannot be run here."""

    def render_items(self, env: int) -> list[RenderItem]:
        raise NotImplementedError

    # -- sub-tasks for learning (thesis 4.3; clare.policy.rewards) ---------------------

    #: sub-task (automaton state name) -> cost-to-go (envs, robots) of the object the state's
    #: skill moves to or holds around; its negative is the shaping potential. Declared by each
    #: scenario next to its layout; the reward rule itself is written once, in
    #: :mod:`clare.policy.rewards`.
    def subtask_cost(self, state: str) -> torch.Tensor:
        raise SimulationError(f"scenario {self.NAME!r} declares no sub-task {state!r}")

    def subtask_done(self, state: str) -> torch.Tensor:
        """(envs, robots) bool: whether the world backs a robot's automaton leaving ``state``
        forward now. An automaton advances on events, and an event can fire while the sub-task
        it stands for is not done (flag_return: a robot in ``navigate_home`` steps onto the base
        without the flag); training counts such a step as a regress (:mod:`clare.policy.rewards`),
        never as progress. Default: always backed."""
        return torch.ones(self.world.batch_dim, self.n_robots, dtype=torch.bool,
                          device=self.world.device)

    def subtask_names(self) -> tuple[str, ...]:
        """The sub-tasks (automaton state names) this scenario can train and run."""
        return ()

    def prepare_subtask(self, state: str, mask: torch.Tensor) -> None:
        """Rearrange the masked environments (just reset) so that ``state`` is live: the world
        a run of the task is in when its automaton has just entered ``state``. Initial states
        need nothing."""

    def _move_robots(self, pos: torch.Tensor, mask: torch.Tensor) -> None:
        """Set robot positions (envs, N, 2) in the masked environments, zero their velocity."""
        for i, r in enumerate(self.robots):
            r.set_pos(torch.where(mask[:, None], pos[:, i], r.state.pos), batch_index=None)
            r.set_vel(torch.where(mask[:, None], 0.0, r.state.vel), batch_index=None)

    def _cluster(self, center: torch.Tensor, radius: float, lo: tuple[float, float],
                 hi: tuple[float, float]) -> torch.Tensor:
        """(envs, N, 2) robots on a ring of ``radius`` around (envs, 2) ``center`` (random
        phase), clamped to the box ``lo``..``hi``: close enough to be one team-event
        component."""
        import math

        b, n = self.world.batch_dim, self.n_robots
        phase = self._uniform((b, 1), 0.0, 2 * math.pi)
        ang = phase + torch.arange(n, device=self.world.device)[None] * (2 * math.pi / n)
        ring = torch.stack([torch.cos(ang), torch.sin(ang)], -1) * radius
        pts = center[:, None] + ring
        low = torch.tensor(lo, device=self.world.device)
        high = torch.tensor(hi, device=self.world.device)
        return torch.maximum(torch.minimum(pts, high), low)

    def _team_at_flag(self, flag: torch.Tensor, sense_r: float, seen_p: float,
                      lo: tuple[float, float], hi: tuple[float, float],
                      eligible: torch.Tensor | None = None, toward: torch.Tensor | None = None
                      ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Where a flag's sub-task starts: ``(positions (envs, N, 2), j (envs,), seen (envs,))``.

        A random robot ``j`` by the (envs, 2) ``flag``, within 0.04, the team on a ring of
        0.16 around it; or, with probability ``seen_p``, the team as the whole task hands
        over to the flag's sub-task: ``j`` has only just sensed the flag, 0.1 to 0.95
        ``sense_r`` from it, the team behind ``j`` and none of it nearer (so the flag must
        still be fetched), in the ``eligible`` environments only (default all); with
        ``toward`` (envs, 2), from within 90 degrees of that point's direction (a flag in a
        corner is approached from the room, not through its walls). Positions clamped to the
        box ``lo``..``hi``."""
        import math

        b, dev = self.world.batch_dim, self.world.device
        j = torch.randint(0, self.n_robots, (b,), device=dev)
        seen = torch.zeros(b, dtype=torch.bool, device=dev)
        far = centre = flag
        low, high = torch.tensor(lo, device=dev), torch.tensor(hi, device=dev)
        if seen_p > 0:  # drawn only then: with seen_p = 0 the random stream is as it was
            seen = torch.rand(b, device=dev) < seen_p
            if eligible is not None:
                seen = seen & eligible
            if toward is None:
                ang = self._uniform((b,), 0.0, 2 * math.pi)
            else:
                d = toward - flag
                ang = torch.atan2(d[:, 1], d[:, 0]) + self._uniform((b,), -math.pi / 2,
                                                                     math.pi / 2)
            way = torch.stack([torch.cos(ang), torch.sin(ang)], -1)
            dist = self._uniform((b,), 0.1, 0.95 * sense_r)[:, None]
            seer = torch.maximum(torch.minimum(flag + way * dist, high), low)
            far = torch.where(seen[:, None], seer, flag)
            centre = torch.where(seen[:, None], flag + way * (dist + 0.16), flag)
        pos = self._cluster(centre, 0.16, lo, hi)
        near = flag + self._uniform((b, 2), -0.04, 0.04)
        pos[torch.arange(b, device=dev), j] = torch.where(seen[:, None], far, near)
        return pos, j, seen

    # -- VMAS API defaults ---------------------------------------------------------------

    def reward(self, agent: Agent) -> torch.Tensor:
        """Team success indicator (the scripted skills need no reward; MARL is a later step)."""
        return self.success().float()

    def done(self) -> torch.Tensor:
        return self.success()

    def info(self, agent: Agent) -> dict[str, torch.Tensor]:
        i = self.robots.index(agent)
        return {"events": self._events[:, i].float()}


class Gate:
    """A box that blocks a doorway; ``set_open(mask)`` moves it away in the open environments.

    VMAS decides collisions per entity (``collide`` is shared by all environments), so a gate
    that must be open in some environments and closed in others is parked far away where open.
    """

    def __init__(self, landmark: Landmark, closed_pos: tuple[float, float]) -> None:
        self.landmark = landmark
        self.closed_pos = closed_pos
        self.open = None

    def reset(self, world: World, mask: torch.Tensor) -> None:
        if self.open is None:
            self.open = torch.zeros(world.batch_dim, dtype=torch.bool, device=world.device)
        self.open = torch.where(mask, False, self.open)
        self._place(world)

    def set_open(self, world: World, open_: torch.Tensor) -> None:
        self.open = open_.clone()
        self._place(world)

    def _place(self, world: World) -> None:
        closed = torch.tensor(self.closed_pos, device=world.device).expand(world.batch_dim, 2)
        parked = torch.tensor(PARKED, device=world.device).expand(world.batch_dim, 2)
        self.landmark.set_pos(torch.where(self.open[:, None], parked, closed), batch_index=None)


class Flags:
    """Carriable flags, batched over environments (thesis 4.1.2: a lost flag resets).

    State: ``origin`` and ``pos`` (envs, F, 2), ``carrier`` (envs, F) robot index or -1,
    ``placed`` (envs, F) flags put down on their drop zone (they stay there).
    """

    def __init__(self, world: World, n_flags: int) -> None:
        b, dev = world.batch_dim, world.device
        self.origin = torch.zeros(b, n_flags, 2, device=dev)
        self.pos = torch.zeros(b, n_flags, 2, device=dev)
        self.carrier = torch.full((b, n_flags), -1, dtype=torch.long, device=dev)
        self.placed = torch.zeros(b, n_flags, dtype=torch.bool, device=dev)
        self.dropped = torch.zeros(b, n_flags, dtype=torch.bool, device=dev)
        self.dropped_by = torch.full((b, n_flags), -1, dtype=torch.long, device=dev)

    def reset(self, mask: torch.Tensor, origin: torch.Tensor) -> None:
        m = mask[:, None]
        self.origin = torch.where(m[..., None], origin, self.origin)
        self.pos = torch.where(m[..., None], origin, self.pos)
        self.carrier = torch.where(m, torch.full_like(self.carrier, -1), self.carrier)
        self.placed = torch.where(m, False, self.placed)
        self.dropped = torch.where(m, False, self.dropped)
        self.dropped_by = torch.where(m, -1, self.dropped_by)

    def carrying(self, n_robots: int) -> torch.Tensor:
        """(envs, robots, F) bool: robot i carries flag f."""
        ids = torch.arange(n_robots, device=self.carrier.device)
        return self.carrier[:, None, :] == ids[None, :, None]

    def lost_by(self, n_robots: int) -> torch.Tensor:
        """(envs, robots, F) bool: robot i lost flag f (it was reset) in the last update."""
        ids = torch.arange(n_robots, device=self.carrier.device)
        return self.dropped_by[:, None, :] == ids[None, :, None]

    def update(self, robot_pos: torch.Tensor, grip: torch.Tensor, reach: float,
               zone: torch.Tensor, zone_r: float, placeable: torch.Tensor,
               drop_prob: float) -> None:
        """One step of the carry rules.

        Release (grip < -0.5) inside the zone (``zone`` (envs, 2), radius ``zone_r``) places a
        ``placeable`` (envs, F) flag there for good; any other release, or a random loss (each
        step with probability ``drop_prob``), resets the flag to its origin and sets
        ``dropped`` for this step. Then robots with grip > 0.5 that hold nothing pick up the
        nearest free flag within ``reach`` (lowest robot index wins a tie).
        """
        b, n = robot_pos.shape[:2]
        n_flags = self.pos.shape[1]
        dev = robot_pos.device
        carried = self.carrier >= 0
        safe = self.carrier.clamp(min=0)
        self._follow(robot_pos)  # a carried flag is where its carrier is now
        carrier_grip = torch.gather(grip, 1, safe)
        in_zone = torch.linalg.vector_norm(self.pos - zone[:, None], dim=-1) <= zone_r
        release = carried & (carrier_grip < -0.5)
        place = release & in_zone & placeable
        lost = carried & ~place & (
            release | (torch.rand(b, n_flags, device=dev) < drop_prob)
        )
        self.dropped_by = torch.where(lost, self.carrier, -1)
        self.placed = self.placed | place
        self.pos = torch.where(place[..., None], zone[:, None].expand_as(self.pos), self.pos)
        self.pos = torch.where(lost[..., None], self.origin, self.pos)
        self.carrier = torch.where(place | lost, -1, self.carrier)
        self.dropped = lost

        busy = self.carrying(n).any(-1)  # (envs, robots)
        for f in range(n_flags):
            free = (self.carrier[:, f] < 0) & ~self.placed[:, f] & ~lost[:, f]
            d = torch.linalg.vector_norm(robot_pos - self.pos[:, f, None], dim=-1)
            ok = (d <= reach) & (grip > 0.5) & ~busy & free[:, None]
            d = torch.where(ok, d, torch.inf)
            best = d.argmin(dim=1)
            take = ok.any(dim=1)
            self.carrier[:, f] = torch.where(take, best, self.carrier[:, f])
            busy = busy | (take[:, None] & (torch.arange(n, device=dev)[None] == best[:, None]))
        self._follow(robot_pos)

    def _follow(self, robot_pos: torch.Tensor) -> None:
        b, n_flags = self.carrier.shape
        held = self.carrier >= 0
        pos_of_carrier = torch.gather(
            robot_pos, 1, self.carrier.clamp(min=0)[..., None].expand(b, n_flags, 2)
        )
        self.pos = torch.where(held[..., None], pos_of_carrier, self.pos)

    def sync(self, landmarks: list[Landmark]) -> None:
        for f, mark in enumerate(landmarks):
            mark.set_pos(self.pos[:, f], batch_index=None)


def box(length: float, width: float) -> Box:
    return Box(length=length, width=width)
