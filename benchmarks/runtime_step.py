"""Benchmark: one robot's `Bundle.step` (events -> state name) and its step + policy action
(a team of 3's observations) on the numpy engine, 1 and 2 BLAS threads; medians in us.

Prints one line per figure so two checkouts of clare can be compared in alternating runs on a
shared machine (docs/benchmarks.md, *Export and runtime: third pass*)::

    for r in 1 2 3; do for c in /path/to/old /path/to/new; do
        (cd $c && .venv/bin/python benchmarks/runtime_step.py BUNDLE); done; done
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

import numpy as np

from clare.runtime import Bundle


def _median_us(f, args) -> float:
    ts = []
    for a in args:
        t0 = time.perf_counter()
        f(a)
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts) * 1e6


NEW = ["Grab the flag and carry it back to our base.", "Stay near the flag and guard it.",
       "Look around for the enemy flag, then bring it home without being caught."]


def encoder(bundle_dir: Path, rounds: int = 20) -> None:
    """The bundle's encoder (onnxruntime, 1 thread) and sentence-transformers (torch, 1
    thread) on the same new sentences, one at a time: first call, median, max |diff|."""
    t0 = time.perf_counter()
    b = Bundle.load(bundle_dir)
    load_s = time.perf_counter() - t0
    enc = b.encoder
    t0 = time.perf_counter()
    enc.encode([NEW[0]])
    first_s = time.perf_counter() - t0
    onnx_us = _median_us(lambda i: enc.encode([NEW[i % len(NEW)]]), range(rounds))
    t0 = time.perf_counter()
    b.reset(NEW[1])
    reset_s = time.perf_counter() - t0
    print(f"Bundle.load {load_s * 1e3:.0f} ms (every file hashed); first encode (session) "
          f"{first_s * 1e3:.0f} ms; encode one new sentence, median {onnx_us / 1e3:.1f} ms; "
          f"reset(new sentence) {reset_s * 1e3:.1f} ms  (load {os.getloadavg()[0]:.1f})")
    from clare.distill.encoders import get_encoder
    from clare.threads import torch_threads

    ref = get_encoder(b.manifest["encoder"]["id"], cache=False)
    with torch_threads(1):
        ref.encode([NEW[0]])
        st_us = _median_us(lambda i: ref.encode([NEW[i % len(NEW)]]), range(rounds))
        want = ref.encode(NEW)
    got = enc.encode(NEW)
    print(f"sentence-transformers encode one sentence, median {st_us / 1e3:.1f} ms; "
          f"max |diff| {float(np.abs(got - want).max()):.1e}, min cosine "
          f"{float((got * want).sum(-1).min()):.7f}  (load {os.getloadavg()[0]:.1f})")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("bundle", type=Path, help="a bundle (with a policy, clare export --policy, "
                   "the step + policy figure too)")
    p.add_argument("--steps", type=int, default=3000)
    p.add_argument("--encoder", action="store_true",
                   help="only time the bundle's sentence encoder (clare export --encoder) on "
                   "new instructions beside sentence-transformers, then exit")
    p.add_argument("--threads", default="1,2", help="BLAS thread counts (default 1,2)")
    args = p.parse_args()
    if args.encoder:
        encoder(args.bundle)
        return
    import clare

    rng = np.random.default_rng(0)
    # the policy's own observation width (flag_return's is 15, four_flags' 16)
    policy = Bundle.load(args.bundle).manifest.get("policy")
    width = int(policy["config"]["obs_dim"]) if policy else 1
    obs = rng.standard_normal((args.steps, 3, width)).astype(np.float32)
    obs[..., :2] = rng.uniform(-1, 1, obs[..., :2].shape)
    where = Path(clare.__file__).parents[1]
    for th in [int(x) for x in args.threads.split(",")]:
        for stepping in ("raw", "snap"):  # clare.distill.stepping, side by side
            b = Bundle.load(args.bundle, engine="numpy", threads=th)
            b.reset(task=b.tasks[0], step_snap=stepping == "snap")
            ev = np.random.default_rng(0).random((args.steps, len(b.events))) < 0.3
            step = _median_us(lambda v, b=b: b.step(v).state, ev)
            both = _median_us(lambda i, b=b, ev=ev: b.step(ev[i], obs=obs[i]).action,
                              range(args.steps)) if b.policy is not None else float("nan")
            print(f"{where}  threads {th} {stepping:4s}: step {step:7.1f} us   step + policy "
                  f"{both:7.1f} us   (load {os.getloadavg()[0]:.1f})")


if __name__ == "__main__":
    main()
