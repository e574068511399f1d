"""Training throughput: clare's MAPPO on four flags against TorchRL's own MAPPO recipe on VMAS
``navigation``, at the same number of worlds, agents, frames per batch, epochs and minibatch,
measured side by side in one run (frames/s = env steps x worlds per second of collection plus
update; medians over iterations after a warm-up one)::

    python benchmarks/policy_throughput.py --tracker runs/ff-model --worlds 60 --agents 3 \\
        --steps 100 --epochs 10 --minibatch 400 --iterations 4

TorchRL side (its multi-agent PPO tutorial): ``VmasEnv("navigation")``, ``MultiAgentMLP`` 256x2
actor (shared parameters) and centralised critic, ``Collector`` (0.15's SyncDataCollector),
``ClipPPOLoss``, GAE.
clare side: :class:`clare.policy.ppo.Trainer` (GATv2 actor, MAPPO critic, tracker-conditioned
sub-task segments of the four four-flags tasks, worlds split evenly over the tasks). Both on one
torch thread.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import torch
from torch import nn

ROOT = Path(__file__).resolve().parents[1]


def torchrl_navigation(worlds: int, agents: int, steps: int, epochs: int, minibatch: int,
                       iterations: int, seed: int) -> list[float]:
    from tensordict.nn import NormalParamExtractor, TensorDictModule
    from torchrl.collectors import Collector
    from torchrl.envs.libs.vmas import VmasEnv
    from torchrl.modules import MultiAgentMLP, ProbabilisticActor, TanhNormal
    from torchrl.objectives import ClipPPOLoss, ValueEstimators

    torch.manual_seed(seed)
    env = VmasEnv(scenario="navigation", num_envs=worlds, continuous_actions=True,
                  max_steps=steps, n_agents=agents, device="cpu", seed=seed)
    obs_dim = env.observation_spec["agents", "observation"].shape[-1]
    act_dim = env.full_action_spec[env.action_key].shape[-1]
    actor_net = nn.Sequential(
        MultiAgentMLP(n_agent_inputs=obs_dim, n_agent_outputs=2 * act_dim, n_agents=agents,
                      centralised=False, share_params=True, depth=2, num_cells=256,
                      activation_class=nn.Tanh),
        NormalParamExtractor())
    actor = ProbabilisticActor(
        TensorDictModule(actor_net, in_keys=[("agents", "observation")],
                         out_keys=[("agents", "loc"), ("agents", "scale")]),
        in_keys=[("agents", "loc"), ("agents", "scale")], out_keys=[env.action_key],
        distribution_class=TanhNormal, distribution_kwargs={"low": -1.0, "high": 1.0},
        return_log_prob=True, log_prob_key=("agents", "action_log_prob"))
    critic = TensorDictModule(
        MultiAgentMLP(n_agent_inputs=obs_dim, n_agent_outputs=1, n_agents=agents,
                      centralised=True, share_params=True, depth=2, num_cells=256,
                      activation_class=nn.Tanh),
        in_keys=[("agents", "observation")], out_keys=[("agents", "state_value")])
    frames = worlds * steps
    collector = Collector(env, actor, frames_per_batch=frames,
                                  total_frames=frames * (iterations + 1), device="cpu")
    loss = ClipPPOLoss(actor_network=actor, critic_network=critic, clip_epsilon=0.2,
                       entropy_coeff=1e-4, normalize_advantage=False)
    loss.set_keys(reward=env.reward_key, action=env.action_key,
                  sample_log_prob=("agents", "action_log_prob"),
                  value=("agents", "state_value"), done=("agents", "done"),
                  terminated=("agents", "terminated"))
    loss.make_value_estimator(ValueEstimators.GAE, gamma=0.99, lmbda=0.9)
    opt = torch.optim.Adam(loss.parameters(), 3e-4)
    fps, collect = [], []
    t0 = time.perf_counter()
    for data in collector:
        collect.append(time.perf_counter() - t0)
        shape = data.get_item_shape(("next", env.reward_key))
        data.set(("next", "agents", "done"), data.get(("next", "done")).unsqueeze(-1).expand(shape))
        data.set(("next", "agents", "terminated"),
                 data.get(("next", "terminated")).unsqueeze(-1).expand(shape))
        with torch.no_grad():
            loss.value_estimator(data, params=loss.critic_network_params,
                                 target_params=loss.target_critic_network_params)
        flat = data.reshape(-1)
        for _ in range(epochs):
            perm = torch.randperm(flat.shape[0])
            for s in range(0, flat.shape[0] - minibatch + 1, minibatch):
                p = loss(flat[perm[s:s + minibatch]])
                total = p["loss_objective"] + p["loss_critic"] + p["loss_entropy"]
                opt.zero_grad()
                total.backward()
                torch.nn.utils.clip_grad_norm_(loss.parameters(), 1.0)
                opt.step()
        collector.update_policy_weights_()
        t1 = time.perf_counter()
        fps.append(frames / (t1 - t0))
        t0 = t1
    collector.shutdown()
    return fps[1:], collect[1:]


def clare_four_flags(tracker_dir: str, worlds: int, agents: int, steps: int, epochs: int,
                     minibatch: int, iterations: int, seed: int) -> list[float]:
    from clare.dsl import load_task
    from clare.policy.ppo import PPOConfig, Trainer
    from clare.policy.rl_env import EnvConfig
    from clare.policy.tracking import load_tracker

    tasks = [load_task(ROOT / "examples" / "tasks" / f"four_flags_{c}.clare")
             for c in ("red", "green", "blue", "purple")]
    per_task = max(1, worlds // len(tasks))
    trainer = Trainer(tasks, load_tracker(tracker_dir),
                      EnvConfig("four_flags", robots=agents, n_envs=per_task),
                      PPOConfig(steps=steps, epochs=epochs, minibatch=minibatch,
                                iterations=iterations + 1, seed=seed))
    rows = [trainer.iterate() for _ in range(iterations + 1)][1:]
    return [r["frames_per_s"] for r in rows], [r["collect_s"] for r in rows]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tracker", required=True)
    p.add_argument("--worlds", type=int, default=60)
    p.add_argument("--agents", type=int, default=3)
    p.add_argument("--steps", type=int, default=100)
    p.add_argument("--epochs", type=int, default=10)
    p.add_argument("--minibatch", type=int, default=400)
    p.add_argument("--iterations", type=int, default=4)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", default=None)
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    common = (args.worlds, args.agents, args.steps, args.epochs, args.minibatch,
              args.iterations, args.seed)
    nav, nav_collect = torchrl_navigation(*common)
    ours, ours_collect = clare_four_flags(args.tracker, *common)
    frames = args.worlds * args.steps
    out = {"config": vars(args), "torchrl_navigation_fps": nav, "clare_four_flags_fps": ours,
           "torchrl_median": statistics.median(nav), "clare_median": statistics.median(ours),
           # seconds per iteration: collection, and the rest (GAE + PPO epochs)
           "torchrl_collect_s": statistics.median(nav_collect),
           "torchrl_update_s": statistics.median(frames / f for f in nav)
           - statistics.median(nav_collect),
           "clare_collect_s": statistics.median(ours_collect),
           "clare_update_s": statistics.median(frames / f for f in ours)
           - statistics.median(ours_collect)}
    out["ratio"] = out["clare_median"] / out["torchrl_median"]
    print(f"TorchRL MAPPO, VMAS navigation: median {out['torchrl_median']:.0f} frames/s "
          f"{[round(x) for x in nav]}")
    print(f"clare MAPPO, four flags:        median {out['clare_median']:.0f} frames/s "
          f"{[round(x) for x in ours]}")
    print(f"ratio clare / TorchRL: {out['ratio']:.2f}")
    print(f"seconds per iteration, collect + update: TorchRL {out['torchrl_collect_s']:.1f} + "
          f"{out['torchrl_update_s']:.1f}, clare {out['clare_collect_s']:.1f} + "
          f"{out['clare_update_s']:.1f}")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
