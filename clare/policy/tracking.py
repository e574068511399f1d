"""The automaton layer in the loop: each robot tracks its task, batched over envs x robots.

Two interchangeable layers map a (B, n_scenario_events) bool array of event vectors to B
automaton state indices:

* :class:`DfaLayer`: the exact, verified DFA (``Automaton.batch_step``).
* :class:`TrackerLayer`: the distilled, sentence-conditioned GRU (``clare.distill.Tracker``,
  thesis 4.2 and 4.5), reset from the task's sentence; its decoded state names are mapped back
  to the automaton's states (a name the task does not have is reported as -1, "unknown").

Both check the event contract first: every event the task declares must be one the scenario
produces (:func:`event_columns`), so nothing is silently fed as zero.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from clare.automata.automaton import Automaton
from clare.errors import SimulationError, UsageError


def event_columns(wanted: Sequence[str], produced: Sequence[str], scenario: str,
                  task: str, optional: Sequence[str] = ()) -> np.ndarray:
    """Index into ``produced`` for each of ``wanted``; -1 (fed as false) only for events in
    ``optional`` (events of *other* tasks in a tracker's family). Raises SimulationError
    naming the missing events otherwise."""
    index = {e: i for i, e in enumerate(produced)}
    missing = [e for e in wanted if e not in index and e not in optional]
    if missing:
        raise SimulationError(
            f"task {task!r} uses events {missing} that scenario {scenario!r} does not produce",
            hint=f"{scenario} produces {list(produced)}",
        )
    return np.array([index.get(e, -1) for e in wanted], dtype=np.int64)


def _select(events: np.ndarray, cols: np.ndarray) -> np.ndarray:
    out = np.zeros((events.shape[0], len(cols)), dtype=bool)
    ok = cols >= 0
    out[:, ok] = events[:, cols[ok]]
    return out


class DfaLayer:
    """Exact automaton tracking."""

    kind = "dfa"

    def __init__(self, automaton: Automaton, produced: Sequence[str], scenario: str) -> None:
        self.automaton = automaton
        self.cols = event_columns(automaton.events, produced, scenario, automaton.name)
        self.q = np.zeros(0, dtype=np.int64)

    def reset(self, batch: int) -> np.ndarray:
        self.q = np.full(batch, self.automaton.initial, dtype=np.int64)
        return self.q

    def step(self, events: np.ndarray) -> np.ndarray:
        self.q = np.asarray(self.automaton.batch_step(self.q, _select(events, self.cols)),
                            dtype=np.int64)
        return self.q


class TrackerLayer:
    """Distilled-tracker tracking: ``tracker.reset(task sentence)`` then ``tracker.step``."""

    kind = "tracker"

    def __init__(self, tracker, automaton: Automaton, produced: Sequence[str],
                 scenario: str, instruction: str | None = None) -> None:
        self.tracker = tracker
        self.automaton = automaton
        #: the sentence the robots are given (default: the task's own TASK sentence)
        self.instruction = instruction or automaton.task
        family = tracker.family
        fam_events = tuple(_get(family, "events"))
        missing = [e for e in automaton.events if e not in fam_events]
        if missing:
            raise SimulationError(
                f"the tracker's family does not know events {missing} of task "
                f"{automaton.name!r}",
                hint="distil a model whose family includes this task",
            )
        other = [e for e in fam_events if e not in automaton.events]
        event_columns(automaton.events, produced, scenario, automaton.name)
        self.cols = event_columns(fam_events, produced, scenario, automaton.name,
                                  optional=other)
        names = list(_get(family, "states"))
        self.to_automaton = np.array(
            [automaton._state_index.get(s, -1) for s in names], dtype=np.int64
        )
        self.unknown_steps = 0
        #: the tracker's hidden states [B, d] after the last reset/step (a learned policy's h)
        self.h = None

    def reset(self, batch: int) -> np.ndarray:
        """Start every robot from the task's sentence (h0 = 0: the initial state, thesis 4.5);
        the tracker's own decoded start state is used, not the automaton's. Steps run raw
        (:mod:`clare.distill.stepping`): the learned policies are trained on the raw hidden
        state (``SubtaskEnv`` steps the network itself), and a snapped one is an input they never
        saw."""
        state_idx, _probs, self.h = self.tracker.reset(self.instruction, batch=batch,
                                                       step_snap=False)
        q = self._map(state_idx, batch)
        self.unknown_steps = 0  # counted over steps only
        return q

    def step(self, events: np.ndarray) -> np.ndarray:
        state_idx, _probs, self.h = self.tracker.step(_select(events, self.cols))
        return self._map(state_idx, events.shape[0])

    def _map(self, state_idx, batch: int) -> np.ndarray:
        if hasattr(state_idx, "detach"):
            state_idx = state_idx.detach().cpu().numpy()
        idx = np.asarray(state_idx, dtype=np.int64).reshape(-1)
        if idx.shape[0] == 1 and batch > 1:
            idx = np.repeat(idx, batch)
        q = self.to_automaton[idx]
        self.unknown_steps += int((q < 0).sum())
        return q


def _get(obj, name: str):
    return obj[name] if isinstance(obj, dict) else getattr(obj, name)


def load_tracker(model_dir: str):
    """``clare.distill.Tracker.load(model_dir)`` with clear errors when it cannot be had."""
    try:
        from clare.distill.tracker import Tracker
    except ImportError as err:
        raise SimulationError(
            "the distilled tracker is not available (clare.distill has no Tracker)",
            hint="use --dfa, or install a clare with distillation",
        ) from err
    from pathlib import Path

    if not Path(model_dir).is_dir():
        raise UsageError(f"no model directory {model_dir!r}",
                              hint="train one with `clare distill`")
    return Tracker.load(model_dir)
