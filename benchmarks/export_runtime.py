"""Benchmark: the exported bundle (clare.runtime, numpy and onnxruntime engines) beside the torch
tracker it came from, in one run: one robot's step latency, batched robot-steps/s, bundle size
and load time, and the runtime's import time in a fresh process without torch.

    .venv/bin/clare export runs/ctf-model -o runs/ctf-bundle
    .venv/bin/python benchmarks/export_runtime.py runs/ctf-model runs/ctf-bundle [--rounds 15]

Latency: per round, each system takes ``--steps`` single-robot steps on the same random event
vectors (events -> decoded state name); rounds alternate the systems so that the load of a shared
machine falls on all of them alike; the figure is the median over every timed step. "torch" is
``Tracker.step`` (what a robot called before this bundle), "torch net" the bare
``TrackerNet.step`` + ``decode`` (the floor of eager torch), "numpy x2" the numpy engine with
two BLAS threads (every other system runs on one). Throughput: robot-steps/s of a batch
stepped ``--batch-steps`` times per round: batch / the median time of one batched step (a
median per step, because on a loaded machine a window of many steps is rarely left alone).
Torch runs on one thread (clare.threads), onnxruntime on one intra-op thread.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np


def _median_us(times: list[float]) -> float:
    return statistics.median(times) * 1e6


def latency(model: Path, bundle_dir: Path, steps: int, rounds: int, seed: int) -> dict:
    import torch

    from clare.distill.tracker import Tracker
    from clare.runtime import Bundle
    from clare.threads import torch_threads

    tracker = Tracker.load(model)
    task = tracker.automata()[0].task
    bundles = {"numpy": Bundle.load(bundle_dir, engine="numpy"),
               "onnx": Bundle.load(bundle_dir, engine="onnx"),
               "numpy x2": Bundle.load(bundle_dir, engine="numpy", threads=2)}
    rng = np.random.default_rng(seed)
    words = rng.random((rounds, steps, len(tracker.events))) < 0.3
    times: dict[str, list[float]] = {k: [] for k in ("torch", "torch net", *bundles)}
    net = tracker.net
    with torch_threads(1), torch.no_grad():
        ctx = tracker.context(task)
        for r in range(rounds):
            for name in times:
                word = words[r]
                out = times[name]
                if name == "torch":
                    tracker.reset(task)
                    for v in word:
                        t0 = time.perf_counter()
                        state, _, _ = tracker.step(v[None])
                        tracker.states[int(state[0])]
                        out.append(time.perf_counter() - t0)
                elif name == "torch net":
                    h = tracker.start(ctx)
                    ev = torch.as_tensor(word, dtype=torch.float32)
                    for i in range(len(word)):
                        t0 = time.perf_counter()
                        h = net.step(h, ev[i : i + 1], ctx)
                        tracker.states[int(net.decode(h)[0, len(tracker.tasks):].argmax())]
                        out.append(time.perf_counter() - t0)
                else:
                    b = bundles[name]
                    b.reset(task)
                    for v in word:
                        t0 = time.perf_counter()
                        _ = b.step(v).state
                        out.append(time.perf_counter() - t0)
    return {k: _median_us(v) for k, v in times.items()}


def make_policy(model: Path, out: Path, obs_dim: int = 16, seed: int = 0) -> Path:
    """A random-weight policy of the default architecture (NetConfig: hidden 128, 2 heads,
    GATv2) for ``model``'s tasks: latency depends on the sizes, not on training."""
    import torch

    from clare.distill.tracker import Tracker
    from clare.policy.checkpoint import save_policy
    from clare.policy.network import ActorNet, NetConfig
    from clare.policy.ppo import _task_info

    torch.manual_seed(seed)
    tracker = Tracker.load(model)
    cfg = NetConfig(obs_dim=obs_dim, h_dim=int(tracker.net.config.dim))
    actor = ActorNet(cfg)
    weights = {f"actor.{k}": v for k, v in actor.state_dict().items()}
    weights |= {f"htab.{k}": torch.zeros(a.num_states, cfg.h_dim)
                for k, a in enumerate(tracker.automata())}
    save_policy(out, weights, {"scenario": "flag_return", "tasks": _task_info(tracker.automata()),
                               "net": cfg.to_json()})
    return out


