"""The stated distribution P of the statistical and robustness checks: least-used-transition
walks on the spec, :class:`clare.automata.walks.LeastUsedWalks` (its docstring states P), over
the system's event order (the events the spec does not read are noise)."""

from __future__ import annotations

from clare.automata.walks import LeastUsedWalks
from clare.verify.pair import Pair


class WalkSampler(LeastUsedWalks):
    """Draws words from P for one :class:`Pair`: walks on ``pair.spec`` over ``pair.events``."""

    def __init__(self, pair: Pair, noise: float = 0.5) -> None:
        super().__init__(pair.spec, pair.events, noise)
        self.pair = pair
