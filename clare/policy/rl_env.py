"""The batched training environment of the learned policy: sub-task segments (thesis 4.3).

One VMAS environment of the clare scenario per task (a scenario's task-specific layout, e.g.
four flags' key flag, is per VMAS environment), each with ``n_envs`` parallel worlds. Every world
runs a *segment*:

* at its start a (task, sub-task) pair is drawn uniformly (the task is the VMAS environment's,
  the sub-task one of the task's automaton states), the world is reset and rearranged so that the
  sub-task is live (``EventScenario.prepare_subtask``), every robot's exact DFA is put in that
  state and its tracker hidden state ``h`` is what the tracker holds after a shortest word that
  ends in it (the thesis's "retrieving matching RNN rollouts");
* every step: robots act, the world steps, team events aggregate the events, each robot's DFA
  and tracker step on its own aggregated vector, each robot is paid the sub-task reward of its
  own state (:mod:`clare.policy.rewards`);
* it *terminates* when the segment's sub-task is lost: the whole team has fallen behind it
  (every robot's automaton farther from acceptance than the segment's state), or some robot's
  automaton moved forward on a step the world does not back (``subtask_done``); on world
  success in an accepting state of a non-continuing scenario; or when *every* robot has left
  the segment's state forward into a non-accepting state (into an accepting one the segment
  goes on: acceptance is judged there, by the world's success or the horizon); it is
  *truncated* at ``horizon`` or on a sideways move between accepting states (its value is
  bootstrapped, never zeroed). A segment succeeds when every robot has left its state forward
  (or on world success) and the sub-task was not lost. (The first version ended the segment
  at the first robot's step: the team was never trained past it. The second ended it when
  any one robot regressed: four flags' carry was never trained past an escort falling out of
  the carrier's connected component and losing the team event ``found_<key>``, every carry
  segment ended that way, docs/benchmarks.md. A robot that regresses alone is charged the
  team's regress penalty, then works on, and is paid for, its new state, as it would in a
  whole run. The thesis (4.4) has the transitions between sub-task rewards handled during
  training by a team-level RNN: the segment follows the team, not its first straggler.)

``mode="full"`` runs whole-task episodes from the initial state instead (the single-stage
baselines of thesis figure 4.14), with ``h`` the task sentence's embedding in place of the
tracker (``conditioning="sentence"``).

Observations: the scenario's per-robot ``observation`` (positions first: ``obs[..., :2]`` is the
graph's ``pos``). No NaN action reaches VMAS: non-finite actions raise SimulationError.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from clare.automata.automaton import Automaton
from clare.automata.paths import distance_to_accept, shortest_word
from clare.errors import SimulationError
from clare.policy.rewards import (
    RewardConfig,
    all_costs,
    of_own_state,
    subtask_reward,
    terminal_shaping,
)
from clare.policy.scenarios import scenario_class
from clare.policy.team_events import TeamEvents
from clare.policy.tracking import event_columns


@dataclass(frozen=True)
class EnvConfig:
    """Training environment sizes (shrink for tests)."""

    scenario: str
    robots: int = 3
    n_envs: int = 16  # worlds per task
    horizon: int = 120  # steps per segment
    mode: str = "subtask"  # "subtask" segments | "full" whole-task episodes (baselines)
    conditioning: str = "tracker"  # "tracker" h | "sentence" embedding (baselines)
    team_events: bool = True
    options: tuple = ()  # scenario kwargs as (key, value) pairs
    #: train only these sub-tasks (automaton state names); () = every state of every task
    subtasks: tuple = ()

    def __post_init__(self) -> None:
        if self.mode not in ("subtask", "full"):
            raise SimulationError(f"mode must be 'subtask' or 'full', got {self.mode!r}")
        if self.conditioning not in ("tracker", "sentence"):
            raise SimulationError(f"conditioning must be 'tracker' or 'sentence', "
                                  f"got {self.conditioning!r}")
        if self.n_envs < 1 or self.horizon < 1 or not 1 <= self.robots <= 16:
            raise SimulationError("n_envs and horizon must be >= 1, robots in 1..16")


def hidden_table(tracker, automata: list[Automaton]) -> list[torch.Tensor]:
    """Per task, ``[states, d]``: the tracker's hidden state after a shortest word from the
    initial state to each state (h0 = 0 from the task's sentence, thesis 4.5)."""
    out = []
    for a in automata:
        ctx = tracker.context(a.task)
        rows = []
        for q in range(a.num_states):
            h = tracker.start(ctx, None, 1)
            word = shortest_word(a, q)
            if word is None:
                raise SimulationError(f"state {a.states[q].name!r} of task {a.name!r} is "
                                      "unreachable")
            for step in word:
                h = tracker.advance(h, tracker.vector(step)[None], ctx)
            rows.append(h[0])
        out.append(torch.stack(rows))
    return out


class _TaskWorlds:
    """One VMAS environment running one task."""

    def __init__(self, cfg: EnvConfig, automaton: Automaton, tracker, seed: int,
                 device: torch.device) -> None:
        from vmas import make_env

        cls = scenario_class(cfg.scenario)
        self.env = make_env(cls(), num_envs=cfg.n_envs, device=device, seed=seed,
                            clamp_actions=True, n_robots=cfg.robots, **dict(cfg.options))
        self.sc = self.env.scenario
        self.sc.configure_task(automaton)
        self.automaton = automaton
        names = tuple(s.name for s in automaton.states)
        missing = [s for s in names if s not in self.sc.subtask_names()]
        if missing:
            raise SimulationError(
                f"scenario {cfg.scenario!r} declares no sub-task reward for {missing}",
                hint=f"it declares {list(self.sc.subtask_names())}")
        self.names = names
        self.dist = distance_to_accept(automaton)
        self.cols = event_columns(automaton.events, self.sc.EVENTS, cfg.scenario, automaton.name)
        self.accepting = torch.zeros(automaton.num_states, dtype=torch.bool, device=device)
        self.accepting[list(automaton.accepting)] = True
        self.table = torch.as_tensor(np.array(automaton.table), dtype=torch.long,
                                     device=device)
        alpha = automaton.alphabet
        ev_idx = [automaton.event_index(e) for e in alpha.read]
        self.read_cols = torch.as_tensor([int(self.cols[i]) for i in ev_idx], dtype=torch.long,
                                         device=device)
        self.class_of = torch.as_tensor(np.array(alpha.class_of), dtype=torch.long,
                                        device=device)
        if cfg.team_events:
            self.team = TeamEvents.build(self.sc.EVENTS, self.sc.TEAM_EVENTS,
                                         self.sc.COMM_RADIUS)
        else:
            self.team = TeamEvents.off(self.sc.EVENTS)
        if tracker is not None:
            self.fam_cols = event_columns(tracker.events, self.sc.EVENTS, cfg.scenario,
                                          automaton.name,
                                          optional=[e for e in tracker.events
                                                    if e not in automaton.events])
            self.ctx = tracker.context(automaton.task)
        b, n = cfg.n_envs, cfg.robots
        self.which = torch.zeros(b, dtype=torch.long, device=device)  # segment's sub-task
        self.q = torch.zeros(b, n, dtype=torch.long, device=device)
        self.t = torch.zeros(b, dtype=torch.long, device=device)
        self.h: torch.Tensor | None = None
        self.costs: torch.Tensor | None = None  # (states, envs, robots) every state's cost
        self.advanced = torch.zeros(b, dtype=torch.bool, device=device)  # all robots moved on
        self.dist_t = torch.as_tensor(np.asarray(self.dist), device=device)
        self.gen = torch.Generator(device="cpu").manual_seed(seed)

    def dfa_step(self, ev: torch.Tensor) -> torch.Tensor:
        """Every robot's DFA on its (envs, robots, scenario events) aggregated vector."""
        bits = ev[..., self.read_cols].long()
        weights = 2 ** torch.arange(bits.shape[-1], device=bits.device)
        minterm = (bits * weights).sum(-1)
        cls = self.class_of[minterm]
        return self.table[self.q, cls]


class SubtaskEnv:
    """The environment of the module docstring, batched over tasks x worlds x robots.

    ``reset()`` and ``step(actions)`` return a dict of tensors with leading dims
    (worlds, robots): ``observation``, ``h``; ``step`` adds ``reward`` (W, N), ``terminated``,
    ``truncated`` (W,) and ``success`` (W,) (the segment's sub-task completed), and resets the
    finished worlds itself (the returned ``observation``/``h`` are then the new segment's, the
    finished segment's last observation and h are ``final_observation`` and ``final_h``).
    """

    def __init__(self, cfg: EnvConfig, automata: list[Automaton], tracker=None,
                 reward: RewardConfig | None = None, seed: int = 0,
                 device: str | torch.device = "cpu") -> None:
        if not automata:
            raise SimulationError("no tasks to train on")
        self.cfg = cfg
        self.reward_cfg = reward or RewardConfig()
        self.device = torch.device(device)
        self.automata = automata
        self.tracker = tracker
        if cfg.conditioning == "tracker":
            if tracker is None:
                raise SimulationError("conditioning on the tracker needs a tracker")
            self.htab = [t.to(self.device) for t in hidden_table(tracker, automata)]
        else:
            if tracker is None:
                raise SimulationError("sentence conditioning needs the tracker's encoder")
            emb = tracker.embed([a.task for a in automata]).to(self.device)
            self.htab = [emb[k][None].expand(a.num_states, -1)
                         for k, a in enumerate(automata)]
        self.h_dim = int(self.htab[0].shape[-1])
        self.worlds = [_TaskWorlds(cfg, a, tracker, seed + 1000 * k, self.device)
                       for k, a in enumerate(automata)]
        self.n_robots = cfg.robots
        self.gen = torch.Generator(device="cpu").manual_seed(seed)
        self.pairs = [(k, s) for k, a in enumerate(automata) for s in range(a.num_states)
                      if not cfg.subtasks or a.states[s].name in cfg.subtasks]
        for w in self.worlds:
            allowed = [s for s in range(w.automaton.num_states)
                       if not cfg.subtasks or w.automaton.states[s].name in cfg.subtasks]
            if not allowed:
                raise SimulationError(f"task {w.automaton.name!r} has none of the sub-tasks "
                                      f"{list(cfg.subtasks)}",
                                      hint=f"its states: {list(w.names)}")
            w.allowed = torch.as_tensor(allowed, dtype=torch.long)
        sc = self.worlds[0].sc
        self.obs_dim = int(sc.observation(sc.robots[0]).shape[-1])
        self.n_worlds = cfg.n_envs * len(automata)
        self.comm_radius = float(sc.COMM_RADIUS)  # the policy graph's radius
        self.net_defaults: dict = {}  # network settings this environment needs (none)

    # -- segments ----------------------------------------------------------------------------

    def _start(self, w: _TaskWorlds, mask: torch.Tensor) -> None:
        """(Re)start the masked worlds of ``w`` on freshly drawn sub-tasks."""
        idx = mask.nonzero().flatten().tolist()
        if not idx:
            return
        b = self.cfg.n_envs
        if len(idx) == b:
            w.env.reset(return_observations=False)
        else:
            for i in idx:
                w.env.reset_at(i, return_observations=False)
        if self.cfg.mode == "subtask":
            draw = w.allowed[torch.randint(0, len(w.allowed), (b,), generator=self.gen)]
        else:
            draw = torch.full((b,), w.automaton.initial, dtype=torch.long)
        draw = draw.to(self.device)
        w.which = torch.where(mask, draw, w.which)
        for k, name in enumerate(w.names):
            m = mask & (w.which == k)
            if bool(m.any()):
                w.sc.prepare_subtask(name, m)
        w.q = torch.where(mask[:, None], w.which[:, None], w.q)
        w.t = torch.where(mask, 0, w.t)
        w.advanced = torch.where(mask, False, w.advanced)
        k = self.worlds.index(w)
        h0 = self.htab[k][w.which][:, None].expand(-1, self.n_robots, -1)
        w.h = h0.clone() if w.h is None else torch.where(mask[:, None, None], h0, w.h)
        costs = all_costs(w.sc, w.names)
        w.costs = costs if w.costs is None else torch.where(mask[None, :, None], costs, w.costs)

    def _obs(self, w: _TaskWorlds) -> torch.Tensor:
        return torch.stack([w.sc.observation(r) for r in w.sc.robots], dim=1)

    def reset(self) -> dict[str, torch.Tensor]:
        for w in self.worlds:
            w.h = None
            w.costs = None
            self._start(w, torch.ones(self.cfg.n_envs, dtype=torch.bool, device=self.device))
        return self._gather()

    def _gather(self) -> dict[str, torch.Tensor]:
        return {"observation": torch.cat([self._obs(w) for w in self.worlds]),
                "h": torch.cat([w.h for w in self.worlds])}

    def _advance_tracker(self, events: list[torch.Tensor]) -> None:
        """Step every world's tracker h on its (envs, robots, scenario events) vectors."""
        b, n = self.cfg.n_envs, self.n_robots
        if not hasattr(self, "_fam"):  # column maps and per-row contexts, built once
            self._fam = []
            for w in self.worlds:
                ok = torch.as_tensor(w.fam_cols >= 0, device=self.device)
                cols = torch.as_tensor(np.maximum(w.fam_cols, 0), device=self.device)
                self._fam.append((ok, cols[ok]))
            self._ctx = torch.cat([w.ctx.expand(b * n, -1) for w in self.worlds]).contiguous()
        fam = torch.zeros(len(self.worlds), b, n, len(self.tracker.events), device=self.device)
        for k, ev in enumerate(events):
            ok, cols = self._fam[k]
            fam[k][..., ok] = ev[..., cols].float()
        flat_h = torch.cat([w.h.reshape(b * n, -1) for w in self.worlds])
        h = self.tracker.advance(flat_h.cpu(), fam.reshape(-1, fam.shape[-1]).cpu(), self._ctx)
        h = h.to(self.device).reshape(len(self.worlds), b, n, -1)
        for k, w in enumerate(self.worlds):
            w.h = h[k]

    def step(self, actions: torch.Tensor) -> dict[str, torch.Tensor]:
        """``actions`` (worlds, robots, 3) in [-1, 1]."""
        if not bool(torch.isfinite(actions).all()):
            raise SimulationError("non-finite action from the policy (NaN guard): refusing "
                                  "to step the simulator")
        b = self.cfg.n_envs
        rewards, terms, truncs, succ, finals, finals_h = [], [], [], [], [], []
        # pass 1: every world steps, its team events and DFAs follow
        stepped = []
        for k, w in enumerate(self.worlds):
            a = actions[k * b:(k + 1) * b]
            w.env.step([a[:, i] for i in range(self.n_robots)])
            pos = w.sc.robot_pos()
            ev = w.team(w.sc.events(), pos)
            stepped.append((a, pos, ev, w.q, w.dfa_step(ev)))
        # the tracker steps every robot of every world in one batched call (one context row
        # per robot: the worlds run different tasks)
        if self.tracker is not None and self.cfg.conditioning == "tracker":
            self._advance_tracker([s[2] for s in stepped])
        for k, w in enumerate(self.worlds):
            sc = w.sc
            a, pos, ev, q_prev, q_now = stepped[k]
            # each robot is paid the progress on the sub-task it worked on during the step
            # (its state before the step), measured by that sub-task's cost at both ends
            costs_now = all_costs(sc, w.names)
            cost_prev = of_own_state(w.costs, q_prev)
            cost_now = of_own_state(costs_now, q_prev)
            w.costs = costs_now
            w.q = q_now
            world_ok = sc.success() & w.accepting[q_now].all(-1)
            backed = of_own_state(torch.stack([sc.subtask_done(n) for n in w.names]), q_prev)
            sr = subtask_reward(self.reward_cfg, w.dist, q_prev, q_now, cost_prev, cost_now,
                                world_ok, a, pos, sc.robot_radius, backed)
            w.t = w.t + 1
            final = world_ok & (not sc.CONTINUING)
            if self.cfg.mode == "subtask":
                # the segment's sub-task is done when every robot has left its state forward;
                # into a non-accepting state that ends the segment, into an accepting one it
                # goes on (acceptance is judged there: the world's own success or the horizon)
                seg_d = w.dist_t[w.which]
                d_now = w.dist_t[q_now]
                moved_on = (d_now < seg_d[:, None]).all(-1)
                w.advanced = w.advanced | moved_on
                # the segment's sub-task is lost when the whole team has fallen behind it
                # (every robot's automaton farther from acceptance than the segment's
                # state), or on a forward move the world does not back. One robot's regress
                # (an escort that left the carrier's component and lost its team event) is
                # charged to the team (``regress_penalty``) but ends nobody's segment: that
                # robot is paid on its new state from now on (module docstring)
                lost = (d_now > seg_d[:, None]).all(-1) | sr.hollow
                sideways = sr.changed & ~sr.forward & ~sr.regress
                term = lost | final | (moved_on & ~w.accepting[q_now].all(-1))
                trunc = ~term & (sideways | (w.t >= self.cfg.horizon))
                ok = ~lost & (w.advanced | world_ok)
            else:
                term = final
                trunc = ~term & (w.t >= self.cfg.horizon)
                ok = world_ok
            finals.append(self._obs(w))
            finals_h.append(w.h.clone())
            # a terminal state's potential is 0 (clare.policy.rewards): a lost segment pays
            # the same shaping wherever the world was left, a time-out is bootstrapped
            rewards.append(terminal_shaping(self.reward_cfg, sr.reward, cost_now, term))
            terms.append(term)
            truncs.append(trunc)
            succ.append(ok & (term | trunc))
            done = term | trunc
            if bool(done.any()):
                self._start(w, done)
        out = self._gather()
        out.update(reward=torch.cat(rewards), terminated=torch.cat(terms),
                   truncated=torch.cat(truncs), success=torch.cat(succ),
                   final_observation=torch.cat(finals), final_h=torch.cat(finals_h))
        return out
