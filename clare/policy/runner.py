"""The episode runner: scenario -> events -> team events -> automaton layer -> skills -> step.

One loop, batched over parallel environments (VMAS) and robots:

1. every robot's action comes from the skill of its current sub-task (:mod:`skills`);
2. the world steps; the scenario publishes per-robot events (envs, robots, events);
3. team events aggregate them over connected components of the proximity graph (thesis 4.4.1);
4. each robot's automaton (exact DFA or distilled tracker) steps on its own aggregated vector.

Episodes run for a fixed horizon with one batched reset per batch (VMAS's per-environment
``reset_at`` is a Python loop); an environment whose episode has ended keeps stepping but is no
longer measured, and the batch stops early once every episode has ended.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field

import numpy as np
import torch

from clare.automata.automaton import Automaton
from clare.errors import SimulationError
from clare.policy.metrics import EpisodeBatch, accepting_mask, full_task_success, summarize
from clare.policy.scenarios import scenario_class
from clare.policy.skills import OracleSkills
from clare.policy.team_events import TeamEvents, linked
from clare.policy.tracking import DfaLayer, TrackerLayer
from clare.threads import torch_threads


@dataclass(frozen=True)
class SimConfig:
    """What to run. ``None`` fields take the scenario's defaults."""

    scenario: str
    robots: int = 3
    episodes: int = 100
    horizon: int | None = None
    batch: int = 500
    team_events: bool = True
    comm_radius: float | None = None
    seed: int = 0
    options: dict = field(default_factory=dict)  # scenario kwargs (e.g. drop_prob)
    #: torch intra-op threads while simulating (small per-step tensors: more threads only
    #: contend, 6x slower measured on a busy 2-core machine); restored afterwards.
    threads: int = 1
    #: the instruction given to a tracker (default: the task's TASK sentence)
    instruction: str | None = None

    def __post_init__(self) -> None:
        if self.episodes < 1:
            raise SimulationError(f"episodes must be >= 1, got {self.episodes}")
        if self.batch < 1:
            raise SimulationError(f"batch must be >= 1, got {self.batch}")
        if self.horizon is not None and self.horizon < 1:
            raise SimulationError(f"horizon must be >= 1, got {self.horizon}")


@dataclass
class Frame:
    """What the renderer needs of one step of one environment."""

    items: list
    robots: list[tuple[float, float, str]]
    t: int
    links: list[tuple[int, int]] = field(default_factory=list)  # proximity-graph edges


@dataclass
class SimResult:
    config: SimConfig
    task: str
    layer: str
    summary: dict
    elapsed_s: float
    env_steps: int
    frames: list[Frame] = field(default_factory=list, repr=False)
    extra: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        cfg = asdict(self.config)
        return {
            "scenario": self.config.scenario,
            "task": self.task,
            "layer": self.layer,
            "config": cfg,
            **self.summary,
            "elapsed_s": round(self.elapsed_s, 3),
            "env_steps": self.env_steps,
            "env_steps_per_s": round(self.env_steps / max(self.elapsed_s, 1e-9), 1),
            **self.extra,
        }


def make_scenario_env(name: str, n_envs: int, robots: int, seed: int, options: dict):
    """A VMAS environment of one of clare's scenarios (actions clamped to their range)."""
    from vmas import make_env

    cls = scenario_class(name)
    return make_env(cls(), num_envs=n_envs, device="cpu", seed=seed, clamp_actions=True,
                    n_robots=robots, **options)


def _team(scenario, config: SimConfig) -> TeamEvents:
    if not config.team_events:
        return TeamEvents.off(scenario.EVENTS)
    radius = scenario.COMM_RADIUS if config.comm_radius is None else config.comm_radius
    return TeamEvents.build(scenario.EVENTS, scenario.TEAM_EVENTS, radius)


def simulate(automaton: Automaton, config: SimConfig, tracker=None,
             render: bool = False, controller=None) -> SimResult:
    """Run ``config.episodes`` episodes of the scenario with every robot tracking ``automaton``
    (exactly, or through ``tracker`` when given) and scripted skills; return the metrics.

    ``controller(scenario, automaton, layer)``, when given, builds the controller used in
    place of the oracle skills (an object with ``act(states)``; e.g. a learned policy,
    :class:`clare.policy.learned.LearnedSkills`)."""
    with torch_threads(config.threads):
        return _simulate(automaton, config, tracker, render, controller)


