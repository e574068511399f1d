"""SubtaskEnv as a TorchRL EnvBase (clare.policy.torchrl_env): TorchRL's own collector on it
gives, bit for bit, the batch of the in-process Trainer.collect (same seed), auto-resets
included."""

from __future__ import annotations

import test_learned_policy as learned
import torch
from test_learned_policy import NET, _ppo

from clare.policy.ppo import Trainer
from clare.policy.rewards import RewardConfig
from clare.policy.rl_env import EnvConfig
from clare.policy.torchrl_env import EnvSpec, group_dones

SHORT = EnvConfig("four_flags", robots=3, n_envs=2, horizon=3)  # segments end inside 6 steps

# the tiny four-flags tracker and tasks of test_learned_policy (module-scoped fixtures)
tracker_dir, tracker, tasks = learned.tracker_dir, learned.tracker, learned.tasks


def test_torchrl_collector_gives_the_in_process_batch(tracker, tasks, tracker_dir):
    from torchrl.collectors import Collector

    trainer = Trainer(tasks, tracker, SHORT, _ppo(), net_overrides=NET)
    torch.manual_seed(0)
    ref, ended, succeeded = trainer.collect()
    # EnvSpec seeds torch (the worker's sampling) as the Trainer did before its first collect
    env = EnvSpec(SHORT, tuple(tasks), str(tracker_dir), RewardConfig(), trainer.net_cfg, 0)()
    torch.manual_seed(0)
    collector = Collector(env, trainer.actor, frames_per_batch=env.batch_size[0] * 6,
                          total_frames=-1, auto_register_policy_transforms=False)
    data = next(iter(collector))
    collector.shutdown()
    assert data.batch_size == ref.batch_size == torch.Size([8, 6])
    assert ended == int(data["next", "done"].sum()) >= 8  # every world restarted at least once
    assert succeeded == int(data["next", "success"].sum())
    group_dones(data)
    for key in ref.keys(True, True):
        assert torch.equal(ref[key], data[key]), key
