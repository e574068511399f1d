"""D_phi's predictions: probabilities per head, and one sentence's readable prediction."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from clare.decoder.data import Targets
from clare.decoder.metrics import Scores, score
from clare.decoder.model import DPhi
from clare.explore.labels import COLOURS, CONFIDENCES, COUNTS, GRID


@torch.no_grad()
def probabilities(model: DPhi, embeddings: np.ndarray) -> dict[str, np.ndarray]:
    """Sigmoid of the ROI logits ``[N, 100]`` and softmax of each categorical head."""
    model.eval()
    out = model(torch.from_numpy(np.asarray(embeddings, dtype=np.float32)))
    return {"roi": torch.sigmoid(out["roi"]).numpy(),
            **{k: torch.softmax(out[k], dim=-1).numpy()
               for k in ("confidence", "colour", "count")}}


def evaluate(model: DPhi, embeddings: np.ndarray, truth: Targets) -> Scores:
    p = probabilities(model, embeddings)
    return score(p["roi"], p["confidence"].argmax(1), p["colour"].argmax(1),
                 p["count"].argmax(1), truth)


@dataclass(frozen=True)
class Prediction:
    """One sentence decoded: the ROI probabilities and each head's class and probability."""

    roi: np.ndarray
    colour: str
    colour_p: float
    count: int
    count_p: float
    confidence: str
    confidence_p: float

    @property
    def grid(self) -> np.ndarray:
        return self.roi.reshape(GRID, GRID)

    def to_dict(self) -> dict:
        return {"roi": np.round(self.grid, 3).tolist(), "colour": self.colour,
                "colour_p": self.colour_p, "count": self.count, "count_p": self.count_p,
                "confidence": self.confidence, "confidence_p": self.confidence_p}


def predict_one(model: DPhi, embedding: np.ndarray) -> Prediction:
    p = probabilities(model, np.asarray(embedding).reshape(1, -1))
    c, n, q = (int(p[k][0].argmax()) for k in ("colour", "count", "confidence"))
    return Prediction(p["roi"][0], COLOURS[c], float(p["colour"][0, c]), COUNTS[n],
                      float(p["count"][0, n]), CONFIDENCES[q], float(p["confidence"][0, q]))
