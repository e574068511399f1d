"""Combine runs of ``explore_fig3_6.py`` into one table, one JSON and one figure (thesis fig. 3.6).

Each input is a ``--json`` file of ``explore_fig3_6.py`` (one or more sides and seeds). Prints,
per side and seed, the median episode length with and without language, their ratio, the
held-out phrasing's ratio and the share of episodes that found every target; writes every row
to ``--json`` and, with ``--plot``, a PNG: median episode length with and without language per
side (one point per seed, the seeds' median as a line) and the ratio without / with::

    python benchmarks/explore_fig3_6_plot.py runs/fig36b/side*_seed*.json \\
        --json docs/img/explore_fig3_6_long.json --plot docs/img/explore_fig3_6_long.png

An episode that does not find every instructed target counts as the horizon (the evaluation's
rule), so a median at the horizon is censored.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def pairs(files: list[str]) -> list[dict]:
    """One row per (side, seed): the with- and without-language rows of the inputs, merged."""
    rows: dict[tuple[float, int], dict] = {}
    for f in files:
        data = json.loads(Path(f).read_text())
        horizon = data["args"]["horizon"]
        for r in data["rows"]:
            if not r["frames"]:
                continue  # the untrained reference
            key = (r["side"], r["seed"])
            p = rows.setdefault(key, {"side": r["side"], "seed": r["seed"], "horizon": horizon,
                                      "source": f})
            side = "with" if r["language"] else "without"
            p[side] = {k: r[k] for k in ("length_median", "length_mean", "found_rate",
                                         "frames", "train_s", "frames_per_s", "eval_s")}
            if r["language"]:
                p["heldout_length_median"] = r["heldout_length_median"]
                p["heldout_found_rate"] = r["heldout_found_rate"]
    out = []
    for key in sorted(rows):
        p = rows[key]
        if "with" in p and "without" in p:
            a, b = p["with"]["length_median"], p["without"]["length_median"]
            p["ratio_without_with"] = round(b / a, 4)
            p["ratio_heldout_with"] = round(p["heldout_length_median"] / a, 4)
            out.append(p)
    return out


def plot(rows: list[dict], path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sides = sorted({r["side"] for r in rows})
    ticks = [f"{s:g}\n" + "/".join(sorted({f"{r['with']['frames'] // 1000}k, h {r['horizon']}"
                                             for r in rows if r["side"] == s})) for s in sides]
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(9, 3.6))
    for which, colour, dx in (("with", "tab:blue", -0.02), ("without", "tab:orange", 0.02)):
        xs = [r["side"] + dx for r in rows]
        ys = [r[which]["length_median"] for r in rows]
        ax.scatter(xs, ys, color=colour, s=18, alpha=0.7)
        med = [np.median([r[which]["length_median"] for r in rows if r["side"] == s])
               for s in sides]
        ax.plot(sides, med, color=colour, label=f"{which} language (median of seeds)")
    for h in sorted({r["horizon"] for r in rows}):
        ax.axhline(h, color="grey", lw=0.6, ls=":")
    ax.set_xlabel("map side (frames, horizon)")
    ax.set_ylabel("median episode length (steps)")
    ax.set_xticks(sides, ticks, fontsize=8)
    ax.legend(fontsize=8, loc="upper left")
    ratios = [r["ratio_without_with"] for r in rows]
    bx.scatter([r["side"] for r in rows], ratios, color="k", s=18)
    bx.plot(sides, [np.median([r["ratio_without_with"] for r in rows if r["side"] == s])
                    for s in sides], color="k")
    bx.axhline(1.0, color="grey", lw=0.6, ls=":")
    bx.set_yscale("log")
    bx.set_xlabel("map side (frames, horizon)")
    bx.set_ylabel("without / with (median length)")
    bx.set_xticks(sides, ticks, fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="+", help="--json outputs of explore_fig3_6.py")
    ap.add_argument("--json", default=None, help="write the combined rows here")
    ap.add_argument("--plot", default=None, help="write the figure here (PNG)")
    args = ap.parse_args()
    rows = pairs(args.files)
    print(f"{'side':>5} {'seed':>4} {'frames':>7} {'horizon':>7} {'with':>6} {'without':>7} "
          f"{'without/with':>12} {'held-out/with':>13} {'found with':>10} {'found without':>13}")
    for r in rows:
        print(f"{r['side']:>5g} {r['seed']:>4} {r['with']['frames']:>7} {r['horizon']:>7} "
              f"{r['with']['length_median']:>6g} {r['without']['length_median']:>7g} "
              f"{r['ratio_without_with']:>12.3f} {r['ratio_heldout_with']:>13.3f} "
              f"{r['with']['found_rate']:>10.3f} {r['without']['found_rate']:>13.3f}")
    if args.json:
        Path(args.json).write_text(json.dumps({"inputs": args.files, "rows": rows}, indent=1))
    if args.plot:
        plot(rows, args.plot)


if __name__ == "__main__":
    main()
