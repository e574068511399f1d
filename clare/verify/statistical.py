"""Statistical (PAC) check: N >= ln(1/delta) / epsilon words drawn from a stated distribution P.

If the system disagreed with the spec on a set of words of P-probability p > epsilon, N
independent draws would all miss it with probability (1 - p)^N < exp(-epsilon N) <= delta. So no
failure certifies: *under P, the disagreement probability is at most epsilon, with confidence
1 - delta* (the sample bound of Valiant 1984; Mayr & Yovine 2018 use it for RNN checking). P is the
coverage-biased walk distribution of :mod:`clare.verify.walks`, stratified evenly over the starts
(initial state, NL-initialised states): the bound then holds for the uniform mixture over starts.

P draws word lengths from a geometric distribution with a long tail (default mean 48, so words
run well past the 16- and 64-step walks distillation trains on) and, for half the words, repeats
the read events in runs (a robot's sensors report one situation for many steps); the defaults are
those of :mod:`clare.verify.settings`. The check goes on after a failure at one start, so every
start gets its own result (``counts["per_start"]``). A failure is shrunk by
:func:`clare.verify.shrink.shrink` to a locally minimal word.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np

from clare.errors import UsageError
from clare.verify import settings
from clare.verify.counterexample import Counterexample, Verdict
from clare.verify.pair import Pair
from clare.verify.shrink import shrink
from clare.verify.sul import Start
from clare.verify.walks import WalkSampler

__all__ = ["check", "counterexample", "sample_size", "shrink"]

def sample_size(epsilon: float, delta: float) -> int:
    """N = ceil(ln(1/delta) / epsilon): the words needed for an (epsilon, delta) certificate."""
    if not (0 < epsilon < 1 and 0 < delta < 1):
        raise UsageError(f"epsilon and delta must lie in (0, 1), got {epsilon} and {delta}")
    return math.ceil(math.log(1 / delta) / epsilon)


def check(
    pair: Pair,
    epsilon: float = settings.EPSILON,
    delta: float = settings.DELTA,
    max_length: int = settings.MAX_LENGTH,
    starts: Sequence[Start | None] | None = None,
    seed: int = settings.SEED,
    noise: float = settings.NOISE,
    batch: int = 8192,
    mean_length: float | None = settings.MEAN_LENGTH,
    run_fraction: float = settings.RUN_FRACTION,
    run_mean: float = settings.RUN_MEAN,
) -> Verdict:
    """Draw N = ceil(ln(1/delta)/epsilon) words from P and run them batched (module docstring).

    - ``pair``: the spec and the system (:class:`~clare.verify.pair.Pair`);
    - ``epsilon``, ``delta``: the bound and 1 - confidence of the certificate;
    - ``starts``: where words start (``None`` in the list: the initial state; a
      :class:`~clare.verify.sul.Start`: NL initialisation); default ``pair.starts()``, i.e. the
      initial state alone for a system without sentence input. N is split evenly over them;
    - ``mean_length``, ``max_length``: geometric lengths of this mean, cut at ``max_length``
      (``mean_length=None``: uniform on 1..max_length);
    - ``run_fraction``, ``run_mean``: the share of words in runs, and the runs' mean length;
    - ``noise``: probability of each event the spec does not read; ``seed``: the random stream;
      ``batch``: words run at once.

    Returns a :class:`Verdict` whose counterexample (confirmed) is the earliest over the starts,
    shrunk; ``counts["per_start"]`` has each start's words and the step of its first confirmed
    failure (before shrinking)."""
    starts = pair.starts() if starts is None else list(starts)
    n = sample_size(epsilon, delta)
    per_start = math.ceil(n / len(starts))
    sampler = WalkSampler(pair, noise=noise)
    rng = np.random.default_rng(seed)
    t0 = time.perf_counter()
    words_run = steps = unconfirmed = 0
    found: Counterexample | None = None
    results = []
    for start in starts:
        left, cex, drawn = per_start, None, 0
        while left > 0 and cex is None:
            b = min(batch, left)
            if mean_length is None:
                words, lengths = sampler.sample(b, max_length, rng, pair.spec_state(start))
            else:
                words, lengths = sampler.sample_mixed(b, rng, pair.spec_state(start),
                                                      mean_length, max_length, run_fraction,
                                                      run_mean)
            first, _, _ = pair.run(words, start, lengths)
            words_run += b
            drawn += b
            steps += int(lengths.sum())
            left -= b
            cex, u = pair.first_confirmed(words, first, start, "statistical")
            unconfirmed += u
        if cex is not None and (found is None or cex.step < found.step):
            found = cex
        results.append(_start_result(start, drawn, cex))
    if found is not None:  # only the reported one is shrunk
        found = shrink(pair, found)
    params = {
        "epsilon": epsilon,
        "delta": delta,
        "samples_required": per_start * len(starts),
        "mean_length": mean_length,
        "max_length": max_length,
        "run_fraction": run_fraction if mean_length is not None else 0.0,
        "run_mean": run_mean,
        "noise": noise,
        "seed": seed,
        "distribution": _describe(sampler, mean_length, max_length, run_fraction, run_mean)
        + f"; {per_start} words from each of {len(starts)} start(s)",
        "starts": [None if s is None else s.to_dict() for s in starts],
    }
    counts = {
        "words": words_run,
        "steps": steps,
        "unconfirmed": unconfirmed,
        "per_start": results,
        "seconds": round(time.perf_counter() - t0, 3),
    }
    return Verdict(
        method="statistical",
        parameters=params,
        counts=counts,
        counterexample=found,
        statement=(
            f"under P, the probability that a word is decoded wrongly at some step is at most "
            f"{epsilon:g}, with confidence {1 - delta:g} ({per_start * len(starts)} words drawn, "
            "none failed)"
        ),
    )


def _describe(sampler: WalkSampler, mean_length: float | None, max_length: int,
              run_fraction: float, run_mean: float) -> str:
    if mean_length is None:
        return sampler.describe(max_length)
    plain = sampler.describe(max_length, mean_length=mean_length)
    if run_mean <= 1 or run_fraction <= 0:
        return plain
    return f"{plain}; a share {run_fraction:g} of the words in runs (mean {run_mean:g})"


def _start_result(start: Start | None, words: int, cex: Counterexample | None) -> dict:
    """One start's line of ``counts["per_start"]``."""
    return {"start": None if start is None else start.to_dict(), "words": words,
            "passed": cex is None,
            "step": None if cex is None else cex.step}  # confirmed, before shrinking


def counterexample(pair: Pair, epsilon: float, delta: float, **kw) -> Counterexample | None:
    """The shrunk counterexample of a statistical check, or None."""
    return check(pair, epsilon, delta, **kw).counterexample
