"""The default verification suite, defined once: every entry point (``clare.verify.check``, the
``clare_check`` fixture, ``clare verify``, the pipeline's verify stage, and each checker's own
function) takes its defaults from here.

The defaults are sized to catch the classic flaw of a recurrent tracker, drift on inputs longer
than it was trained on (distillation's walks are 16 steps, its long walks 64):

- exhaustive: every class word up to depth 6;
- statistical: words of *geometric* length, mean 48 (a quarter of them past 64, one in 80 past
  200), half of them in *runs* (each step's read events repeated with probability 7/8, the unread
  ones redrawn: a robot's sensors report the same situation for many steps);
- robustness: from every start, 4 coverage walks of 10^4 steps and 4 *dwell* walks of 10^4 steps
  whose runs last 200 steps on average (dwells of hundreds of steps in one state);
- extraction: the W-method for 3 extra states, then 256 statistical words from every state's
  access word (deep enough to refute a hypothesis that only holds on short words);
- closure, for a tracker whose steps snap (:mod:`clare.distill.stepping`): every reachable
  canonical state stepped with all 2^n event vectors, a proof for words of every length.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace
from typing import Any

from clare.errors import UsageError

DEPTH = 6
EPSILON = 1e-3
DELTA = 1e-3
#: statistical words: geometric lengths of this mean, capped at MAX_LENGTH
MEAN_LENGTH = 48.0
MAX_LENGTH = 512
#: fraction of statistical words drawn in runs, and the runs' mean length
RUN_FRACTION = 0.5
RUN_MEAN = 8.0
ROBUSTNESS_STEPS = 10_000
#: robustness words per start and kind (coverage walks, dwell walks)
ROBUSTNESS_WORDS = 4
DWELL_MEAN = 200.0
EXTRA_STATES = 3
#: statistical words run by extraction's conformance test from every state's access word
CONFORMANCE_WORDS = 256
SEED = 0
NOISE = 0.5
#: closure (a tracker whose steps snap) steps every state with all 2^n event vectors, n <= this
CLOSURE_MAX_EVENTS = 16


@dataclass(frozen=True)
class SuiteConfig:
    """What the suite runs (module docstring). ``None`` for a method's main parameter skips it."""

    depth: int | None = DEPTH
    epsilon: float | None = EPSILON
    delta: float = DELTA
    mean_length: float | None = MEAN_LENGTH
    max_length: int = MAX_LENGTH
    run_fraction: float = RUN_FRACTION
    run_mean: float = RUN_MEAN
    extract: bool = False
    robustness_steps: int | None = ROBUSTNESS_STEPS
    robustness_words: int = ROBUSTNESS_WORDS
    dwell_mean: float | None = DWELL_MEAN
    extra_states: int = EXTRA_STATES
    conformance_words: int = CONFORMANCE_WORDS
    seed: int = SEED
    noise: float = NOISE
    #: run :mod:`clare.verify.closure` where it applies (a system whose steps snap)
    closure: bool = True

    def __post_init__(self) -> None:
        bad = []
        if self.depth is not None and self.depth < 0:
            bad.append("depth >= 0")
        if self.epsilon is not None and not 0 < self.epsilon < 1:
            bad.append("0 < epsilon < 1")
        if not 0 < self.delta < 1:
            bad.append("0 < delta < 1")
        if self.mean_length is not None and self.mean_length < 1:
            bad.append("mean_length >= 1 (or None: uniform lengths)")
        if self.max_length < 1 or self.run_mean < 1 or (
                self.dwell_mean is not None and self.dwell_mean < 1):
            bad.append("max_length, run_mean, dwell_mean >= 1")
        if not 0 <= self.run_fraction <= 1 or not 0 <= self.noise <= 1:
            bad.append("run_fraction and noise in [0, 1]")
        if self.robustness_steps is not None and self.robustness_steps < 0:
            bad.append("robustness_steps >= 0")
        if self.robustness_words < 1 or self.extra_states < 0 or self.conformance_words < 0:
            bad.append("robustness_words >= 1, extra_states and conformance_words >= 0")
        if bad:
            raise UsageError("bad verification settings: need " + ", ".join(bad))

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def updated(self, **settings: Any) -> SuiteConfig:
        """A copy with ``settings`` changed; an unknown name is a :class:`UsageError`."""
        names = {f.name for f in fields(self)}
        unknown = sorted(set(settings) - names)
        if unknown:
            raise UsageError(f"unknown verification setting(s) {unknown}",
                             hint=f"the settings are {sorted(names)}")
        return replace(self, **settings)


#: The default suite.
DEFAULTS = SuiteConfig()
