"""Policy collection in-process against ``--workers N`` (TorchRL's RayCollector on a local Ray),
the same four-flags training iterations side by side in one run, alternating the two ``--repeats``
times. Per iteration after a warm-up one (which starts Ray and the workers): frames/s (collection
plus GAE and PPO on the learner) and the seconds of collection; medians over iterations, then
the median over repeats::

    python benchmarks/policy_ray_collect.py --tracker runs/ff-model --workers 2 --envs 8 \\
        --steps 32 --iterations 5 --repeats 3

One local Ray (``--workers`` CPUs) is started for the whole run and reported apart (a second
``ray.init`` in one process timed out on the loaded machine); the first iteration (the workers
start and import torch and VMAS) and the workers' shutdown are reported apart too.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]


def run(tracker_dir: str, workers: int | None, envs: int, steps: int, epochs: int,
        iterations: int, seed: int) -> dict:
    from clare.dsl import load_task
    from clare.policy.ppo import PPOConfig, Trainer
    from clare.policy.rl_env import EnvConfig
    from clare.policy.tracking import load_tracker

    tasks = [load_task(ROOT / "examples" / "tasks" / f"four_flags_{c}.clare")
             for c in ("red", "green", "blue", "purple")]
    trainer = Trainer(tasks, load_tracker(tracker_dir), EnvConfig("four_flags", n_envs=envs),
                      PPOConfig(steps=steps, epochs=epochs, minibatch=128,
                                iterations=iterations + 1, seed=seed, workers=workers),
                      tracker_dir=tracker_dir)
    try:
        t0 = time.perf_counter()
        first = trainer.iterate()
        warm_s = time.perf_counter() - t0
        rows = [trainer.iterate() for _ in range(iterations)]
    finally:
        t1 = time.perf_counter()
        trainer.close()
        close_s = time.perf_counter() - t1
    return {"first_iteration_s": round(warm_s, 2), "close_s": round(close_s, 2),
            "first_collect_s": first["collect_s"],
            "frames_per_iteration": trainer.frames // (iterations + 1),
            "fps": statistics.median(r["frames_per_s"] for r in rows),
            "collect_s": statistics.median(r["collect_s"] for r in rows),
            "fps_all": [r["frames_per_s"] for r in rows]}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tracker", required=True)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--envs", type=int, default=8, help="worlds per task")
    p.add_argument("--steps", type=int, default=32)
    p.add_argument("--epochs", type=int, default=10)
    p.add_argument("--iterations", type=int, default=5, help="measured, after a warm-up one")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", default=None)
    args = p.parse_args(argv)
    torch.set_num_threads(1)  # as clare train-policy (PPOConfig.threads)
    import ray

    t0 = time.perf_counter()
    ray.init(num_cpus=args.workers, include_dashboard=False, log_to_driver=False,
             logging_level="ERROR")
    init_s = time.perf_counter() - t0
    print(f"ray.init: {init_s:.1f} s", flush=True)
    runs: dict[str, list[dict]] = {"in-process": [], f"workers={args.workers}": []}
    for _ in range(args.repeats):
        for name, workers in (("in-process", None), (f"workers={args.workers}", args.workers)):
            r = run(args.tracker, workers, args.envs, args.steps, args.epochs, args.iterations,
                    args.seed)
            runs[name].append(r)
            print(f"{name}: {r['fps']:.0f} frames/s (collect {r['collect_s']:.2f} s of "
                  f"{r['frames_per_iteration'] / r['fps']:.2f} s per iteration), first "
                  f"iteration {r['first_iteration_s']:.1f} s, closing {r['close_s']:.1f} s",
                  flush=True)
    ray.shutdown()
    out = {"config": vars(args), "ray_init_s": round(init_s, 2), "runs": runs}
    for name, rs in runs.items():
        out[name] = {"fps": statistics.median(r["fps"] for r in rs),
                     "collect_s": statistics.median(r["collect_s"] for r in rs),
                     "first_iteration_s": statistics.median(r["first_iteration_s"] for r in rs)}
        print(f"median {name}: {out[name]['fps']:.0f} frames/s, collect "
              f"{out[name]['collect_s']:.2f} s per iteration, first iteration "
              f"{out[name]['first_iteration_s']:.1f} s")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
