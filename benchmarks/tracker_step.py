"""One robot's ``Tracker.step`` (torch), raw and snapped side by side, on one thread.

    python benchmarks/tracker_step.py MODEL_DIR [--repeat 3] [--steps 2000]

Prints the median of ``Tracker.latency`` (the median of ``--steps`` single steps) for each of
``--repeat`` runs per mode. The torch-free runtime's step is ``runtime_step.py``; to compare
two versions of clare, run this from each checkout (``PYTHONPATH=<checkout>``).
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from clare.distill.tracker import Tracker


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("model")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--steps", type=int, default=2000)
    args = ap.parse_args()
    torch.set_num_threads(1)
    tracker = Tracker.load(args.model)
    task = tracker.automata_info[0]["task"] or tracker.tasks[0]
    for snap in (False, True):
        tracker.reset(task, None, 1, step_snap=snap)
        runs = [tracker.latency(args.steps) * 1e6 for _ in range(args.repeat)]
        print(f"{'snapped' if snap else 'raw':>7} steps: " + ", ".join(f"{r:.1f}" for r in runs)
              + f" us (median {np.median(runs):.1f} us)")


if __name__ == "__main__":
    main()
