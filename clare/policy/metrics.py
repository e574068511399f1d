"""Episode metrics (thesis 4.7, figure 4.14): sub-task success rates, lengths, counters.

An episode ends at its first *full-task success* (the world's goal condition holds and every
robot's automaton is in an accepting state) or at the fixed horizon; a time-out is recorded as
truncated, never as a termination. For a continuing scenario (defending a flag never "ends")
success is judged at the horizon instead. Milestones count if they ever held before the
episode ended; counters (redundant switch presses, flag drops) are summed up to that point.
"""

from __future__ import annotations

import statistics
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np


def accepting_mask(num_states: int, accepting: Iterable[int]) -> np.ndarray:
    """``mask[q]``: state ``q`` is accepting. One entry more than there are states, False, so
    that a tracker's unknown state (index -1) never counts as accepting."""
    mask = np.zeros(num_states + 1, dtype=bool)
    mask[list(accepting)] = True
    return mask


def full_task_success(world: np.ndarray, states: np.ndarray, accepting: np.ndarray) -> np.ndarray:
    """Full-task success per environment (module docstring): the world's goal condition holds
    (``world[envs]``) *and* every robot's automaton is in an accepting state (``states[envs,
    robots]``, indices into ``accepting``, a mask from :func:`accepting_mask`)."""
    return np.asarray(world, dtype=bool) & accepting[states].all(axis=1)


@dataclass
class EpisodeBatch:
    """Accumulates one batch of parallel episodes."""

    n: int
    horizon: int
    continuing: bool = False
    ended: np.ndarray = field(init=False)
    length: np.ndarray = field(init=False)
    success: np.ndarray = field(init=False)
    milestones: dict[str, np.ndarray] = field(default_factory=dict)
    counts: dict[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.ended = np.zeros(self.n, dtype=bool)
        self.length = np.full(self.n, self.horizon, dtype=np.int64)
        self.success = np.zeros(self.n, dtype=bool)

    def update(self, t: int, full_success: np.ndarray, progress: dict[str, np.ndarray],
               counters: dict[str, np.ndarray]) -> None:
        """Record step ``t`` (1-based) of every still-running episode."""
        live = ~self.ended
        for name, val in progress.items():
            acc = self.milestones.setdefault(name, np.zeros(self.n, dtype=bool))
            acc |= live & val
        for name, val in counters.items():
            acc = self.counts.setdefault(name, np.zeros(self.n, dtype=np.int64))
            acc += np.where(live, val, 0).astype(np.int64)
        if self.continuing:
            if t >= self.horizon:
                self.success |= live & full_success
                self.ended[:] = True
            return
        newly = live & full_success
        self.success |= newly
        self.length[newly] = t
        self.ended |= newly
        if t >= self.horizon:
            self.ended[:] = True

    @property
    def all_ended(self) -> bool:
        return bool(self.ended.all())


def summarize(batches: list[EpisodeBatch]) -> dict[str, object]:
    """Rates and statistics over all episodes of all batches (JSON-ready)."""
    success = np.concatenate([b.success for b in batches])
    terminated = np.concatenate([b.success & (not b.continuing) for b in batches])
    length = np.concatenate([b.length for b in batches])
    n = int(success.size)
    out: dict[str, object] = {
        "episodes": n,
        "success_rate": float(success.mean()) if n else 0.0,
        "successes": int(success.sum()),
        "terminated": int(terminated.sum()),
        "truncated": int((~terminated).sum()),
        "length_mean": float(length.mean()) if n else 0.0,
        "length_median": float(statistics.median(length.tolist())) if n else 0.0,
        "length_success_median": (
            float(statistics.median(length[success].tolist())) if success.any() else None
        ),
    }
    names = sorted({k for b in batches for k in b.milestones})
    out["milestones"] = {
        k: float(np.concatenate([b.milestones.get(k, np.zeros(b.n, bool))
                                 for b in batches]).mean())
        for k in names
    }
    names = sorted({k for b in batches for k in b.counts})
    counts = {}
    for k in names:
        v = np.concatenate([b.counts.get(k, np.zeros(b.n, np.int64)) for b in batches])
        counts[k] = {"mean": float(v.mean()), "median": float(np.median(v)), "total": int(v.sum())}
    out["counters"] = counts
    return out
