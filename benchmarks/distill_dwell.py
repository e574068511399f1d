"""Long-dwell robustness of distilled trackers, side by side: what `clare verify`'s robustness
check measures, at a higher resolution (more words per start), beside the hidden state's
spread around each automaton state's centroid (docs/distill.md, *Holding a state*).

    python benchmarks/distill_dwell.py MODEL_DIR [MODEL_DIR ...] [--words 32] [--steps 10000]
        [--seed 11]

From every start the verifier uses by default (the initial state, each state's description;
snapped as `Tracker.reset` runs them), ``--words`` coverage walks and as many dwell walks (runs
of mean 200) of ``--steps`` steps, on a seed that is not the verifier's (its default is 0).
Per model and task: the share of words on which the decoded state leaves the DFA's at some
step, the median first step of those, and, over the coverage walks, the spread (mean squared
distance of h to its state's centroid) and the smallest distance between two centroids.
With two or more models the ratios to the first are printed.
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import torch

from clare.distill import Tracker
from clare.verify import settings
from clare.verify.pair import Pair
from clare.verify.sul import concat
from clare.verify.tracker import TrackerSUL
from clare.verify.walks import WalkSampler


def measure(model: str, words: int, steps: int, seed: int) -> dict[str, dict[str, float]]:
    tracker = Tracker.load(model)
    out = {}
    for a in tracker.automata():
        pair = Pair(a, TrackerSUL(tracker, a, snap=True))
        sampler = WalkSampler(pair)
        rng = np.random.default_rng(seed)
        starts = pair.starts()
        parts, q0 = [], []
        for s in starts:
            q = pair.spec_state(s)
            for run_mean in (None, settings.DWELL_MEAN):
                kw = {} if run_mean is None else {"run_mean": run_mean}
                parts.append(sampler.sample(words, steps, rng, q, min_length=steps, **kw)[0])
                q0 += [q] * words
        w = np.concatenate(parts)
        coverage = np.tile(np.repeat([True, False], words), len(starts))
        h = concat(pair.sut, [pair.sut.initial(2 * words, s) for s in starts])
        q = np.asarray(q0, dtype=np.int64)
        first = np.full(len(q), -1, dtype=np.int64)
        d = None
        sums = counts = sq = None
        for t in range(steps + 1):
            if t:
                h = pair.sut.step(h, w[:, t - 1])
                q = pair.spec_sul.step(q, w[:, t - 1])
            bad = (pair.label_map[q] != pair.sut.output(h)) & (first < 0)
            first[bad] = t
            hv = h.reshape(len(q), -1).double()[torch.as_tensor(coverage)]
            qc = torch.as_tensor(q[coverage])
            if d is None:
                d = hv.shape[1]
                n = len(a.states)
                sums, counts, sq = torch.zeros(n, d, dtype=torch.double), torch.zeros(n), \
                    torch.zeros(n, dtype=torch.double)
            sums.index_add_(0, qc, hv)
            counts += torch.bincount(qc, minlength=len(counts)).float()
            sq.index_add_(0, qc, (hv**2).sum(-1))
        seen = counts > 0
        c = sums[seen] / counts[seen, None].double()
        # E||h - c||^2 = E||h||^2 - ||c||^2, per state, weighted by visits
        spread = (sq[seen] / counts[seen].double() - (c**2).sum(-1))
        weight = counts[seen].double() / counts[seen].sum()
        gap = torch.cdist(c, c) + torch.eye(len(c), dtype=torch.double) * 1e9
        failed = first >= 0
        out[a.name] = {
            "words": int(len(q)),
            "failed": int(failed.sum()),
            "failed_coverage": int((failed & coverage).sum()),
            "failed_dwell": int((failed & ~coverage).sum()),
            "median_first_step": float(np.median(first[failed])) if failed.any() else None,
            "spread": round(float((spread * weight).sum()), 5),
            "min_centroid_gap": round(float(gap.min()), 4),
        }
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
            line = (f"{m} {task}: failed {r['failed']}/{r['words']} words (coverage "
                    f"{r['failed_coverage']}, dwell {r['failed_dwell']}), median first step "
                    f"{r['median_first_step']}, spread {r['spread']}, smallest centroid gap "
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
