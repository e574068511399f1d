"""What a four-flags carry (``switch`` segment) returns to each robot under scripted controllers.

No learning: the training environment (:class:`clare.policy.rl_env.SubtaskEnv`, ``switch``
segments of the four colours only, the segment rules and the reward of training) is driven by

* ``oracle``: the scripted skills of ``clare simulate --skills oracle`` (the carrier takes the
  flag to the switch and lets go on it, escorts wait around the switch), with a *leak*: each
  step the carrier lets go with probability ``leak`` wherever it is, as the trained stochastic
  policy did (its sampled grip fell below 0 in 4-8% of carried steps, docs/benchmarks.md);
* ``hold``: nobody moves, the carrier keeps the flag (the same leak);
* ``to_switch`` / ``to_corner``: a carrier that has not learned to let go: it takes the flag
  to the switch, or back to the flag's corner, and holds it there (grip "hold", the same
  leak); the others follow the flag. Which of the two returns more is the gradient a policy
  gets before it can deliver.

Per segment and robot it sums the reward (undiscounted, and discounted by PPO's gamma from the
segment's first step) and splits it into the rule's terms (:mod:`clare.policy.rewards`):
shaping, the team's forward / regress / success terms, and the action and collision costs.
If carrying to the switch does not return more than holding still at the leak the policy
explores with, PPO has no gradient towards the carry::

    python benchmarks/policy_carry_returns.py --tracker runs/ff-model --envs 32 --steps 400 \\
        --leak 0 0.02 0.05 0.08 [--option carry_start_p=0] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]
COLOURS = ("blue", "green", "purple", "red")
TERMS = ("shaping", "forward", "regress", "success", "costs")


class _Recorder:
    """Wraps :func:`clare.policy.rewards.subtask_reward` and keeps its terms per call."""

    def __init__(self, fn) -> None:
        self.fn = fn
        self.calls: list[dict[str, torch.Tensor]] = []

    def __call__(self, config, dist, q_prev, q_now, cost_prev, cost_now, success, actions, pos,
                 robot_radius, backed=None):
        from clare.policy.rewards import collisions

        sr = self.fn(config, dist, q_prev, q_now, cost_prev, cost_now, success, actions, pos,
                     robot_radius, backed)
        n = cost_now.shape[-1]
        one = torch.ones_like(cost_now)
        self.calls.append({
            "shaping": config.shaping * (cost_prev - config.gamma * cost_now),
            "forward": config.progress_bonus * sr.forward.float()[:, None] * one,
            "regress": -config.regress_penalty * sr.regress.float()[:, None] * one,
            "success": config.success_bonus * success.float()[:, None] * one,
            "costs": -(config.action_cost * (actions[..., :2] ** 2).sum(-1)
                       + config.collision_cost * collisions(pos, robot_radius)),
            "total": sr.reward,
        })
        assert sr.reward.shape[-1] == n
        return sr


def _carry_to(sc, controller: str) -> torch.Tensor:
    """(envs, robots, 3): the carrier to the switch or the key flag's corner, grip "hold";
    the others to the key flag (with the scripted skills' motion layer)."""
    from clare.policy.skills import motion, route

    pos = sc.robot_pos()
    k = sc.key
    carrying = sc.flags.carrying(sc.n_robots)[..., k]
    goal = sc.switch_pos if controller == "to_switch" else sc.flags.origin[:, k]
    target = torch.where(carrying[..., None], goal[:, None].expand_as(pos),
                         sc.flags.pos[:, k, None].expand_as(pos))
    force = motion(sc, pos, route(sc, pos, target))
    return torch.cat([force, torch.ones_like(force[..., :1])], dim=-1)


def _run(controller: str, leak: float, args, tasks, tracker, gamma: float) -> dict:
    import clare.policy.rl_env as rl_env
    from clare.policy.rl_env import EnvConfig, SubtaskEnv
    from clare.policy.skills import OracleSkills

    torch.manual_seed(args.seed)
    options = tuple((k, float(v)) for k, v in (o.split("=", 1) for o in args.option))
    cfg = EnvConfig("four_flags", robots=3, n_envs=args.envs, horizon=args.horizon,
                    subtasks=("switch",), options=options)
    rec = _Recorder(rl_env.subtask_reward)
    saved = rl_env.subtask_reward
    rl_env.subtask_reward = rec
    try:
        env = SubtaskEnv(cfg, tasks, tracker, seed=args.seed)
        env.reset()
        oracles = [OracleSkills(w.sc, w.names, seed=args.seed) for w in env.worlds]
        gen = torch.Generator().manual_seed(args.seed + 7)
        b, n = args.envs, 3
        w_all = b * len(env.worlds)
        acc = {k: torch.zeros(w_all, n) for k in (*TERMS, "total", "discounted")}
        t_seg = torch.zeros(w_all)
        ended: list[dict] = []
        placed = torch.zeros(w_all, dtype=torch.bool)
        releases = carried = 0
        for _ in range(args.steps):
            acts = []
            for k, w in enumerate(env.worlds):
                sc = w.sc
                if controller == "oracle":
                    a = oracles[k].act(w.q.numpy())
                elif controller == "hold":
                    a = torch.zeros(b, n, 3)
                    a[..., 2] = 1.0
                else:
                    a = _carry_to(sc, controller)
                carrier = sc.flags.carrier[:, sc.key]
                leaky = (torch.rand(b, generator=gen) < leak) & (carrier >= 0)
                rows = torch.arange(b)[leaky]
                a[rows, carrier[leaky], 2] = -1.0
                releases += int(leaky.sum())
                carried += int((carrier >= 0).sum())
                acts.append(a)
            rec.calls.clear()
            out = env.step(torch.cat(acts))
            disc = gamma ** t_seg
            for k, c in enumerate(rec.calls):
                sl = slice(k * b, (k + 1) * b)
                paid = out["reward"][sl]  # what training is paid: the shaping at a
                for term in TERMS:  # terminal step included (rewards.terminal_shaping)
                    acc[term][sl] += c[term]
                acc["shaping"][sl] += paid - c["total"]
                acc["total"][sl] += paid
                acc["discounted"][sl] += disc[sl, None] * paid
            t_seg += 1
            done = out["terminated"] | out["truncated"]
            for i in done.nonzero().flatten().tolist():
                ended.append({
                    "ok": bool(out["success"][i]), "lost": bool(out["terminated"][i])
                    and not bool(out["success"][i]), "placed": bool(placed[i]),
                    "steps": int(t_seg[i]),
                    **{term: acc[term][i].tolist() for term in acc},
                })
                for term in acc:
                    acc[term][i] = 0
                t_seg[i] = 0
            # a finished world restarted inside step(): what it placed was read on the steps
            # before (a placement on a segment's very last step is not counted)
            placed &= ~done
            for k, w in enumerate(env.worlds):
                sl = slice(k * b, (k + 1) * b)
                placed[sl] |= w.sc.flags.placed[:, w.sc.key] & ~done[sl]
    finally:
        rl_env.subtask_reward = saved

    def mean_of(term: str) -> float:
        return statistics.fmean(x for s in ended for x in s[term])

    return {
        "controller": controller, "leak": leak, "segments": len(ended),
        "succeeded": sum(s["ok"] for s in ended),
        "lost": sum(s["lost"] for s in ended),
        "flag_placed": sum(s["placed"] for s in ended),
        "median_steps": statistics.median(s["steps"] for s in ended),
        "leaked_releases_per_carried_step": releases / max(carried, 1),
        "return_per_robot": {t: round(mean_of(t), 3) for t in (*TERMS, "total")},
        "discounted_return_per_robot": round(mean_of("discounted"), 3),
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tracker", required=True)
    p.add_argument("--envs", type=int, default=32, help="worlds per task")
    p.add_argument("--steps", type=int, default=400)
    p.add_argument("--horizon", type=int, default=100, help="segment horizon (training's)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--gamma", type=float, default=0.99, help="PPO's discount")
    p.add_argument("--leak", type=float, nargs="+", default=[0.0, 0.02, 0.05, 0.08])
    p.add_argument("--controllers", nargs="+", default=["oracle", "hold"],
                   choices=("oracle", "hold", "to_switch", "to_corner"))
    p.add_argument("--option", action="append", default=[], metavar="KEY=VALUE",
                   help="a four_flags keyword (a float), e.g. drop_prob=0")
    p.add_argument("--json", default=None)
    args = p.parse_args(argv)
    from clare.dsl import load_task
    from clare.policy.tracking import load_tracker

    torch.set_num_threads(1)
    tasks = [load_task(ROOT / "examples" / "tasks" / f"four_flags_{c}.clare") for c in COLOURS]
    tracker = load_tracker(args.tracker)
    rows = []
    for controller in args.controllers:
        for leak in args.leak:
            r = _run(controller, leak, args, tasks, tracker, args.gamma)
            rows.append(r)
            print(json.dumps(r), flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
