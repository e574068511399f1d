"""Four flags' carry (``switch``) sub-task alone, trained under two segment rules, side by side.

*old*: the segment ends as a regress when any one robot's automaton regresses (the rule of
``--old-rev``'s ``clare/policy/rl_env.py``, loaded from git); *new*: this checkout's rule (the
segment is lost when the whole team falls behind it). Each rule trains the same network with
the same seed and PPO settings for ``--budget`` seconds on the ``switch`` segments of the four
colours only; then both policies run, with deterministic actions, in the *new* rule's
environment (the only one in which a carry can end on the switch) for ``--eval-steps`` steps,
and the probe counts how the segments ended and in how many the key flag was put on the
switch (a rule-independent count)::

    python benchmarks/policy_carry_rule.py --tracker runs/ff-model --budget 200 -o runs/carry-rule
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import subprocess
import sys
import tempfile
from collections import Counter
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]
COLOURS = ("blue", "green", "purple", "red")


def _old_rl_env(rev: str):
    """``clare.policy.rl_env`` as it was at ``rev``, as module ``rl_env_old``."""
    text = subprocess.run(["git", "show", f"{rev}:clare/policy/rl_env.py"], cwd=ROOT,
                          check=True, capture_output=True, text=True).stdout
    path = Path(tempfile.mkdtemp()) / "rl_env_old.py"
    path.write_text(text)
    spec = importlib.util.spec_from_file_location("rl_env_old", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules["rl_env_old"] = mod  # its dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


def _train(rule: str, args, tasks, tracker, out: Path):
    import clare.policy.ppo as ppo_mod
    from clare.policy.ppo import PPOConfig, train
    from clare.policy.rl_env import EnvConfig, SubtaskEnv

    env_cls = _old_rl_env(args.old_rev).SubtaskEnv if rule == "old" else SubtaskEnv
    saved = ppo_mod.SubtaskEnv
    ppo_mod.SubtaskEnv = env_cls  # make_env builds this class
    try:
        cfg = EnvConfig("four_flags", robots=3, n_envs=args.envs, horizon=100,
                        subtasks=("switch",))
        ppo = PPOConfig(steps=32, epochs=10, minibatch=128, budget_s=args.budget,
                        seed=args.seed, save_every=1000)
        return train(tasks, tracker, out, cfg, ppo, progress=False, tracker_dir=args.tracker)
    finally:
        ppo_mod.SubtaskEnv = saved


def _evaluate(policy_dir: Path, args, tasks, tracker) -> dict:
    from clare.policy.learned import LearnedPolicy
    from clare.policy.rl_env import EnvConfig, SubtaskEnv

    torch.manual_seed(args.seed + 1)
    pol = LearnedPolicy.load(policy_dir)
    cfg = EnvConfig("four_flags", robots=3, n_envs=args.eval_envs, horizon=100,
                    subtasks=("switch",))
    env = SubtaskEnv(cfg, tasks, tracker, seed=args.seed + 123)
    out = env.reset()
    ends: Counter = Counter()
    placed_seen = [torch.zeros(args.eval_envs, dtype=torch.bool) for _ in env.worlds]
    for _ in range(args.eval_steps):
        out = env.step(pol.act(out["observation"], out["h"]))
        b = args.eval_envs
        for k, w in enumerate(env.worlds):
            placed_seen[k] |= w.sc.flags.placed[:, w.sc.key]
            done = (out["terminated"] | out["truncated"])[k * b:(k + 1) * b]
            succ = out["success"][k * b:(k + 1) * b]
            term = out["terminated"][k * b:(k + 1) * b]
            ends["segments"] += int(done.sum())
            ends["forward"] += int(succ.sum())
            ends["lost"] += int((term & ~succ).sum())
            ends["timeout"] += int((done & ~term & ~succ).sum())
            # placed before the world restarted: the restart clears it, so read it at the end
            ends["flag on the switch"] += int((done & placed_seen[k]).sum())
            placed_seen[k] = placed_seen[k] & ~done
    return dict(ends)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tracker", required=True)
    p.add_argument("-o", "--output", required=True)
    p.add_argument("--budget", type=float, default=200.0, help="seconds per rule")
    p.add_argument("--envs", type=int, default=16)
    p.add_argument("--eval-envs", type=int, default=32)
    p.add_argument("--eval-steps", type=int, default=300)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--old-rev", default="c93fb1a")
    p.add_argument("--rules", nargs="+", default=["old", "new"], choices=("old", "new"))
    args = p.parse_args(argv)
    from clare.dsl import load_task
    from clare.policy.tracking import load_tracker

    torch.set_num_threads(1)
    tasks = [load_task(ROOT / "examples" / "tasks" / f"four_flags_{c}.clare") for c in COLOURS]
    tracker = load_tracker(args.tracker)
    out = Path(args.output)
    report = {}
    for rule in args.rules:
        r = _train(rule, args, tasks, tracker, out / rule)
        tail = r.curve[-10:]
        n = sum(int(x["segments"]) for x in tail)
        report[rule] = {
            "frames": r.frames, "wall_s": round(r.wall_s, 1),
            "frames_per_s": round(r.frames_per_s, 1),
            "train_success_last10": (sum(float(x["segment_success"]) * int(x["segments"])
                                         for x in tail if int(x["segments"])) / n
                                     if n else None),
            "eval_new_rule": _evaluate(out / rule, args, tasks, tracker),
        }
        print(rule, json.dumps(report[rule]), flush=True)
    (out / "carry_rule.json").write_text(json.dumps(report, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
