"""Thesis figures 3.7 and 3.8: where a team goes under one prompt, as coverage heat maps.

    nice -n 10 python benchmarks/explore_fig3_7_3_8.py POLICY [--figure 3.7|3.8|both] \
        [--robots 5] [--episodes 1000] [--img docs/img] [--json OUT.json]

Figure 3.7: the four corner prompts of ``explore_prompt_probe.py``; figure 3.8: "huge area on
the top right" against "tiny area on the top right". Every robot reads the one prompt in every
episode (``clare simulate explore --instruction``); the targets still spawn from each episode's
own label, so the prompt is a wrong hint for most episodes: the maps show where the sentence
sends the team. The same episodes (seed) for every prompt. Per prompt: median episode length,
the share that found every target, each quadrant's share of the robot-steps, the coverage-
weighted mean distance (cells) from the top-right corner cell, the number of cells holding
half of the coverage, and what the policy's D_phi reads from the prompt (the decoded ROI's
mass: cells above 0.5, its centroid), when the policy has a decoder. Heat maps:
``IMG/explore_fig3_{7,8}_<key>.png``.

With ``--true`` the prompt is right: every episode's targets spawn from the prompt's own label
(:data:`TRUE_LABELS`: the named corner's 3x4 cells, the top right's 4x5 cells for "huge" and
2x2 for "tiny"; three blue targets, high confidence), as the thesis's figures send the team
where the targets are; the files get a ``_true`` suffix. Both modes also draw the team's spread
per step for figure 3.8 (``IMG/explore_fig3_8_spread[_true].png``, the thesis's right panel).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from explore_prompt_probe import CORNERS, finish, quadrants  # noqa: E402

SIZES = {"huge": "Search a huge area on the top right for three blue targets.",
         "tiny": "Search a tiny area on the top right for three blue targets."}
#: (rows, columns) of each prompt's true area, row 0 the north
AREAS = {"ne": (slice(0, 3), slice(6, 10)), "sw": (slice(7, 10), slice(0, 4)),
         "nw": (slice(0, 3), slice(0, 4)), "se": (slice(7, 10), slice(6, 10)),
         "huge": (slice(0, 4), slice(5, 10)), "tiny": (slice(0, 2), slice(8, 10))}


def true_label(key: str):  # noqa: ANN201
    """The label a prompt of :data:`CORNERS` / :data:`SIZES` states (three blue, high)."""
    from clare.explore.labels import GRID, ExploreLabel

    grid = np.zeros((GRID, GRID), dtype=int)
    grid[AREAS[key]] = 1
    return ExploreLabel.make(grid, "blue", 3, "high")


def spread(cov: np.ndarray) -> dict[str, float]:
    """The coverage's mean distance from the top-right cell and the cells holding half of it."""
    rows, cols = np.indices(cov.shape)
    w = cov / cov.sum()
    dist = np.hypot(rows - 0, cols - (cov.shape[1] - 1))
    flat = np.sort(w.ravel())[::-1]
    return {"dist_top_right": float((w * dist).sum()),
            "cells_half": int(np.searchsorted(np.cumsum(flat), 0.5) + 1)}


def decoded(policy, texts: list[str]) -> list[dict] | None:  # noqa: ANN001
    """What the policy's D_phi reads from each text (None without a decoder)."""
    from clare.policy.explore_env import decode
    from clare.policy.explore_sim import env_config

    cfg = env_config(policy.meta)
    if cfg.decoder is None:
        return None
    roi = decode(texts, cfg).roi.numpy().reshape(len(texts), 10, 10)
    out = []
    for g in roi:
        r, c = np.indices(g.shape)
        out.append({"cells_over_half": int((g > 0.5).sum()),
                    "centroid": [float((g * r).sum() / g.sum()), float((g * c).sum() / g.sum())]})
    return out


def main() -> None:
    from clare.policy.explore_sim import evaluate, write_heatmap, write_spread
    from clare.policy.learned import LearnedPolicy

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("policy")
    ap.add_argument("--figure", choices=("3.7", "3.8", "both"), default="both")
    ap.add_argument("--robots", type=int, default=5)
    ap.add_argument("--episodes", type=int, default=1000)
    ap.add_argument("--batch", type=int, default=250)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--img", default=None, help="folder for the heat maps (PNG)")
    ap.add_argument("--json", default=None)
    ap.add_argument("--true", action="store_true",
                    help="spawn the targets from the prompt's own label (the prompt is right)")
    args = ap.parse_args()
    tag = "_true" if args.true else ""
    t0 = time.perf_counter()
    policy = LearnedPolicy.load(args.policy)
    prompts = {}
    if args.figure in ("3.7", "both"):
        prompts.update({("3.7", k): v for k, v in CORNERS.items()})
    if args.figure in ("3.8", "both"):
        prompts.update({("3.8", k): v for k, v in SIZES.items()})
    reads = decoded(policy, list(prompts.values()))
    rows, sizes = {}, {}
    for i, ((fig, key), text) in enumerate(prompts.items()):
        ev = evaluate(policy, args.episodes, instruction=text, batch=args.batch, seed=args.seed,
                      robots=args.robots, label=true_label(key) if args.true else None)
        if fig == "3.8":
            sizes[key] = ev
        rows[f"{fig} {key}"] = {"instruction": text, "true": args.true,
                                "median": float(np.median(ev.lengths)),
                                "found": float(ev.found.mean()),
                                "quadrants": quadrants(ev.coverage), **spread(ev.coverage),
                                "decoded": reads[i] if reads else None,
                                "coverage": np.round(ev.coverage, 4).tolist(),
                                "team_spread": ev.to_json()["spread"],
                                "running": ev.running.tolist()}
        if args.img:
            name = f"explore_fig{fig.replace('.', '_')}_{key}{tag}.png"
            write_heatmap(ev, Path(args.img) / name, title=text)
        print(f"{fig} {key:<5} median {rows[f'{fig} {key}']['median']:>5g} found "
              f"{ev.found.mean():.3f} quadrants " + " ".join(
                  f"{q} {v:.3f}" for q, v in quadrants(ev.coverage).items())
              + f" | dist from top-right {rows[f'{fig} {key}']['dist_top_right']:.2f} cells, "
              f"half the coverage in {rows[f'{fig} {key}']['cells_half']} cells"
              + (f" | D_phi: {reads[i]['cells_over_half']} cells > 0.5, centroid "
                 f"({reads[i]['centroid'][0]:.1f}, {reads[i]['centroid'][1]:.1f})"
                 if reads else ""), flush=True)
    if args.img and sizes:
        write_spread(sizes, Path(args.img) / f"explore_fig3_8_spread{tag}.png",
                     title="figure 3.8: team spread" + (" (prompt true)" if args.true else ""))
    finish(args, rows, t0)


if __name__ == "__main__":
    main()