def _simulate(automaton: Automaton, config: SimConfig, tracker, render: bool,
              controller=None) -> SimResult:
    cls = scenario_class(config.scenario)
    horizon = config.horizon or cls.HORIZON
    batches: list[EpisodeBatch] = []
    frames: list[Frame] = []
    left = config.episodes
    env_steps = 0
    unknown = 0
    agree = compared = 0
    start = time.perf_counter()
    index = 0
    while left > 0:
        n = min(left, config.batch)
        env = make_scenario_env(config.scenario, n, config.robots, config.seed + index,
                                config.options)
        sc = env.scenario
        sc.configure_task(automaton)
        # with a tracker, the exact DFA runs in its shadow on the same events (agreement)
        shadow = DfaLayer(automaton, sc.EVENTS, sc.NAME)
        layer = shadow if tracker is None else TrackerLayer(
            tracker, automaton, sc.EVENTS, sc.NAME, instruction=config.instruction)
        team = _team(sc, config)
        if controller is None:
            skills = OracleSkills(sc, tuple(s.name for s in automaton.states),
                                  seed=config.seed + index)
        else:
            skills = controller(sc, automaton, layer)
        accepting = accepting_mask(automaton.num_states, automaton.accepting)
        names = [s.name for s in automaton.states] + ["?"]
        q = layer.reset(n * sc.n_robots).reshape(n, sc.n_robots)
        if layer is not shadow:
            shadow.reset(n * sc.n_robots)
        rec = EpisodeBatch(n, horizon, continuing=cls.CONTINUING)
        want_frames = render and index == 0
        if want_frames:
            frames.append(_frame(sc, q, names, 0, team))
        for t in range(1, horizon + 1):
            actions = skills.act(q)
            if not torch.isfinite(actions).all():
                raise SimulationError(f"{sc.NAME}: non-finite action at step {t}")
            env.step([actions[:, i] for i in range(sc.n_robots)])
            env_steps += n
            ev = team(sc.events(), sc.robot_pos())
            flat = ev.reshape(n * sc.n_robots, -1).cpu().numpy()
            q = layer.step(flat).reshape(n, sc.n_robots)
            if layer is not shadow:
                live = np.repeat(~rec.ended, sc.n_robots)
                same = shadow.step(flat) == q.reshape(-1)
                agree += int(same[live].sum())
                compared += int(live.sum())
            full = full_task_success(sc.success().cpu().numpy(), q, accepting)
            rec.update(
                t,
                full,
                {k: v.cpu().numpy() for k, v in sc.progress().items()},
                {k: v.cpu().numpy() for k, v in sc.counters().items()},
            )
            if want_frames:
                frames.append(_frame(sc, q, names, t, team))
                want_frames = not rec.ended[0]  # draw environment 0 until its episode ends
            if rec.all_ended and not want_frames:
                break
        unknown += getattr(layer, "unknown_steps", 0)
        batches.append(rec)
        left -= n
        index += 1
    elapsed = time.perf_counter() - start
    extra = {"team_event_radius": team.radius if team.active else None,
             "team_event_modes": dict(zip(sc.EVENTS, team.modes, strict=True))}
    if tracker is not None:
        extra["tracker_unknown_state_steps"] = unknown
        # robot-steps (of running episodes) where tracker and exact DFA, fed the same events,
        # are in the same state
        extra["tracker_dfa_agreement"] = agree / compared if compared else None
    return SimResult(config, automaton.name, "tracker" if tracker is not None else "dfa",
                     summarize(batches), elapsed, env_steps, frames, extra)


def _frame(sc, q: np.ndarray, names: list[str], t: int, team: TeamEvents) -> Frame:
    pos = sc.robot_pos()[0].tolist()
    robots = [(x, y, names[int(s)]) for (x, y), s in zip(pos, q[0], strict=True)]
    links = []
    if team.active:
        adj = linked(sc.robot_pos()[:1], team.radius)[0]
        links = [(i, j) for i in range(len(pos)) for j in range(i + 1, len(pos))
                 if bool(adj[i, j])]
    return Frame(sc.render_items(0), robots, t, links)
