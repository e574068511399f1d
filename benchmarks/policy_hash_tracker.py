"""A tiny tracker for policy probes: the hashing encoder (d = 32), 60 walks of <= 6 steps per
task, 10 training steps (as tests/policy's fixture); its h tells the automaton states apart,
which is all a probe's policy needs (the rewards and segment ends are the exact DFA's)::

    python benchmarks/policy_hash_tracker.py runs/hash-ffred examples/tasks/four_flags_red.clare
"""

from __future__ import annotations

import sys
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    from clare.distill.dataset import DataConfig
    from clare.distill.runner import distill
    from clare.distill.train import TrainConfig
    from clare.distill.walks import WalkConfig
    from clare.dsl import load_task

    args = sys.argv[1:] if argv is None else argv
    if len(args) < 2:
        print(__doc__)
        return 2
    out = Path(args[0])
    distill([load_task(p) for p in args[1:]], out, encoder="hash-32",
            data=DataConfig(walks=WalkConfig(walks=60, max_length=6, long=0.0), val_walks=10),
            train=TrainConfig(max_steps=10, batch_size=16, decoder_hidden=16, eval_every=10,
                              patience=1),
            cache_dir=out / "cache", progress=False)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
