"""Does a trained exploration policy read its prompt? Paired probes of one policy (thesis 3.5.2).

On the same episodes (one seed: :func:`clare.policy.explore_sim.evaluate` reseeds every round),
the policy reads (a) each label's generated training-lexicon sentence, (b) the same labels in
the held-out templates and lexicon (unseen phrasing), (c) g = 0 (the prompt removed at test
time). Then the four corner prompts for every episode (figure 3.7's probe): coverage heat maps,
the share of robot-steps in each quadrant, and each corner's share under its own prompt beside
its mean share under the four. A policy that ignores the sentence gives (a) = (c) and the same
map for every corner. The policy's own environment (``policy.json``) builds its input: the
embedding, or with ``--decoder`` D_phi's decoding of each sentence. Medians; writes the heat
maps and ``--json``::

    nice -n 10 python benchmarks/explore_prompt_probe.py runs/explore_side1 --episodes 1000 \\
        --img docs/img --json runs/explore_probe.json
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

CORNERS = {"ne": "Search the north-east corner for three blue targets.",
           "sw": "Search the south-west corner for three blue targets.",
           "nw": "Search the north-west corner for three blue targets.",
           "se": "Search the south-east corner for three blue targets."}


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
    ap.add_argument("--prefix", default="explore_heat_", help="the heat maps' file-name prefix")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    t0 = time.perf_counter()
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
            write_heatmap(ev, Path(args.img) / f"{args.prefix}{key}.png")
    for a, b in (("ne", "sw"), ("nw", "se"), ("ne", "nw"), ("sw", "se")):
        rows[f"{a} vs {b}"] = {"max_cell_diff": float(np.abs(cov[a] - cov[b]).max()),
                               "corr": float(np.corrcoef(cov[a].ravel(), cov[b].ravel())[0, 1])}
    # each corner's share of the robot-steps under its own prompt, against the mean share of
    # that corner under the four prompts: > 0 where the prompt pulls the team to its corner
    own = {k: rows[f"prompt {k}"]["quadrants"][k] for k in CORNERS}
    mean = {k: float(np.mean([rows[f"prompt {p}"]["quadrants"][k] for p in CORNERS]))
            for k in CORNERS}
    rows["own corner"] = {"share": own, "mean_share": mean,
                          "lift": {k: own[k] - mean[k] for k in CORNERS}}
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
    for pair in ("ne vs sw", "nw vs se", "ne vs nw", "sw vs se"):
        print(f"{pair} maps: max cell difference {rows[pair]['max_cell_diff']:.3f} "
              f"robot-steps, correlation {rows[pair]['corr']:.3f}")
    oc = rows["own corner"]
    print("own-corner share (its prompt) / mean over the 4 prompts: " + ", ".join(
        f"{k} {oc['share'][k]:.3f}/{oc['mean_share'][k]:.3f}" for k in CORNERS))
    finish(args, rows, t0)


def finish(args: argparse.Namespace, rows: dict, t0: float) -> None:
    """Print the wall time and write ``--json`` (the arguments, the rows, the time)."""
    wall = time.perf_counter() - t0
    print(f"{wall:.0f} s")
    if args.json:
        Path(args.json).write_text(json.dumps({"args": vars(args), "rows": rows,
                                               "wall_s": round(wall, 1)}, indent=1))


if __name__ == "__main__":
    main()
