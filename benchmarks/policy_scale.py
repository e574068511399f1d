"""The trained actor's TanhNormal on fresh training segments: scale, location, saturation.

Loads a ``clare train-policy`` run (``--resume`` of its checkpoint into a fresh
:class:`clare.policy.ppo.Trainer` with a few worlds), collects one iteration of stochastic
actions and prints, per action dimension (force x, force y, grip), quantiles of the scale and of
|location| (pre-tanh), the share of sampled and of deterministic (tanh(loc)) actions beyond
0.99, and the sampled log-probabilities (their negation is the sample entropy estimate that
ClipPPOLoss's entropy bonus uses for a TanhNormal)::

    python benchmarks/policy_scale.py --policy runs/ff-policy --tracker runs/ff-model \\
        --task examples/tasks/four_flags_*.clare

``--task`` must list the run's task files in the order it was trained on.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--policy", required=True)
    p.add_argument("--tracker", required=True)
    p.add_argument("--task", required=True, nargs="+")
    p.add_argument("--envs", type=int, default=8, help="worlds per task (default 8)")
    p.add_argument("--steps", type=int, default=32)
    p.add_argument("--seed", type=int, default=7)
    p.add_argument("--json", default=None)
    args = p.parse_args(argv)
    from clare.commands.simulate import _load_task
    from clare.policy.checkpoint import load_policy
    from clare.policy.ppo import GROUP, PPOConfig, Trainer
    from clare.policy.rl_env import EnvConfig
    from clare.policy.tracking import load_tracker

    torch.set_num_threads(1)
    _weights, meta = load_policy(args.policy)
    env = meta["env"]
    cfg = EnvConfig(env["scenario"], robots=env["robots"], n_envs=args.envs,
                    horizon=env["horizon"], mode=env["mode"], conditioning=env["conditioning"])
    trainer = Trainer([_load_task(t) for t in args.task], load_tracker(args.tracker), cfg,
                      PPOConfig(steps=args.steps, seed=args.seed, iterations=1), None, None,
                      Path(args.policy), args.tracker)
    trainer.resume(Path(args.policy))
    data, ended, succeeded = trainer.collect()
    net = trainer.actor.module[0].module
    n = meta["robots"]
    obs = data[GROUP, "observation"].reshape(-1, n, data[GROUP, "observation"].shape[-1])
    h = data[GROUP, "h"].reshape(-1, n, data[GROUP, "h"].shape[-1])
    with torch.no_grad():
        loc, scale = net(obs, h)
    d = loc.shape[-1]
    loc, scale = loc.reshape(-1, d), scale.reshape(-1, d)
    action = data[GROUP, "action"].reshape(-1, d)
    q = torch.tensor([0.05, 0.5, 0.95])
    out = {
        "policy": args.policy, "frames": meta.get("frames"), "samples": int(loc.shape[0]),
        "scale_q05_q50_q95": [scale[:, k].quantile(q).tolist() for k in range(d)],
        "abs_loc_q05_q50_q95": [loc[:, k].abs().quantile(q).tolist() for k in range(d)],
        "sampled_saturated": (action.abs() > 0.99).float().mean(0).tolist(),
        "deterministic_saturated": (torch.tanh(loc).abs() > 0.99).float().mean(0).tolist(),
        "log_prob_q05_q50_q95": data[GROUP, "action_log_prob"].flatten().quantile(q).tolist(),
        "segments": ended, "segments_succeeded": succeeded,
    }
    text = json.dumps(out, indent=1)
    print(text)
    if args.json:
        Path(args.json).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
