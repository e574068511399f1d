"""Language-guided exploration (thesis chapter 3, 3.3): find the instructed targets.

A square arena of side ``side`` (default 2.0; several map sizes) divided into a ``grid x grid``
map (default 10, the label's ROI grid). Each episode draws an exploration label
(:class:`clare.explore.labels.ExploreLabel`; from ``labels`` when given, else sampled with the
environment's torch generator from a pool of ``pool`` seeded labels): ``count`` targets of the
instructed ``colour`` spawn from the ROI prior (:mod:`clare.explore.prior`: on the ROI,
broadened towards the uniform map for low confidence), ``distractors`` targets of the other
colours spawn uniformly. A robot *covers* a target by coming within ``cover_r`` of it (the
nearest robot gets it).

State: the team's visit counts per cell (equation 3.3's ``v_cell``; every step a robot is in a
cell counts as a visit, so lingering is penalised) and, per robot, a two-channel
internal map (3.4.2): cells it has visited, cells where it has seen a target (within
``sensor_r``); with ``prompt_maps`` (one ROI grid per label, the environment's decoding of the
label's *sentence* by D_phi, never the label itself) a third channel holding that grid.
Rewards: equations 3.3-3.9 through :func:`clare.explore.rewards.step_reward`,
every coefficient a field of ``reward`` (a :class:`~clare.explore.rewards.RewardConfig`);
``language=False`` drops the ROI heading term (the no-prompt baseline of figure 3.6). ``s`` of
equation 3.9 is 0: the episode ends (``done``) on the step the team has covered all ``count``
instructed targets, so the terminal term is paid once, then.

Events, per robot: ``target_found`` (it covered an instructed target this step) and
``all_found`` (the team has covered them all). Observation (per robot, 12 + C L^2, ``L`` =
``window``, ``C`` the map's 2 or 3 channels): position, velocity (2+2), the nearest uncovered
target within ``sensor_r`` relative (2, zeros when none) and whether it is of the instructed
colour (1), the distances to the four walls (4), the team's instructed targets covered (1), and
the robot's local ``L x L`` window of its map (flattened). The sentence embedding is the
policy's input, not the scenario's. Not in :data:`clare.policy.scenarios.NAMES` (the
automaton-driven scenarios' set): it has no task file; see
``tests/policy/test_explore_scenario.py``.
"""

from __future__ import annotations

import numpy as np
import torch
from vmas.simulator.core import Sphere

from clare.errors import SimulationError
from clare.explore import prior
from clare.explore.labels import COLOURS, ExploreLabel, sample_labels
from clare.explore.render import RGB
from clare.explore.rewards import RewardConfig, heading_potential, step_reward
from clare.policy.scenarios.base import PARKED, EventScenario, RenderItem


