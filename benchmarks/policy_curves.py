"""Training curves of several ``clare train-policy`` runs side by side: the share of segments
that succeeded, pooled over windows of iterations (weighted by the segments that ended), against
frames, printed as a table and drawn in one PNG::

    python benchmarks/policy_curves.py bounded=docs/img/policy_curve_ff_bounded_684k.csv \\
        carry=runs/ff-carry/curve.csv --window 30 --plot docs/img/policy_curve_ff_carry.png
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path


def windows(path: Path, window: int) -> list[tuple[int, int, float | None]]:
    """(first frames, last frames, pooled success) per ``window`` iterations of a curve."""
    with open(path) as f:
        rows = list(csv.DictReader(f))
    out = []
    for i in range(0, len(rows), window):
        part = rows[i:i + window]
        n = sum(int(r["segments"]) for r in part)
        s = sum(float(r["segment_success"]) * int(r["segments"]) for r in part
                if int(r["segments"]))
        out.append((int(part[0]["frames"]), int(part[-1]["frames"]), s / n if n else None))
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("curves", nargs="+", metavar="NAME=CSV")
    p.add_argument("--window", type=int, default=30)
    p.add_argument("--plot", default=None)
    args = p.parse_args(argv)
    series = {}
    for item in args.curves:
        name, path = item.split("=", 1)
        series[name] = windows(Path(path), args.window)
        cells = " | ".join(f"{a // 1000}k-{b // 1000}k: " +
                           ("-" if s is None else f"{s:.3f}") for a, b, s in series[name])
        print(f"{name}: {cells}")
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6, 3.4))
        for name, pts in series.items():
            ax.plot([(a + b) / 2 for a, b, s in pts if s is not None],
                    [s for _, _, s in pts if s is not None], marker="o", label=name)
        ax.set_xlabel("frames")
        ax.set_ylabel(f"segment success ({args.window}-iteration windows)")
        ax.set_ylim(0, 1)
        ax.legend(fontsize=8)
        fig.tight_layout()
        Path(args.plot).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(args.plot, dpi=110)
        plt.close(fig)
        print(f"wrote {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
