"""What distillation returns, as typed values: the held-out figures of each split, the run's
steps and stop reason, the counterexample-guided refinement rounds, and the training curve.

A model directory's ``model.json`` holds them as JSON (written by :mod:`.runner`);
:meth:`DistillMetrics.from_meta` is the one place that reads those keys, so the stages after
distillation (the pipeline, the report) read fields, not nested dicts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class SplitMetrics:
    """One held-out split's figures (:func:`clare.distill.train.evaluate_split`)."""

    loss: float
    state_acc: float
    task_acc: float
    walk_acc: float
    start_acc: float
    steps: int
    walks: int

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> SplitMetrics:
        nan = float("nan")
        return cls(float(d.get("loss", nan)), float(d.get("state_acc", nan)),
                   float(d.get("task_acc", nan)), float(d.get("walk_acc", nan)),
                   float(d.get("start_acc", nan)), int(d.get("steps", 0)),
                   int(d.get("walks", 0)))


MISSING = SplitMetrics(*(math.nan,) * 5, 0, 0)


@dataclass(frozen=True)
class EvalPoint:
    """One evaluation of the training curve."""

    step: int
    train_loss: float
    splits: dict[str, SplitMetrics]

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> EvalPoint:
        splits = {k: SplitMetrics.from_dict(v) for k, v in d.items() if isinstance(v, dict)}
        loss = d.get("train_loss")
        return cls(int(d["step"]), math.nan if loss is None else float(loss), splits)


@dataclass(frozen=True)
class RefineRound:
    """One check of refinement: how many words failed, and how many walks were then added."""

    round: int
    failing_words: int
    added_walks: int = 0
    reverted: bool = False
    stopped: str = ""

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> RefineRound:
        return cls(int(d["round"]), int(d["failing_words"]), int(d.get("added_walks", 0)),
                   "reverted" in d, str(d.get("stopped", "")))


@dataclass(frozen=True)
class RefineSummary:
    """The refinement loop's record: its rounds, the walks added, whether the last check passed."""

    rounds: tuple[RefineRound, ...]
    added_walks: int
    passed: bool

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> RefineSummary:
        return cls(tuple(RefineRound.from_dict(r) for r in d["rounds"]), int(d["added_walks"]),
                   bool(d["passed"]))

    def describe(self) -> str:
        counts = " -> ".join(str(r.failing_words) for r in self.rounds)
        return (f"failing words per round {counts}, {self.added_walks} walks added"
                f" ({'none left' if self.passed else 'some left'})")


@dataclass(frozen=True)
class DistillMetrics:
    """A distilled model's figures: the final held-out splits, the run, refinement, the curve."""

    final: dict[str, SplitMetrics]
    steps: int
    best_step: int
    train_seconds: float
    stopped: str
    refine: RefineSummary | None
    history: tuple[EvalPoint, ...]

    @property
    def val(self) -> SplitMetrics:
        """The held-out walks (``val``): the split model selection uses."""
        return self.final.get("val", MISSING)

    @classmethod
    def from_meta(cls, meta: dict[str, Any]) -> DistillMetrics:
        """From a model's metadata (``model.json``, :attr:`Tracker.meta`)."""
        m = meta.get("metrics") or {}
        ref = meta.get("refine")
        return cls(
            final={k: SplitMetrics.from_dict(v) for k, v in (m.get("final") or {}).items()},
            steps=int(m.get("steps", 0)), best_step=int(m.get("best_step", -1)),
            train_seconds=float(m.get("train_seconds", 0.0)), stopped=str(m.get("stopped", "")),
            refine=RefineSummary.from_dict(ref) if ref else None,
            history=tuple(EvalPoint.from_dict(h) for h in meta.get("history") or ()),
        )

    def describe(self) -> str:
        """One line: steps, held-out state and walk accuracy, refinement."""
        v = self.val
        text = (f"{self.steps} steps, val state accuracy {v.state_acc:.4f}, walk accuracy "
                f"{v.walk_acc:.4f}")
        return text + (f"; refinement: {self.refine.describe()}" if self.refine else "")
