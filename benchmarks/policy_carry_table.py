"""The per-block table of ``benchmarks/policy_carry_train.py`` runs, side by side: for each run
and each block of ``--block`` iterations, the mean segment success and the carried-step-weighted
means of the carriers' distance to the switch, the share in its zone, the sampled release
share and the force cosines (what ``carry_train.json`` pools for the first and last ten)::

    python benchmarks/policy_carry_table.py "sign=runs/carry-sign" "bernoulli=runs/carry-bern" \\
        [--block 10] [--csv out.csv]
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

COLUMNS = ("success", "dist", "in_zone", "p_release", "p_release_zone", "toward", "toward_loc")


def blocks(rows: list[dict], size: int) -> list[dict]:
    """One record per ``size`` iterations (the last may be shorter)."""
    out = []
    for lo in range(0, len(rows), size):
        part = rows[lo:lo + size]
        first, last = int(part[0]["frames"]) // 1000, int(part[-1]["frames"]) // 1000
        rec: dict = {"iterations": f"{lo + 1}-{lo + len(part)}", "frames": f"{first}k-{last}k"}
        ok = [float(r["success"]) for r in part if r["success"] not in ("", "nan")]
        rec["success"] = sum(ok) / len(ok) if ok else float("nan")
        for k in COLUMNS[1:]:
            num = den = 0.0
            for r in part:
                v = float(r[k]) if r[k] not in ("", "nan") else float("nan")
                if v == v:
                    num += v * int(r["carried"])
                    den += int(r["carried"])
            rec[k] = num / den if den else float("nan")
        out.append(rec)
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+", metavar="LABEL=DIR")
    p.add_argument("--block", type=int, default=10)
    p.add_argument("--csv", default=None, help="also write the rows here")
    args = p.parse_args(argv)
    table = []
    for spec in args.runs:
        label, _, directory = spec.partition("=")
        with open(Path(directory) / "carry_train.csv") as f:
            rows = list(csv.DictReader(f))
        table += [{"run": label, **b} for b in blocks(rows, args.block)]
    head = ("run", "iterations", "frames", *COLUMNS)
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for r in table:
        print("| " + " | ".join(f"{r[k]:.3f}" if isinstance(r[k], float) else str(r[k])
                                for k in head) + " |")
    if args.csv:
        with open(args.csv, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=head)
            w.writeheader()
            w.writerows({k: (round(v, 4) if isinstance(v, float) else v)
                         for k, v in r.items()} for r in table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
