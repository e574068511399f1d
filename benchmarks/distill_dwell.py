"""Long-dwell robustness of distilled trackers, side by side: what `clare verify`'s robustness
check measures, at a higher resolution (more words per start), beside the hidden state's
spread around each automaton state's centroid (docs/distill.md, *Holding a state*).

    python benchmarks/distill_dwell.py MODEL_DIR [MODEL_DIR ...] [--words 32] [--steps 10000]
        [--seed 11]

The check is `clare.verify.robustness.check` itself: from every start the verifier uses by
default (the initial state, each state's description; snapped as `Tracker.reset` runs them),
``--words`` coverage walks and as many dwell walks (runs of mean 200) of ``--steps`` steps, on a
seed that is not the verifier's (its default is 0). Per model and task: the words on which the
decoded state leaves the DFA's at some step, the starts with such a word, the earliest such
step, and, over ``--words`` further coverage walks per start, the spread (mean squared distance
of h to its spec state's centroid, weighted by visits) and the smallest distance between two
centroids.
With two or more models the ratios to the first are printed.
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import torch

from clare.distill import Tracker
from clare.verify import robustness
from clare.verify.pair import Pair
from clare.verify.sul import concat
from clare.verify.tracker import TrackerSUL
from clare.verify.walks import WalkSampler


def spread(pair: Pair, words: int, steps: int, rng: np.random.Generator) -> tuple[float, float]:
    """(visit-weighted mean squared distance of h to its spec state's centroid, the smallest
    distance between two centroids) over ``words`` coverage walks of ``steps`` steps from
    every start."""
    sampler, starts = WalkSampler(pair), pair.starts()
    w = np.concatenate([sampler.sample(words, steps, rng, pair.spec_state(s),
                                       min_length=steps)[0] for s in starts])
    h = concat(pair.sut, [pair.sut.initial(words, s) for s in starts])
    q = np.repeat([pair.spec_state(s) for s in starts], words).astype(np.int64)
    n = len(pair.spec.states)
    sums, counts, sq = None, torch.zeros(n, dtype=torch.double), torch.zeros(n, dtype=torch.double)
    for t in range(steps + 1):
        if t:
            h, q = pair.sut.step(h, w[:, t - 1]), pair.spec_sul.step(q, w[:, t - 1])
        hv, qt = h.reshape(len(q), -1).double(), torch.as_tensor(q)
        if sums is None:
            sums = torch.zeros(n, hv.shape[1], dtype=torch.double)
        sums.index_add_(0, qt, hv)
        counts += torch.bincount(qt, minlength=n).double()
        sq.index_add_(0, qt, (hv**2).sum(-1))
    seen = counts > 0
    c = sums[seen] / counts[seen, None]
    per = sq[seen] / counts[seen] - (c**2).sum(-1)  # E||h - c||^2 = E||h||^2 - ||c||^2
    gap = torch.cdist(c, c) + torch.eye(len(c), dtype=torch.double) * 1e9
    return float((per * counts[seen] / counts[seen].sum()).sum()), float(gap.min())


def measure(model: str, words: int, steps: int, seed: int) -> dict[str, dict[str, float]]:
    """Per task: `clare verify`'s robustness check at ``words`` walks of each kind per start
    (its own counts, read back per start) and the spread of the coverage walks."""
    tracker = Tracker.load(model)
    out = {}
    for a in tracker.automata():
        pair = Pair(a, TrackerSUL(tracker, a, snap=True))
        verdict = robustness.check(pair, steps=steps, words_per_start=words, seed=seed)
        per_start = verdict.counts["per_start"]
        total = verdict.counts["words"]
        failed = total - sum(p["words_agreeing"] for p in per_start)
        firsts = [p["first_divergence"] for p in per_start if p["first_divergence"] is not None]
        s, gap = spread(pair, words, steps, np.random.default_rng(seed))
        out[a.name] = {"words": total, "failed": failed,
                       "starts_failed": sum(not p["passed"] for p in per_start),
                       "earliest_first_step": min(firsts) if firsts else None,
                       "spread": round(s, 5), "min_centroid_gap": round(gap, 4)}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("models", nargs="+")
    ap.add_argument("--words", type=int, default=32)
    ap.add_argument("--steps", type=int, default=10_000)
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--json", default=None, help="write the figures here too")
    args = ap.parse_args()
    torch.set_num_threads(1)
    results = {m: measure(m, args.words, args.steps, args.seed) for m in args.models}
    base = results[args.models[0]]
    for m, per in results.items():
        for task, r in per.items():
            line = (f"{m} {task}: failed {r['failed']}/{r['words']} words from "
                    f"{r['starts_failed']} start(s), earliest at step "
                    f"{r['earliest_first_step']}, spread {r['spread']}, smallest centroid gap "
                    f"{r['min_centroid_gap']}")
            if m != args.models[0]:
                b = base[task]
                line += (f"; vs first: failed x{r['failed'] / max(b['failed'], 1):.2f}, spread "
                         f"x{r['spread'] / max(b['spread'], 1e-12):.3f}")
            print(line)
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"args": vars(args), "results": results}, f, indent=1)


if __name__ == "__main__":
    main()