def policy_latency(model: Path, bundle_dir: Path, policy_dir: Path, steps: int, rounds: int,
                   seed: int) -> dict:
    """One robot's tracker step + its action from a team of n_robots' observations."""
    import torch

    from clare.distill.tracker import Tracker
    from clare.policy.learned import LearnedPolicy
    from clare.runtime import Bundle
    from clare.threads import torch_threads

    tracker = Tracker.load(model)
    actor = LearnedPolicy.load(policy_dir).actor
    cfg = actor.cfg
    task = tracker.automata()[0].task
    bundles = {"numpy": Bundle.load(bundle_dir, engine="numpy"),
               "onnx": Bundle.load(bundle_dir, engine="onnx"),
               "numpy x2": Bundle.load(bundle_dir, engine="numpy", threads=2)}
    rng = np.random.default_rng(seed)
    words = rng.random((rounds, steps, len(tracker.events))) < 0.3
    obs = rng.standard_normal((rounds, steps, cfg.n_robots, cfg.obs_dim)).astype(np.float32)
    obs[..., :2] = rng.uniform(-1, 1, obs[..., :2].shape)
    times: dict[str, list[float]] = {k: [] for k in ("torch", *bundles)}
    with torch_threads(1), torch.no_grad():
        for r in range(rounds):
            for name in times:
                out = times[name]
                if name == "torch":
                    tracker.reset(task)
                    hs = torch.zeros(1, cfg.n_robots, cfg.h_dim)
                    for v, o in zip(words[r], obs[r], strict=True):
                        t0 = time.perf_counter()
                        _, _, h = tracker.step(v[None])
                        hs[0, 0] = h[0]
                        loc, _ = actor(torch.as_tensor(o)[None], hs)
                        torch.tanh(loc[0, 0]).numpy()
                        out.append(time.perf_counter() - t0)
                else:
                    b = bundles[name]
                    b.reset(task)
                    for v, o in zip(words[r], obs[r], strict=True):
                        t0 = time.perf_counter()
                        _ = b.step(v, obs=o).action
                        out.append(time.perf_counter() - t0)
    return {k: _median_us(v) for k, v in times.items()}


def _med(f, args) -> float:
    ts = []
    for a in args:
        t0 = time.perf_counter()
        f(a)
        ts.append(time.perf_counter() - t0)
    return _median_us(ts)


def _profile(bundle_dir: Path, threads: int, n: int) -> dict[str, float]:
    from clare.runtime import Bundle, Step

    b = Bundle.load(bundle_dir, engine="numpy", threads=threads)
    b.reset(task=b.tasks[0])
    ev = np.random.default_rng(0).random((n, len(b.events))) < 0.3
    hot = b._hot
    one = hot.one
    row = one.row(ev[0])
    r = {"Bundle.step": _med(b.step, ev), "engine step (row, GRU, decode, argmax)": _med(hot, ev)}
    prev = hot.blas(threads) if hot.blas else None
    r["GRU + decode (advance)"] = _med(lambda v: one.advance(row), ev)
    r["[W_1; W_h/2] product (as run)"] = _med(lambda v: np.matmul(*one.p_cat[0],
                                                                  out=one.gv[0]), ev)
    a, bmat = one.p_cat[0]
    w = bmat.T if a.ndim == 1 else a  # [k + 3d, d + 1] (a view when stored transposed)
    w_rows, w_cols = np.ascontiguousarray(w), np.ascontiguousarray(w.T)
    x, g = one.xv[0], one.gv[0]
    r["  W x, W row-major (row kernel)"] = _med(lambda v: np.matmul(w_rows, x, out=g), ev)
    r["  x W^T, W^T row-major (column kernel)"] = _med(lambda v: np.matmul(x, w_cols, out=g),
                                                       ev)
    r["W_2 product"] = _med(lambda v: np.matmul(*one.p_2, out=one.lv[0]), ev)
    r["one ufunc (tanh, 2d)"] = _med(lambda v: np.tanh(one.t, out=one.t), ev)
    if hot.blas:
        hot.blas(prev)
    r["event row lookup"] = _med(one.row, ev)
    r["Step(...)"] = _med(lambda v: Step("a", "b", None, 1, "t", None), ev)
    return r


def profile(bundle_dir: Path, n: int = 5000) -> dict[int, dict[str, float]]:
    """Where one robot's step goes on the numpy engine, per BLAS thread count (medians, us)."""
    return {th: _profile(bundle_dir, th, n) for th in (1, 2)}


def throughput(model: Path, bundle_dir: Path, batches: list[int], steps: int,
               rounds: int) -> dict[int, dict[str, float]]:
    import torch

    from clare.distill.tracker import Tracker
    from clare.runtime import Bundle
    from clare.threads import torch_threads

    tracker = Tracker.load(model)
    task = tracker.automata()[0].task
    bundles = {e: Bundle.load(bundle_dir, engine=e) for e in ("numpy", "onnx")}
    rng = np.random.default_rng(0)
    out: dict[int, dict[str, float]] = {}
    for b in batches:
        ev = rng.random((steps, b, len(tracker.events))) < 0.3
        times: dict[str, list[float]] = {"torch": [], "numpy": [], "onnx": []}
        with torch_threads(1), torch.no_grad():
            for _ in range(rounds):
                for name in times:
                    system = tracker if name == "torch" else bundles[name]
                    system.reset(task, batch=b)
                    for i in range(steps):
                        t0 = time.perf_counter()
                        system.step(ev[i])
                        times[name].append(time.perf_counter() - t0)
        out[b] = {k: b / statistics.median(v) for k, v in times.items()}
    return out


