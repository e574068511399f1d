"""Robustness: long runs (10^4 steps by default) to catch drift of the hidden state h, from the
initial state and from natural-language initialisation with sentences read from a file.

A GRU can follow its automaton on the short walks it was trained on and still drift on long ones;
the run records the norm of h along the way (first, largest, last) next to the first divergence.
Two kinds of walk from every start: coverage walks (every transition early and often) and *dwell*
walks, whose read events repeat in runs of geometric length (mean 200 by default, unread events
redrawn at every step): a robot sees one situation for hundreds of steps, and a tracker that only
learned short dwells drifts there. The paraphrase sentences test NL initialisation (thesis 4.5:
h0 = g0 of any description of a sub-task, not only the one trained on). Every counterexample is
shrunk (:func:`clare.verify.shrink.shrink`), however late it diverged.
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from clare.errors import UsageError
from clare.verify import settings
from clare.verify.counterexample import Counterexample, Verdict
from clare.verify.pair import Pair, nl_starts
from clare.verify.shrink import shrink
from clare.verify.sul import Start, concat
from clare.verify.walks import WalkSampler


def load_sentences(path: str | Path) -> dict[str, list[str]]:
    """Sentences per state from a file: a JSON object ``{state: [sentence, ...]}``, or text lines
    ``state: sentence`` (blank lines and ``#`` comments skipped)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise UsageError(f"{path}: cannot read sentences file ({err.strerror})") from None
    if text.lstrip().startswith("{"):
        try:
            data = json.loads(text)
        except json.JSONDecodeError as err:
            raise UsageError(f"{path}:{err.lineno}:{err.colno}: invalid JSON: {err.msg}") from None
        if not isinstance(data, dict) or not all(
            isinstance(v, list) and all(isinstance(s, str) for s in v) for v in data.values()
        ):
            raise UsageError(f"{path}: expected an object mapping state names to lists of strings")
        return {str(k): list(v) for k, v in data.items()}
    out: dict[str, list[str]] = {}
    for n, line in enumerate(text.splitlines(), 1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        state, sep, sentence = line.partition(":")
        if not sep or not state.strip() or not sentence.strip():
            raise UsageError(
                f"{path}:{n}:1: expected 'state: sentence'", hint="or give a JSON object"
            )
        out.setdefault(state.strip(), []).append(sentence.strip())
    return out


def _norms(h) -> np.ndarray | None:
    try:
        import torch

        if isinstance(h, torch.Tensor) and h.is_floating_point():
            return h.reshape(h.shape[0], -1).norm(dim=1).numpy()
    except ImportError:  # pragma: no cover - torch is a dependency
        pass
    return None


def check(
    pair: Pair,
    steps: int = settings.ROBUSTNESS_STEPS,
    words_per_start: int = settings.ROBUSTNESS_WORDS,
    starts: Sequence[Start | None] | None = None,
    seed: int = settings.SEED,
    noise: float = settings.NOISE,
    dwell_mean: float | None = settings.DWELL_MEAN,
) -> Verdict:
    """Walks of exactly ``steps`` steps from every start, all in one batch.

    - ``words_per_start``: coverage walks per start, and as many dwell walks (runs of mean
      ``dwell_mean``; ``None`` or 1: none);
    - ``starts``: ``None`` in the list is the initial state, a :class:`~clare.verify.sul.Start`
      NL initialisation; default ``pair.starts()``;
    - ``noise``: probability of each event the spec does not read; ``seed``: the random stream.

    The counterexample is the earliest over the starts, shrunk; ``counts["per_start"]`` has each
    start's result (the step of its confirmed divergence, before shrinking)."""
    starts = pair.starts() if starts is None else list(starts)
    sampler = WalkSampler(pair, noise=noise)
    rng = np.random.default_rng(seed)
    t0 = time.perf_counter()
    dwell = dwell_mean is not None and dwell_mean > 1
    k = words_per_start * (2 if dwell else 1)
    # every start's walks in one batch: rows [i*k, (i+1)*k) belong to starts[i]
    parts = []
    for s in starts:
        q0 = pair.spec_state(s)
        parts.append(sampler.sample(words_per_start, steps, rng, q0, min_length=steps)[0])
        if dwell:
            parts.append(sampler.sample(words_per_start, steps, rng, q0, min_length=steps,
                                        run_mean=float(dwell_mean))[0])
    words = np.concatenate(parts)
    h = concat(pair.sut, [pair.sut.initial(k, s) for s in starts])
    q = np.repeat([pair.spec_state(s) for s in starts], k).astype(np.int64)
    first = np.full(len(q), -1, dtype=np.int64)
    norms = {"first": 0.0, "max": 0.0, "last": 0.0}
    for t in range(steps + 1):
        if t > 0:
            h = pair.sut.step(h, words[:, t - 1])
            q = pair.spec_sul.step(q, words[:, t - 1])
        bad = (pair.label_map[q] != pair.sut.output(h)) & (first < 0)
        first[bad] = t
        n = _norms(h)
        if n is not None:
            top = float(n.max())
            norms["max"] = max(norms["max"], top)
            if t == 0:
                norms["first"] = top
            if t == steps:
                norms["last"] = top
    best: Counterexample | None = None
    unconfirmed = 0
    per_start = []
    for i, start in enumerate(starts):
        rows = slice(i * k, (i + 1) * k)
        f = first[rows]
        cex, u = pair.first_confirmed(words[rows], f, start, "robustness")
        unconfirmed += u
        found_at = int(f[f >= 0].min()) if (f >= 0).any() else None
        per_start.append({
            "start": None if start is None else start.to_dict(),
            "words_agreeing": int((f < 0).sum()),
            "first_divergence": found_at,
            "passed": cex is None,
            "step": None if cex is None else cex.step,  # confirmed, before shrinking
        })
        if cex is not None and (best is None or cex.step < best.step):
            best = cex
    if best is not None:  # only the reported one: a shrink of a long word takes seconds
        best = shrink(pair, best)
    counts = {
        "words": k * len(starts),
        "steps": k * len(starts) * steps,
        "unconfirmed": unconfirmed,
        "h_norm": {key: round(v, 4) for key, v in norms.items()},
        "per_start": per_start,
        "seconds": round(time.perf_counter() - t0, 3),
    }
    kinds = f"{words_per_start} coverage walks" + (
        f" and {words_per_start} dwell walks (runs of mean {dwell_mean:g})" if dwell else "")
    return Verdict(
        method="robustness",
        parameters={"steps": steps, "words_per_start": words_per_start, "seed": seed,
                    "noise": noise, "dwell_mean": dwell_mean if dwell else None,
                    "distribution": sampler.describe(steps, steps) + (
                        f"; as many again in runs of geometric length, mean {dwell_mean:g}"
                        if dwell else ""),
                    "starts": [None if s is None else s.to_dict() for s in starts]},
        counts=counts,
        counterexample=best,
        statement=(
            f"{kinds} of {steps} steps from each of {len(starts)} start(s) are decoded as the "
            "spec's state at every step"
        ),
    )


def starts_from_file(pair: Pair, path: str | Path) -> list[Start | None]:
    """The initial state plus one start per sentence of the file (states of this spec only)."""
    sentences = load_sentences(path)
    known = {s.name for s in pair.spec.states}
    return nl_starts(pair.spec, {k: v for k, v in sentences.items() if k in known})