class Scenario(EventScenario):
    NAME = "explore"
    EVENTS = ("target_found", "all_found")
    TEAM_EVENTS = {"target_found": "any", "all_found": "any"}
    HORIZON = 400
    COMM_RADIUS = 0.6

    def make_world(self, batch_dim: int, device: torch.device, **kwargs):
        side = float(kwargs.pop("side", 2.0))
        if not 0.5 <= side <= 20:
            raise SimulationError(f"explore: side must be in [0.5, 20], got {side}")
        self.side = side
        self.SEMIDIMS = (side / 2, side / 2)
        self.grid = int(kwargs.pop("grid", 10))
        if self.grid != 10:
            raise SimulationError("explore: the label's ROI grid is 10x10 (grid=10)")
        self.cover_r = float(kwargs.pop("cover_r", 0.1))
        self.sensor_r = float(kwargs.pop("sensor_r", 0.3))
        self.window = int(kwargs.pop("window", 3))
        if self.window < 1 or self.window % 2 == 0:
            raise SimulationError("explore: window must be an odd size >= 1")
        self.n_distract = int(kwargs.pop("distractors", 3))
        self.reward_cfg = kwargs.pop("reward", None) or RewardConfig()
        if not isinstance(self.reward_cfg, RewardConfig):
            raise SimulationError("explore: reward must be a RewardConfig")
        self.language = bool(kwargs.pop("language", True))
        labels = kwargs.pop("labels", None)
        pool = int(kwargs.pop("pool", 256))
        self.labels: list[ExploreLabel] = list(labels) if labels else sample_labels(pool, 0)
        prompt_maps = kwargs.pop("prompt_maps", None)  # (len(labels), grid^2) or None
        world = self._base_world(batch_dim, device, kwargs)
        self._check_kwargs(self.NAME, kwargs)
        b, g, n = batch_dim, self.grid, self.n_robots
        self.n_targets = 5 + self.n_distract
        self.marks = [self._landmark(world, f"target_{k}", Sphere(0.03), (0.5, 0.5, 0.5))
                      for k in range(self.n_targets)]
        self.label_idx = torch.zeros(b, dtype=torch.long, device=device)
        self.target_pos = torch.zeros(b, self.n_targets, 2, device=device)
        self.target_colour = torch.zeros(b, self.n_targets, dtype=torch.long, device=device)
        self.target_live = torch.zeros(b, self.n_targets, dtype=torch.bool, device=device)
        self.covered = torch.zeros(b, self.n_targets, dtype=torch.bool, device=device)
        self.visits = torch.zeros(b, g * g, device=device)
        self.prompt_maps = None
        if prompt_maps is not None:
            pm = torch.as_tensor(prompt_maps, dtype=torch.float32, device=device)
            if pm.shape != (len(self.labels), g * g):
                raise SimulationError(f"explore: prompt_maps must be (labels, {g * g}), got "
                                      f"{tuple(pm.shape)}")
            self.prompt_maps = pm
        self.channels = 2 if self.prompt_maps is None else 3
        self.maps = torch.zeros(b, n, self.channels, g, g, device=device)
        self.head = torch.zeros(b, g * g, device=device)
        self.instructed = torch.zeros(b, dtype=torch.long, device=device)
        self.n_max = torch.ones(b, dtype=torch.long, device=device)
        self._rew = torch.zeros(b, n, device=device)
        self._events = torch.zeros(b, n, 2, dtype=torch.bool, device=device)
        self._rng = np.random.default_rng(0)
        return world

    def reseed(self, seed: int) -> None:
        """Restart the spawn generator (the ROI prior's and the distractors' draws) at
        ``seed``; the label draws are VMAS's (``Environment.seed``)."""
        self._rng = np.random.default_rng(seed)

    # -- reset ---------------------------------------------------------------------------

    def reset_world_at(self, env_index: int | None = None):
        w = self.world
        mask = self._env_mask(env_index)
        g = self.grid
        envs = torch.nonzero(mask).flatten().tolist()
        pick = torch.randint(len(self.labels), (w.batch_dim,), device=w.device)
        self.label_idx = torch.where(mask, pick, self.label_idx)
        for e in envs:
            lab = self.labels[int(self.label_idx[e])]
            c = COLOURS.index(lab.colour)
            cells = prior.spawn_cells(lab.grid, lab.confidence, lab.count, self._rng)
            xy = [prior.cell_to_xy(cells, g, self.side, self._rng)]
            others = [k for k in range(len(COLOURS)) if k != c]
            cols = [c] * lab.count + [others[k % len(others)] for k in range(self.n_distract)]
            xy.append(prior.cell_to_xy(self._rng.integers(0, g * g, self.n_distract), g,
                                       self.side, self._rng))
            pos = np.concatenate(xy)
            k = len(pos)
            self.target_pos[e] = 0.0
            self.target_pos[e, :k] = torch.as_tensor(pos, dtype=torch.float32)
            self.target_colour[e, :k] = torch.as_tensor(cols)
            self.target_live[e] = False
            self.target_live[e, :k] = True
            self.instructed[e] = c
            self.n_max[e] = lab.count
            self.head[e] = torch.as_tensor(
                heading_potential(lab.grid, self.reward_cfg).reshape(-1), dtype=torch.float32)
        self.covered = torch.where(mask[:, None], False, self.covered)
        self.visits = torch.where(mask[:, None], 0.0, self.visits)
        self.maps = torch.where(mask[:, None, None, None, None], 0.0, self.maps)
        if self.prompt_maps is not None:  # the third channel: the prompt's decoded ROI grid
            grid = self.prompt_maps[self.label_idx].view(-1, 1, g, g)
            self.maps[:, :, 2] = torch.where(mask[:, None, None, None], grid, self.maps[:, :, 2])
        half = self.side / 2 - 0.1
        robots = self._spawn_points(self.n_robots, (-half, half), (-half, half), 0.15)
        self._place_robots(robots, env_index)
        self._rew = torch.where(mask[:, None], 0.0, self._rew)
        self._events = torch.where(mask[:, None, None], False, self._events)
        self._sync()

    # -- step ----------------------------------------------------------------------------

    def cells(self, pos: torch.Tensor) -> torch.Tensor:
        """Row-major map cell of positions (..., 2) (row 0 the north)."""
        size = self.side / self.grid
        col = ((pos[..., 0] + self.side / 2) / size).floor().clamp(0, self.grid - 1)
        row = ((self.side / 2 - pos[..., 1]) / size).floor().clamp(0, self.grid - 1)
        return (row * self.grid + col).long()

    def post_step(self):
        pos = self.robot_pos()
        b, n = pos.shape[:2]
        cell = self.cells(pos)
        ones = torch.ones(b, n, device=pos.device)
        self.visits = self.visits.scatter_add(1, cell, ones)
        v_cell = self.visits.gather(1, cell)
        flat = self.maps.view(b, n, self.channels, -1)
        flat[:, :, 0].scatter_(2, cell[..., None], 1.0)
        d = torch.linalg.vector_norm(pos[:, :, None] - self.target_pos[:, None], dim=-1)
        live = self.target_live & ~self.covered
        seen = (d <= self.sensor_r) & live[:, None]
        tcell = self.cells(self.target_pos)
        flat[:, :, 1] = flat[:, :, 1].scatter_reduce(
            2, tcell[:, None].expand(b, n, -1), seen.float(), reduce="amax")
        near = torch.where((d <= self.cover_r) & live[:, None], d, torch.inf)
        best = near.argmin(dim=1)  # (b, T): the nearest robot
        got = torch.isfinite(near.min(dim=1).values)
        newly = torch.zeros_like(d, dtype=torch.bool)
        newly.scatter_(1, best[:, None], got[:, None])
        right = self.target_colour == self.instructed[:, None]
        n_correct = (newly & right[:, None]).sum(-1)
        n_wrong = (newly & ~right[:, None]).sum(-1)
        self.covered = self.covered | got
        n_team = (self.covered & right & self.target_live).sum(-1)
        done = n_team >= self.n_max
        r = step_reward(v_cell.cpu().numpy(), self.head.gather(1, cell).cpu().numpy(),
                        n_correct.cpu().numpy(), n_wrong.cpu().numpy(), n_team.cpu().numpy(),
                        self.n_max.cpu().numpy(), self.robot_vel().cpu().numpy(),
                        done.cpu().numpy(), 0.0, self.reward_cfg, self.language)
        self._rew = torch.as_tensor(r.total, dtype=torch.float32, device=pos.device)
        self.last_terms = r
        self._events = torch.stack([n_correct > 0, done[:, None].expand(b, n)], dim=-1)
        self._sync()

    def _sync(self) -> None:
        for k, m in enumerate(self.marks):
            hide = ~self.target_live[:, k] | self.covered[:, k]
            parked = torch.tensor(PARKED, device=self.target_pos.device)
            m.set_pos(torch.where(hide[:, None], parked, self.target_pos[:, k]), batch_index=None)

    # -- VMAS API ------------------------------------------------------------------------

    def observation(self, agent):
        i = self.robots.index(agent)
        p, v = agent.state.pos, agent.state.vel
        d = torch.linalg.vector_norm(self.target_pos - p[:, None], dim=-1)
        live = self.target_live & ~self.covered & (d <= self.sensor_r)
        dd = torch.where(live, d, torch.inf)
        k = dd.argmin(dim=1)
        has = torch.isfinite(dd.min(dim=1).values)
        rel = self.target_pos[torch.arange(p.shape[0]), k] - p
        rel = torch.where(has[:, None], rel, 0.0)
        match = has & (self.target_colour.gather(1, k[:, None])[:, 0] == self.instructed)
        half = self.side / 2
        walls = torch.stack([half - p[:, 1], p[:, 1] + half, p[:, 0] + half, half - p[:, 0]], -1)
        found = (self.covered & (self.target_colour == self.instructed[:, None])
                 & self.target_live).sum(-1, keepdim=True).float()
        return torch.cat([p, v, rel, match[:, None].float(), walls, found,
                          self.local_window(i)], dim=-1)

    def local_window(self, i: int) -> torch.Tensor:
        """Robot ``i``'s ``window x window`` crop of its C-channel map (zero-padded),
        flattened (envs, C L^2) (thesis 3.4.2, u_i)."""
        b, r = self.world.batch_dim, self.window // 2
        m = torch.nn.functional.pad(self.maps[:, i], (r, r, r, r))
        cell = self.cells(self.robots[i].state.pos)
        row, col = cell // self.grid, cell % self.grid
        idx = torch.arange(self.window, device=m.device)
        rows = (row[:, None] + idx)[:, :, None].expand(b, self.window, self.window)
        cols = (col[:, None] + idx)[:, None, :].expand(b, self.window, self.window)
        out = m[torch.arange(b)[:, None, None], :, rows, cols]  # (b, L, L, C)
        return out.permute(0, 3, 1, 2).reshape(b, -1)

    def reward(self, agent):
        return self._rew[:, self.robots.index(agent)]

    def success(self) -> torch.Tensor:
        right = self.target_colour == self.instructed[:, None]
        return (self.covered & right & self.target_live).sum(-1) >= self.n_max

    def progress(self) -> dict[str, torch.Tensor]:
        return {"all_found": self.success()}

    def render_items(self, env: int) -> list[RenderItem]:
        out = []
        for k in range(self.n_targets):
            if self.target_live[env, k] and not self.covered[env, k]:
                x, y = self.target_pos[env, k].tolist()
                rgb = tuple(c / 255 for c in RGB[COLOURS[int(self.target_colour[env, k])]])
                out.append(RenderItem("circle", x, y, 0.03, rgb))  # type: ignore[arg-type]
        return out
