""":class:`~clare.policy.rl_env.SubtaskEnv` as a TorchRL ``EnvBase``, so that TorchRL's own
collectors (``SyncDataCollector``, the Ray-based ``RayCollector`` of ``--workers N``) can step it.

Batch size ``[worlds]``; the group ``robot`` ``[worlds, robots]`` holds ``observation``, ``h``,
``action`` and ``reward``; ``done``/``terminated``/``truncated`` and ``success`` (the segment's
sub-task completed) are per world at the root (:func:`group_dones` copies them into the group as
the loss reads them, which gives :meth:`clare.policy.ppo.Trainer.collect`'s layout).

SubtaskEnv restarts a finished world inside ``step`` (tracker state included) and returns the
finished segment's last observation and h as ``final_observation``/``final_h``. Here ``_step``
returns those as ``next`` (so GAE bootstraps from the segment's own end) and keeps the restarted
worlds' observation, which ``_reset`` (called by TorchRL's auto-reset for the done worlds) hands
back: nothing is stepped twice, and the tracker never leaves SubtaskEnv.

The action written by the policy is the sampled TanhNormal action in [-1, 1]^3;
:func:`~clare.policy.network.env_action` turns it into the scenario's command here, so the
log-probabilities stay those of the sampled action, as in the in-process collection.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from clare.policy.network import GROUP, NetConfig, env_action
from clare.policy.rewards import RewardConfig
from clare.policy.rl_env import EnvConfig, SubtaskEnv


@dataclass(frozen=True)
class EnvSpec:
    """What a worker needs to build its own SubtaskEnv (picklable: Ray sends it). ``tracker``:
    the tracker's model directory (loaded in the worker: an ONNX encoder does not pickle) or the
    tracker object itself."""

    env: EnvConfig
    automata: tuple
    tracker: object
    reward: RewardConfig
    net: NetConfig
    seed: int

    def __call__(self) -> TorchRLSubtaskEnv:
        tracker = self.tracker
        if isinstance(tracker, str):
            from clare.policy.tracking import load_tracker

            tracker = load_tracker(tracker)
        torch.manual_seed(self.seed)  # the worker's action sampling
        return TorchRLSubtaskEnv(SubtaskEnv(self.env, list(self.automata), tracker, self.reward,
                                            seed=self.seed), self.net)


def _make_base():
    from torchrl.envs import EnvBase

    return EnvBase


class TorchRLSubtaskEnv(_make_base()):
    """The TorchRL view of one SubtaskEnv (module docstring)."""

    def __init__(self, env: SubtaskEnv, net: NetConfig) -> None:
        from torchrl.data import Bounded, Categorical, Composite, Unbounded

        w, n = env.n_worlds, env.n_robots
        super().__init__(batch_size=torch.Size([w]), device=env.device)
        self.sub = env
        self.net_cfg = net
        self.observation_spec = Composite({GROUP: Composite({
            "observation": Unbounded((w, n, env.obs_dim)),
            "h": Unbounded((w, n, env.h_dim))}, shape=(w, n)),
            "success": Categorical(2, (w, 1), dtype=torch.bool)}, shape=(w,))
        self.action_spec = Composite({GROUP: Composite({
            "action": Bounded(-1.0, 1.0, (w, n, net.action_dim))}, shape=(w, n))}, shape=(w,))
        self.reward_spec = Composite({GROUP: Composite({
            "reward": Unbounded((w, n, 1))}, shape=(w, n))}, shape=(w,))
        self.done_spec = Composite({k: Categorical(2, (w, 1), dtype=torch.bool)
                                    for k in ("done", "terminated", "truncated")}, shape=(w,))
        self._restarted: dict[str, torch.Tensor] | None = None

    def _obs_td(self, obs: torch.Tensor, h: torch.Tensor, success: torch.Tensor):
        from tensordict import TensorDict

        w, n = self.sub.n_worlds, self.sub.n_robots
        return TensorDict({GROUP: TensorDict({"observation": obs, "h": h}, batch_size=[w, n]),
                           "success": success[:, None]}, batch_size=[w], device=self.device)

    def _reset(self, tensordict=None, **kwargs):
        w = self.sub.n_worlds
        if tensordict is None or "_reset" not in tensordict.keys() or self._restarted is None:
            start = self.sub.reset()
        else:
            start = self._restarted  # SubtaskEnv restarted the done worlds in _step already
        out = self._obs_td(start["observation"], start["h"],
                           torch.zeros(w, dtype=torch.bool, device=self.device))
        for k in ("done", "terminated", "truncated"):
            out[k] = torch.zeros(w, 1, dtype=torch.bool, device=self.device)
        return out

    def _step(self, tensordict):
        action = tensordict[GROUP, "action"]
        nxt = self.sub.step(env_action(action, self.net_cfg))  # NaN guard inside
        self._restarted = {"observation": nxt["observation"], "h": nxt["h"]}
        out = self._obs_td(nxt["final_observation"], nxt["final_h"], nxt["success"])
        out[GROUP, "reward"] = nxt["reward"][..., None]
        term, trunc = nxt["terminated"][:, None], nxt["truncated"][:, None]
        out["terminated"], out["truncated"], out["done"] = term, trunc, term | trunc
        return out

    def _set_seed(self, seed: int | None) -> None:
        """The worlds are seeded when built (:class:`EnvSpec`); a collector's seed is ignored."""


def group_dones(data) -> None:
    """Copy the per-world ``done``/``terminated`` of a collected batch ``[..., steps]`` into the
    group ``robot`` (``[..., steps, robots, 1]``), where the loss and GAE read them."""
    n = data[GROUP].shape[-1]
    nxt = data["next"]
    for k in ("done", "terminated"):
        v = nxt[k]
        nxt[GROUP, k] = v.unsqueeze(-2).expand(*v.shape[:-1], n, 1).clone()