def loading(model: Path, bundle_dir: Path, rounds: int) -> dict[str, float]:
    from clare.distill.tracker import Tracker
    from clare.runtime import Bundle

    times: dict[str, list[float]] = {"torch Tracker.load": [], "Bundle.load numpy": [],
                                     "Bundle.load onnx": []}
    for _ in range(rounds):
        t0 = time.perf_counter()
        Tracker.load(model)
        times["torch Tracker.load"].append(time.perf_counter() - t0)
        for e in ("numpy", "onnx"):
            t0 = time.perf_counter()
            Bundle.load(bundle_dir, engine=e)
            times[f"Bundle.load {e}"].append(time.perf_counter() - t0)
    return {k: statistics.median(v) * 1e3 for k, v in times.items()}


def imports(rounds: int) -> dict[str, float]:
    """Wall time of a fresh interpreter importing the runtime / the torch tracker."""
    code = {"clare.runtime (no torch)": "import clare.runtime, sys; "
            "assert 'torch' not in sys.modules",
            "clare.distill.tracker (torch)": "import clare.distill.tracker"}
    out = {}
    for name, c in code.items():
        ts = []
        for _ in range(rounds):
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-c", c], check=True)
            ts.append(time.perf_counter() - t0)
        out[name] = statistics.median(ts) * 1e3
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("model", type=Path)
    p.add_argument("bundle", type=Path)
    p.add_argument("--steps", type=int, default=500, help="single-robot steps per round")
    p.add_argument("--rounds", type=int, default=15)
    p.add_argument("--batches", default="1,16,256,4096")
    p.add_argument("--batch-steps", type=int, default=20)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--policy-bundle", type=Path,
                   help="a bundle of MODEL with a policy (clare export --policy): time tracker "
                   "+ policy")
    p.add_argument("--policy", type=Path, help="the policy directory of --policy-bundle")
    p.add_argument("--profile", action="store_true",
                   help="only profile one robot's step on the numpy engine, then exit")
    p.add_argument("--make-policy", type=Path, metavar="DIR",
                   help="write a random-weight policy of the default architecture and exit")
    args = p.parse_args()
    if args.make_policy:
        print(make_policy(args.model, args.make_policy))
        return
    if args.profile:
        prof = profile(args.bundle)
        print(f"{'one robot, numpy engine (median us)':<42} {'1 thread':>10} {'2 threads':>10}")
        for k in prof[1]:
            print(f"  {k:<40} {prof[1][k]:10.2f} {prof[2][k]:10.2f}")
        print(f"  (load average: {' '.join(f'{x:.1f}' for x in os.getloadavg())})")
        return

    lat = latency(args.model, args.bundle, args.steps, args.rounds, args.seed)
    print(f"one robot, one step (events -> state name), median of "
          f"{args.steps * args.rounds} steps per system:")
    for k, v in lat.items():
        print(f"  {k:<10} {v:8.1f} us   torch / this = {lat['torch'] / v:5.2f}x")
    print(f"  (load average at the end: {' '.join(f'{x:.1f}' for x in os.getloadavg())}, "
          f"{os.cpu_count()} CPUs)")
    if args.policy_bundle:
        pol = policy_latency(args.model, args.policy_bundle, args.policy, args.steps,
                             args.rounds, args.seed)
        print(f"\none robot, tracker step + policy action (team of 3 robots' observations), "
              f"median of {args.steps * args.rounds} steps per system:")
        for k, v in pol.items():
            print(f"  {k:<10} {v:8.1f} us   torch / this = {pol['torch'] / v:5.2f}x")
        print(f"  (load average: {' '.join(f'{x:.1f}' for x in os.getloadavg())})")
    print("\nbatched robot-steps/s (batch / median step time):")
    print(f"  {'batch':>6} {'torch':>12} {'numpy':>12} {'onnx':>12} {'onnx/torch':>11} "
          f"{'numpy/torch':>12}")
    for b, r in throughput(args.model, args.bundle, [int(x) for x in args.batches.split(",")],
                           args.batch_steps, max(3, args.rounds // 3)).items():
        print(f"  {b:>6} {r['torch']:>12.0f} {r['numpy']:>12.0f} {r['onnx']:>12.0f} "
              f"{r['onnx'] / r['torch']:>10.2f}x {r['numpy'] / r['torch']:>11.2f}x")
    size = sum(f.stat().st_size for f in args.bundle.iterdir() if f.is_file())
    model_size = sum(f.stat().st_size for f in args.model.iterdir() if f.is_file())
    print(f"\nbundle size {size / 1e6:.2f} MB ({args.bundle}); model directory's top-level "
          f"files {model_size / 1e6:.2f} MB")
    print("load time, median ms:")
    for k, v in loading(args.model, args.bundle, max(5, args.rounds // 2)).items():
        print(f"  {k:<22} {v:8.1f} ms")
    print("fresh-process import, median ms:")
    for k, v in imports(5).items():
        print(f"  {k:<30} {v:8.0f} ms")


if __name__ == "__main__":
    main()
