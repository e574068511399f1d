"""The distilled tracker of :mod:`clare.distill` as a system under test, bound to one task.

The decoded output is the state head's argmax over the family's union of state names; when the
task head names another task than the one checked, the output is ``<task NAME>`` instead, so a
tracker that confuses tasks disagrees with the spec even where the state names coincide.
A counterexample is confirmed through the tracker's high-level API (``reset``/``step``), a code
path independent of the batched one the checkers use.

``snap``: a sentence start is checked the way ``Tracker.reset(snap=True)`` runs it: the sentence
is decoded, and the run goes on from the decoded state's canonical start; a sentence that decodes
to another state (or task) fails at step 0. Without it the run goes on from the sentence's own
hidden state (*raw*).

``step_snap``: every step snaps to the canonical state of the state it decodes to, as
``Tracker.step`` does after ``reset(step_snap=True)`` (:mod:`clare.distill.stepping`); such a
system is a finite machine, which :mod:`clare.verify.closure` checks completely.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from clare.automata.automaton import Automaton
from clare.errors import VerificationError
from clare.verify.sul import Start, TorchSUL, _threads


class TrackerSUL(TorchSUL):
    """``tracker`` (a ``clare.distill.Tracker``) on the task of ``automaton`` (by name)."""

    def __init__(self, tracker: Any, automaton: Automaton, task_text: str | None = None,
                 chunk: int = 65536, snap: bool = False, step_snap: bool = False) -> None:
        if automaton.name not in tracker.tasks:
            raise VerificationError(
                f"the tracker knows the tasks {list(tracker.tasks)}, not {automaton.name!r}"
            )
        self.tracker = tracker
        self.automaton = automaton
        self.task_text = task_text or automaton.task
        self.snap = snap
        #: the hidden states reachable by a step are the task's canonical ones (closure check)
        self.step_snap = step_snap
        bound = tracker.bind(self.task_text, automaton.name, snap=snap, step_snap=step_snap)
        super().__init__(
            bound,
            tracker.events,
            tuple(tracker.states) + tuple(f"<task {t}>" for t in tracker.tasks),
            {s.name: s.description for s in automaton.states},
            chunk,
            sentences=True,
        )
        self.task_index = bound.task_index

    def canonical_states(self) -> tuple[tuple[str, ...], torch.Tensor]:
        """The task's states and their canonical hidden states ``[K, d]``: what a snapped step
        lands on (:mod:`clare.verify.closure`)."""
        table, mask = self.tracker.canonical_table(self.task_index)
        names = tuple(n for n, m in zip(self.tracker.states, mask.tolist(), strict=True) if m)
        return names, table[mask]

    def canonical_index(self, h: torch.Tensor) -> np.ndarray:
        """Each row's index in :meth:`canonical_states` (exactly equal), -1 for none."""
        _, canon = self.canonical_states()
        same = (h[:, None, :] == canon[None]).all(-1)
        return np.where(same.any(1).numpy(), same.float().argmax(1).numpy(), -1)

    def output(self, h: Any) -> np.ndarray:
        with torch.no_grad(), _threads(len(h)):
            out = self.model.decode_outputs(h)
        return self._combine(out.state.numpy(), out.task.numpy())

    def _combine(self, state: np.ndarray, task: np.ndarray) -> np.ndarray:
        state, task = np.asarray(state, np.int64), np.asarray(task, np.int64)
        return np.where(task == self.task_index, state, len(self.tracker.states) + task)

    def run_alone(self, word: np.ndarray, start: Start | None) -> list[int]:
        """The word through ``Tracker.reset``/``Tracker.step`` (batch 1)."""
        init = None
        if start is not None:
            init = start.sentence or self.descriptions[start.state]
        from clare.distill.tracker import StartRefused

        try:
            _, _, h = self.tracker.reset(self.task_text, init, batch=1, snap=self.snap,
                                         step_snap=self.step_snap)
        except StartRefused:  # decodes to a state of no task it names: run it raw, as checked
            _, _, h = self.tracker.reset(self.task_text, init, batch=1, snap=False,
                                         step_snap=self.step_snap)
        outputs = [self._decoded(h)]
        for v in word:
            _, _, h = self.tracker.step(np.asarray(v, dtype=bool)[None, :])
            outputs.append(self._decoded(h))
        return outputs

    def _decoded(self, h: Any) -> int:
        out = self.tracker.outputs(h)
        return int(self._combine(out.state.numpy(), out.task.numpy())[0])
