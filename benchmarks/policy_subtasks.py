"""Per-sub-task success of a trained policy on its training segments (deterministic actions).

Runs the training environment (:class:`clare.policy.rl_env.SubtaskEnv`, same segment rules) with
tanh(location) actions and counts, per (task, sub-task), how many segments ended forward (the
automaton left the state towards acceptance, or world success in an accepting state),
regressed, or timed out::

    python benchmarks/policy_subtasks.py --policy runs/ff-policy --tracker runs/ff-model \\
        --envs 32 --steps 300 [--option drop_prob=0]
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]


def arguments(p: argparse.ArgumentParser) -> None:
    """The options this probe shares with ``policy_carry_probe.py``."""
    p.add_argument("--policy", required=True)
    p.add_argument("--tracker", required=True)
    p.add_argument("--envs", type=int, default=32)
    p.add_argument("--steps", type=int, default=300)
    p.add_argument("--seed", type=int, default=123)
    p.add_argument("--option", action="append", default=[], metavar="KEY=VALUE",
                   help="a scenario keyword (a float), e.g. drop_prob=0")


def training_env(args: argparse.Namespace, need: str | None = None):
    """The policy of ``--policy`` and its training environment (same segment rules), seeded;
    with ``need``, a policy of another scenario is refused."""
    from clare.dsl import load_task
    from clare.policy.learned import LearnedPolicy
    from clare.policy.rl_env import EnvConfig, SubtaskEnv
    from clare.policy.tracking import load_tracker

    torch.set_num_threads(1)
    torch.manual_seed(args.seed)
    policy = LearnedPolicy.load(args.policy)
    meta = policy.meta
    if need is not None and meta["scenario"] != need:
        raise SystemExit(f"{Path(sys.argv[0]).stem}: a {need} policy is needed, "
                         f"{args.policy} is {meta['scenario']}'s")
    tasks = [load_task(ROOT / "examples" / "tasks" / f"{t['name']}.clare") for t in meta["tasks"]]
    env_meta = meta["env"]
    options = tuple((k, float(v)) for k, v in (o.split("=", 1) for o in args.option))
    cfg = EnvConfig(meta["scenario"], robots=meta["robots"], n_envs=args.envs,
                    horizon=env_meta["horizon"], mode=env_meta["mode"],
                    conditioning=env_meta["conditioning"], options=options)
    return policy, SubtaskEnv(cfg, tasks, load_tracker(args.tracker), seed=args.seed)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    arguments(p)
    p.add_argument("--json", default=None)
    args = p.parse_args(argv)
    policy, env = training_env(args)
    out = env.reset()
    counts: dict[str, Counter] = {}

    for _ in range(args.steps):
        which = [(w.automaton.name, w.names[int(k)]) for w in env.worlds for k in w.which]
        out = env.step(policy.act(out["observation"], out["h"]))
        for i, (task, sub) in enumerate(which):
            key = f"{task}/{sub}"
            c = counts.setdefault(key, Counter())
            if out["success"][i]:
                c["forward"] += 1
            elif out["terminated"][i]:
                c["regress"] += 1
            elif out["truncated"][i]:
                c["timeout"] += 1
    rows = {}
    for key in sorted(counts):
        c = counts[key]
        n = sum(c.values())
        rows[key] = {"segments": n, "forward": c["forward"], "regress": c["regress"],
                     "timeout": c["timeout"], "success": c["forward"] / n if n else None}
        print(f"{key:<28} segments {n:4d}  forward {c['forward']:4d}  regress "
              f"{c['regress']:4d}  timeout {c['timeout']:4d}  success "
              f"{rows[key]['success'] if n else float('nan'):.2f}")
    if args.json:
        Path(args.json).write_text(json.dumps({"config": vars(args), "subtasks": rows},
                                              indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
