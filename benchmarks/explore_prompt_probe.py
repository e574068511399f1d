"""Does a trained exploration policy read its prompt? Paired probes of one policy (thesis 3.5.2).

On the same episodes (one seed: :func:`clare.policy.explore_sim.evaluate` reseeds every round),
the policy reads (a) each label's generated training-lexicon sentence, (b) the same labels in
the held-out templates and lexicon (unseen phrasing), (c) g = 0 (the prompt removed at test
time). Then two corner prompts for every episode (figure 3.7's probe): coverage heat maps and
the share of robot-steps in each quadrant. A policy that ignores the sentence gives (a) = (c)
and the same map for both corners. Medians; writes the heat maps and ``--json``::

    nice -n 10 python benchmarks/explore_prompt_probe.py runs/explore_side1 --episodes 1000 \\
        --img docs/img --json runs/explore_probe.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

CORNERS = {"ne": "Search the north-east corner for three blue targets.",
           "sw": "Search the south-west corner for three blue targets."}


def quadrants(cov: np.ndarray) -> dict[str, float]:
    """Share of the coverage in each quadrant (row 0 the north)."""
    h = cov.shape[0] // 2
    t = float(cov.sum())
    return {"nw": float(cov[:h, :h].sum()) / t, "ne": float(cov[:h, h:].sum()) / t,
            "sw": float(cov[h:, :h].sum()) / t, "se": float(cov[h:, h:].sum()) / t}


def main() -> None:
    from clare.policy.explore_sim import evaluate, write_heatmap
    from clare.policy.learned import LearnedPolicy

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("policy")
    ap.add_argument("--episodes", type=int, default=1000)
    ap.add_argument("--batch", type=int, default=250)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--img", default=None, help="folder for the corner heat maps (PNG)")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    policy = LearnedPolicy.load(args.policy)
    rows: dict[str, dict] = {}
    lengths = {}
    for name, kw in (("train phrasing", {}), ("held-out phrasing", {"split": "heldout"}),
                     ("g = 0", {"language": False})):
        ev = evaluate(policy, args.episodes, batch=args.batch, seed=args.seed, **kw)
        lengths[name] = ev.lengths
        rows[name] = {"median": float(np.median(ev.lengths)), "mean": ev.mean_length,
                      "found": float(ev.found.mean())}
    base = lengths["train phrasing"]
    for name in ("held-out phrasing", "g = 0"):
        rows[name]["same_length_share"] = float((lengths[name] == base).mean())
        rows[name]["median_ratio"] = rows[name]["median"] / rows["train phrasing"]["median"]
    cov = {}
    for key, text in CORNERS.items():
        ev = evaluate(policy, args.episodes, instruction=text, batch=args.batch, seed=args.seed)
        cov[key] = ev.coverage
        rows[f"prompt {key}"] = {"median": float(np.median(ev.lengths)), "mean": ev.mean_length,
                                 "found": float(ev.found.mean()), "instruction": text,
                                 "quadrants": quadrants(ev.coverage)}
        if args.img:
            write_heatmap(ev, Path(args.img) / f"explore_heat_{key}.png")
    rows["ne vs sw"] = {"max_cell_diff": float(np.abs(cov["ne"] - cov["sw"]).max()),
                        "corr": float(np.corrcoef(cov["ne"].ravel(), cov["sw"].ravel())[0, 1])}
    print(f"{'sentence':<20} {'median':>6} {'mean':>6} {'found':>6} {'ratio':>6} {'same':>5}")
    for name, r in rows.items():
        if "median" in r:  # ratio and same: against the training phrasing (paired episodes)
            ratio = f"{r['median_ratio']:.3f}" if "median_ratio" in r else "-"
            same = f"{r['same_length_share']:.2f}" if "same_length_share" in r else "-"
            print(f"{name:<20} {r['median']:>6g} {r['mean']:>6.1f} {r['found']:>6.3f} "
                  f"{ratio:>6} {same:>5}")
    for key in CORNERS:
        q = rows[f"prompt {key}"]["quadrants"]
        print(f"prompt {key}: coverage share " + ", ".join(f"{k} {v:.3f}" for k, v in q.items()))
    print(f"ne vs sw maps: max cell difference {rows['ne vs sw']['max_cell_diff']:.3f} "
          f"robot-steps, correlation {rows['ne vs sw']['corr']:.3f}")
    if args.json:
        Path(args.json).write_text(json.dumps({"args": vars(args), "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
