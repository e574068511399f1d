"""The learned policy's bounded action scale (torch-free: the exported graph and clare.runtime
compute it too).

The actor's TanhNormal scale is ``min + (max - min) sigmoid(raw + shift)``, ``shift`` chosen so
that a fresh head (raw = 0) starts where the unbounded ``softplus(raw) + min`` started
(log 2 + min). Unbounded, the scale grew to 2-15 in 670k frames of four flags
(docs/benchmarks.md, *fourth round*): the samples went bang-bang at +-1, far from the
deterministic tanh(loc) that runs, and the PPO ratios on them fragile.
"""

from __future__ import annotations

import math

INITIAL = math.log(2)  # softplus(0): the scale a fresh head starts at (plus min)


def shift(min_scale: float, max_scale: float) -> float:
    """The sigmoid's shift that puts ``raw = 0`` at ``INITIAL + min_scale``."""
    return math.log(INITIAL / (max_scale - min_scale - INITIAL))
