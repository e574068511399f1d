"""Small fast training probes of the learned policy: one scenario, chosen sub-tasks, few worlds.

Trains with :class:`clare.policy.ppo.Trainer` (the same environment, network and PPO as ``clare
train-policy``) and every ``--eval-every`` iterations evaluates the actor with deterministic
actions, tanh(location):

* on fresh training segments (32 worlds, 300 steps): segments that succeeded / all, regressed,
  timed out;
* on one segment per world without restarts: the mean cost-to-go, the share of robots within
  0.08 of their target, their speed and the share in room B (two-room scenarios) at steps 1,
  25, 50, 75 and the horizon;
* with ``--full``: whole-task episodes from the initial state (64 worlds, the scenario's
  horizon; h from the tracker stepping on the events): success of each world's first episode,
  each progress milestone ever reached, and the automaton states of the unfinished worlds.

For example (docs/benchmarks.md, "Learned policy, third round")::

    python benchmarks/policy_probe.py --tracker runs/hash-ffred --sub goal --iters 100 \\
        --minibatch 128 --epochs 10
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default="four_flags")
    p.add_argument("--task", nargs="+",
                   default=[str(ROOT / "examples/tasks/four_flags_red.clare")])
    p.add_argument("--tracker", required=True)
    p.add_argument("--sub", nargs="*", default=["goal"], help="sub-tasks to train on")
    p.add_argument("--envs", type=int, default=32)
    p.add_argument("--steps", type=int, default=32)
    p.add_argument("--epochs", type=int, default=10)
    p.add_argument("--minibatch", type=int, default=128)
    p.add_argument("--iters", type=int, default=100)
    p.add_argument("--horizon", type=int, default=100)
    p.add_argument("--hidden", type=int, default=64)
    p.add_argument("--robots", type=int, default=3)
    p.add_argument("--lr", type=float, default=3e-4)
    p.add_argument("--eval-every", type=int, default=25)
    p.add_argument("--full", action="store_true", help="also evaluate whole-task episodes")
    p.add_argument("--option", action="append", default=[], metavar="KEY=VALUE",
                   help="a scenario option for training and the segment evaluation "
                        "(e.g. drop_prob=0), repeatable")
    p.add_argument("--save", default=None, help="write actor and critic weights here")
    a = p.parse_args(argv)
    from clare.dsl import load_task
    from clare.policy.network import env_action
    from clare.policy.ppo import PPOConfig, Trainer
    from clare.policy.rl_env import EnvConfig, SubtaskEnv
    from clare.policy.scenarios import scenario_class
    from clare.policy.tracking import load_tracker

    torch.set_num_threads(1)
    tasks = [load_task(t) for t in a.task]
    tracker = load_tracker(a.tracker)
    sub = tuple(a.sub)
    options = tuple((k, float(v)) for k, v in (o.split("=", 1) for o in a.option))
    env_cfg = EnvConfig(a.scenario, robots=a.robots, n_envs=a.envs, horizon=a.horizon,
                        subtasks=sub, options=options)
    ppo = PPOConfig(steps=a.steps, epochs=a.epochs, minibatch=a.minibatch, iterations=a.iters,
                    lr=a.lr)
    trainer = Trainer(tasks, tracker, env_cfg, ppo,
                      {"hidden": a.hidden, "critic_hidden": 2 * a.hidden})
    actor = trainer.actor.module[0].module

    def act(out):
        loc, _ = actor(out["observation"], out["h"])
        return env_action(torch.tanh(loc), trainer.net_cfg)

    @torch.no_grad()
    def segments(seed=123):
        torch.manual_seed(seed)
        cfg = EnvConfig(a.scenario, robots=a.robots, n_envs=32, horizon=a.horizon, subtasks=sub,
                        options=options)
        env = SubtaskEnv(cfg, tasks, tracker, seed=seed)
        out = env.reset()
        ok = bad = late = 0
        for _ in range(300):
            out = env.step(act(out))
            ok += int(out["success"].sum())
            bad += int((out["terminated"] & ~out["success"]).sum())
            late += int((out["truncated"] & ~out["success"]).sum())
        n = ok + bad + late
        cfg = EnvConfig(a.scenario, robots=a.robots, n_envs=32, horizon=10**6, subtasks=sub)
        env = SubtaskEnv(cfg, tasks, tracker, seed=seed + 1)
        out, w, trace = env.reset(), env.worlds[0], []
        for t in range(a.horizon):
            out = env.step(act(out))
            if t + 1 in (1, 25, 50, 75, a.horizon):
                cost = torch.gather(w.costs, 0, w.q[None])[0]
                pos = w.sc.robot_pos()
                trace.append(f"t{t + 1}: cost {float(cost.mean()):.2f} "
                             f"<0.08 {float((cost < 0.08).float().mean()):.2f} "
                             f"|v| {float(w.sc.robot_vel().norm(dim=-1).mean()):.2f} "
                             f"roomB {float((pos[..., 0] > 0.03).float().mean()):.2f}")
        return (f"segments: {ok}/{n} = {ok / max(n, 1):.2f} (regress {bad}, timeout {late}) | "
                + "; ".join(trace))

    @torch.no_grad()
    def full(seed=321, n=64):
        horizon = scenario_class(a.scenario).HORIZON
        torch.manual_seed(seed)
        cfg = EnvConfig(a.scenario, robots=a.robots, n_envs=n, horizon=horizon, mode="full")
        env = SubtaskEnv(cfg, tasks, tracker, seed=seed)
        out = env.reset()
        first = torch.full((env.n_worlds,), -1)
        ever: dict[str, torch.Tensor] = {}
        states = torch.zeros(8)
        for t in range(horizon):
            out = env.step(act(out))
            live = first < 0
            for w in env.worlds:
                for k, v in w.sc.progress().items():
                    ever[k] = ever.get(k, torch.zeros_like(v)) | (v & live)
                if t + 1 in (horizon // 2, horizon):
                    states += torch.bincount(w.q[live].flatten(), minlength=8)[:8].float()
            new = (out["terminated"] | out["truncated"]) & live
            first[new] = out["success"][new].long()
        prog = " ".join(f"{k} {float(v.float().mean()):.2f}" for k, v in ever.items())
        return (f"full task: {int((first == 1).sum())}/{env.n_worlds} | ever: {prog} | "
                f"robots of unfinished worlds per state (t = H/2, H): {states.tolist()}")

    t0 = time.time()
    for it in range(a.iters):
        r = trainer.iterate()
        print(f"it {r['iteration']:3d} frames {r['frames']:7d} wall {time.time() - t0:6.0f}s "
              f"reward {r['reward_mean']:+.4f} segments {r['segments']:4d} success "
              f"{r['segment_success']:.2f} loss obj {r['loss_objective']:+.3f} critic "
              f"{r['loss_critic']:.3f}", flush=True)
        if (it + 1) % a.eval_every == 0:
            print(segments(), flush=True)
            if a.full:
                print(full(), flush=True)
            if a.save:
                torch.save({"actor": trainer.actor.state_dict(),
                            "critic": trainer.critic.state_dict()}, a.save)
    print("load average", json.dumps(os.getloadavg()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
