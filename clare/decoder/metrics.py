"""What D_phi gets right on a split, beside the 'predict the training mean / majority' baseline.

- **centroid error** (cells): the distance between the centroid of the ``m`` most probable
  predicted cells (``m`` the true ROI's size) and the true ROI's centroid; median and mean.
- **top-m IoU**: intersection over union of those ``m`` cells and the true ROI; mean.
- **colour, count, confidence accuracy**: argmax of each head.

The baseline predicts, for every sentence, the training set's mean ROI grid (its top-m cells)
and the training set's most frequent colour, count and confidence.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from clare.decoder.data import Targets
from clare.explore.labels import GRID

#: The issue's targets (held-out split): centroid median <= 1 cell, colour and count >= 98%,
#: confidence >= 95%.
TARGETS = {"centroid_median": 1.0, "colour_acc": 0.98, "count_acc": 0.98,
           "confidence_acc": 0.95}


@dataclass(frozen=True)
class Scores:
    n: int
    centroid_median: float
    centroid_mean: float
    iou_mean: float
    colour_acc: float
    count_acc: float
    confidence_acc: float

    def to_dict(self) -> dict:
        return asdict(self)

    def misses(self) -> list[str]:
        """The targets of :data:`TARGETS` these scores do not meet."""
        out = []
        if self.centroid_median > TARGETS["centroid_median"]:
            out.append("centroid_median")
        out += [k for k in ("colour_acc", "count_acc", "confidence_acc")
                if getattr(self, k) < TARGETS[k]]
        return out


_RC = np.stack(np.divmod(np.arange(GRID * GRID), GRID), axis=1).astype(np.float64)


def top_m(prob: np.ndarray, m: np.ndarray) -> np.ndarray:
    """Boolean ``[N, 100]``: each row's ``m[i]`` most probable cells (ties by index)."""
    order = np.argsort(-prob, axis=1, kind="stable")
    out = np.zeros(prob.shape, dtype=bool)
    for i, k in enumerate(m):
        out[i, order[i, :int(k)]] = True
    return out


def centroids(mask: np.ndarray) -> np.ndarray:
    """``[N, 2]`` (row, column) centroids of boolean ``[N, 100]`` masks."""
    w = mask.astype(np.float64)
    return (w @ _RC) / np.maximum(w.sum(axis=1, keepdims=True), 1.0)


def score(roi_prob: np.ndarray, conf: np.ndarray, colour: np.ndarray, count: np.ndarray,
          truth: Targets) -> Scores:
    """Scores of predictions (ROI probabilities ``[N, 100]``, class indices ``[N]``)."""
    true = truth.roi > 0.5
    m = true.sum(axis=1)
    pred = top_m(roi_prob, m)
    err = np.linalg.norm(centroids(pred) - centroids(true), axis=1)
    inter = (pred & true).sum(axis=1)
    union = (pred | true).sum(axis=1)
    return Scores(len(truth), float(np.median(err)), float(err.mean()),
                  float((inter / union).mean()),
                  float((colour == truth.colour).mean()), float((count == truth.count).mean()),
                  float((conf == truth.confidence).mean()))


@dataclass(frozen=True)
class Baseline:
    """The 'training mean / majority' predictor: the mean ROI grid and the majority classes."""

    roi_mean: tuple[float, ...]
    confidence: int
    colour: int
    count: int

    def to_dict(self) -> dict:
        return {"roi_mean": [round(x, 6) for x in self.roi_mean], "confidence": self.confidence,
                "colour": self.colour, "count": self.count}

    @classmethod
    def from_dict(cls, d: dict) -> Baseline:
        return cls(tuple(float(x) for x in d["roi_mean"]), int(d["confidence"]),
                   int(d["colour"]), int(d["count"]))

    def scores(self, test: Targets) -> Scores:
        n = len(test)
        mean = np.broadcast_to(np.asarray(self.roi_mean), (n, GRID * GRID))
        return score(np.asarray(mean), np.full(n, self.confidence), np.full(n, self.colour),
                     np.full(n, self.count), test)


def fit_baseline(train: Targets) -> Baseline:
    """The baseline fitted on the training targets."""
    def major(x: np.ndarray, k: int) -> int:
        return int(np.bincount(x, minlength=k).argmax())

    return Baseline(tuple(float(x) for x in train.roi.mean(axis=0)), major(train.confidence, 3),
                    major(train.colour, 5), major(train.count, 5))


def baseline(train: Targets, test: Targets) -> Scores:
    """The baseline's scores on ``test`` (fitted on ``train``)."""
    return fit_baseline(train).scores(test)
