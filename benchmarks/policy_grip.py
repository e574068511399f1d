"""Why carrying was never learned: the grip parameterisation, isolated on four flags' ``switch``
sub-task (carry the key flag to the switch and release it there).

Trains the same network and PPO on segments of that one sub-task only (every frame of the
budget goes to carrying), with ``--grip sign`` (hold intent thresholded at 0, starting at hold;
the default) or ``--grip box`` (the raw TanhNormal value under the scenario's +-0.5 rule, the
first version), then counts the deterministic policy's segments on fresh worlds (another seed):
delivered (the automaton's forward step: the flag released on the switch), regressed (the flag
lost away from the team) or timed out::

    python benchmarks/policy_grip.py --tracker runs/ff-model --grip sign --frames 81920 \\
        --json docs/img/policy_grip_sign.json
    python benchmarks/policy_grip.py --tracker runs/ff-model --grip box --frames 81920 \\
        --json docs/img/policy_grip_box.json
"""

from __future__ import annotations

import argparse
import json
import time
from collections import Counter
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tracker", required=True)
    p.add_argument("--grip", choices=("sign", "box"), default="sign")
    p.add_argument("--task", default="four_flags_red")
    p.add_argument("--subtask", default="switch")
    p.add_argument("--frames", type=int, default=81920)
    p.add_argument("--envs", type=int, default=64)
    p.add_argument("--eval-envs", type=int, default=64)
    p.add_argument("--eval-steps", type=int, default=300)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", default=None)
    args = p.parse_args(argv)
    from clare.dsl import load_task
    from clare.policy.network import env_action
    from clare.policy.ppo import PPOConfig, Trainer
    from clare.policy.rl_env import EnvConfig, SubtaskEnv
    from clare.policy.tracking import load_tracker

    torch.set_num_threads(1)
    tracker = load_tracker(args.tracker)
    tasks = [load_task(ROOT / "examples" / "tasks" / f"{args.task}.clare")]
    cfg = EnvConfig("four_flags", robots=3, n_envs=args.envs, subtasks=(args.subtask,))
    trainer = Trainer(tasks, tracker, cfg,
                      PPOConfig(steps=32, epochs=10, minibatch=2048, frames=args.frames,
                                seed=args.seed),
                      net_overrides={"grip": args.grip})
    t0 = time.perf_counter()
    curve = []
    while trainer.frames < args.frames:
        row = trainer.iterate()
        curve.append({k: row[k] for k in ("frames", "reward_mean", "segments",
                                           "segment_success")})
        print(f"{row['frames']:7d} frames  reward {row['reward_mean']:+.4f}  segments "
              f"{row['segments']:4d}  success {row['segment_success']:.3f}", flush=True)
    wall = time.perf_counter() - t0

    env = SubtaskEnv(EnvConfig("four_flags", robots=3, n_envs=args.eval_envs,
                               subtasks=(args.subtask,)), tasks, tracker,
                     seed=args.seed + 7919)
    net = trainer.actor.module[0].module.eval()
    out = env.reset()
    c: Counter = Counter()
    holding = steps = 0
    with torch.no_grad():
        for _ in range(args.eval_steps):
            loc, _ = net(out["observation"], out["h"])
            out = env.step(env_action(torch.tanh(loc), trainer.net_cfg))
            sc = env.worlds[0].sc
            holding += int((sc.flags.carrier[:, sc.key] >= 0).sum())
            steps += sc.world.batch_dim
            c["delivered"] += int(out["success"].sum())
            c["regressed"] += int((out["terminated"] & ~out["success"]).sum())
            c["timeout"] += int((out["truncated"] & ~out["success"]).sum())
    n = sum(c.values())
    res = {"config": vars(args), "train_wall_s": round(wall, 1),
           "train_frames": trainer.frames, "curve": curve, "segments": n, **c,
           "delivered_rate": c["delivered"] / n if n else None,
           "key_flag_held_fraction": holding / steps}
    print(f"grip={args.grip}: {n} segments, delivered {c['delivered']}, regressed "
          f"{c['regressed']}, timeout {c['timeout']}; key flag held in "
          f"{res['key_flag_held_fraction']:.2f} of world-steps; trained {trainer.frames} "
          f"frames in {wall:.0f} s")
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
