"""The training environment of the exploration policy (thesis 3.4, 3.5.2): episodes of ``explore``.

The smallest adapter that lets :class:`clare.policy.ppo.Trainer` train on the ``explore``
scenario: the same ``reset()`` / ``step(actions)`` dicts as
:class:`~clare.policy.rl_env.SubtaskEnv` (leading dims worlds x robots), but whole episodes
instead of sub-task segments and no automaton. Each world's episode is one exploration label of a
pool of sentence-label pairs from the offline generator (:func:`clare.explore.describe.generate`);
the scenario spawns that label's targets and pays equations 3.3-3.9, and every robot's ``h`` is
the embedding g = E(c) of the label's sentence (one embedding per world, the encoder's, default
all-MiniLM-L6-v2). ``language=False`` (the no-prompt baseline of figure 3.6) drops the heading
term of the reward and gives the policy g = 0. An ``instruction`` replaces every world's sentence
by one text (``clare simulate explore --instruction``; the targets still come from the pool's
labels).

An episode *terminates* when the team has covered all its instructed targets (the scenario's
``done``) and is *truncated* at ``horizon``; finished worlds restart on a fresh label at once
(``final_observation`` / ``final_h`` are the finished episode's last ones). Actions are the
holonomic force (worlds, robots, 2); the scenario's unused grip is sent as 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from clare.errors import SimulationError
from clare.explore.rewards import RewardConfig


@dataclass(frozen=True)
class ExploreEnvConfig:
    """Exploration environment sizes (shrink for tests)."""

    scenario: str = "explore"
    robots: int = 3
    n_envs: int = 16
    horizon: int = 200  # steps per episode
    side: float = 2.0  # arena side (the map sizes of figure 3.6)
    window: int = 3  # L of the local map window (thesis 3.4.2)
    language: bool = True
    encoder: str = "all-MiniLM-L6-v2"
    pool: int = 256  # sentence-label pairs the episodes draw from
    split: str = "train"  # the lexicon part that phrases the pool's labels (sentence_pool)
    sentence_seed: int = 0
    distractors: int = 3

    def __post_init__(self) -> None:
        if self.scenario != "explore":
            raise SimulationError(f"ExploreEnvConfig is for 'explore', got {self.scenario!r}")
        if self.n_envs < 1 or self.horizon < 1 or not 1 <= self.robots <= 16:
            raise SimulationError("n_envs and horizon must be >= 1, robots in 1..16")
        if self.pool < 1:
            raise SimulationError(f"pool must be >= 1, got {self.pool}")
        if self.split not in ("train", "heldout"):
            raise SimulationError(f"split must be 'train' or 'heldout', got {self.split!r}")


def sentence_pool(cfg: ExploreEnvConfig) -> list:
    """The ``pool`` sentence-label pairs (deterministic): the training lexicon's; with
    ``split="heldout"`` the same labels phrased by the held-out templates and lexicon
    (:func:`clare.explore.describe.rephrase`), so that an evaluation at the same seed runs the
    same episodes and only the words differ (the unseen-phrasing probe of issue 13)."""
    from clare.explore.describe import generate, rephrase

    records = generate(cfg.pool, "train", cfg.sentence_seed)
    if not records:
        raise SimulationError("the sentence generator gave no sentences")
    if cfg.split == "heldout":
        records = rephrase(records, "heldout", cfg.sentence_seed)
    return records


def embed(texts: list[str], encoder: str) -> torch.Tensor:
    """(len(texts), d) float32 embeddings by the named encoder (:func:`get_encoder`)."""
    from clare.distill.encoders import get_encoder

    enc = get_encoder(encoder, cache=not encoder.lower().startswith(("hash", "chash")))
    return torch.as_tensor(np.asarray(enc.encode(texts), dtype=np.float32))


class ExploreEnv:
    """The environment of the module docstring, batched over worlds x robots."""

    def __init__(self, cfg: ExploreEnvConfig, reward: RewardConfig | None = None,
                 seed: int = 0, device: str | torch.device = "cpu",
                 instruction: str | None = None) -> None:
        from vmas import make_env

        from clare.policy.scenarios.explore import Scenario

        self.cfg = cfg
        self.reward_cfg = reward or RewardConfig()
        if not isinstance(self.reward_cfg, RewardConfig):
            raise SimulationError("explore: reward must be a clare.explore.rewards.RewardConfig")
        self.device = torch.device(device)
        self.records = sentence_pool(cfg)
        texts = [instruction] * len(self.records) if instruction else \
            [r.text for r in self.records]
        emb = embed(texts, cfg.encoder).to(self.device)
        self.emb = emb if cfg.language else torch.zeros_like(emb)
        self.env = make_env(Scenario(), num_envs=cfg.n_envs, device=self.device, seed=seed,
                            clamp_actions=True, n_robots=cfg.robots, side=cfg.side,
                            window=cfg.window, language=cfg.language,
                            labels=[r.explore_label for r in self.records],
                            reward=self.reward_cfg, distractors=cfg.distractors)
        self.sc = self.env.scenario
        self.n_robots = cfg.robots
        self.n_worlds = cfg.n_envs
        self.obs_dim = int(self.sc.observation(self.sc.robots[0]).shape[-1])
        self.h_dim = int(self.emb.shape[-1])
        self.comm_radius = float(self.sc.COMM_RADIUS)
        self.htab: list[torch.Tensor] = []  # no automaton states: nothing to tabulate
        self.tracker = None
        #: the network settings this environment needs (the Trainer's defaults)
        self.net_defaults = {"window": cfg.window, "action_dim": 2, "grip": "box"}
        self.t = torch.zeros(cfg.n_envs, dtype=torch.long, device=self.device)
        self.reseed(seed)

    def reseed(self, seed: int) -> None:
        """Restart every random draw of the episodes (labels, spawns) at ``seed``: the next
        :meth:`reset` sets up the same worlds for every environment reseeded alike, whatever
        the policy and the sentences (a paired comparison). VMAS keeps one random state for
        all its environments: reseed right before the reset."""
        self.env.seed(seed)
        self.sc.reseed(seed)

    def _gather(self) -> dict[str, torch.Tensor]:
        obs = torch.stack([self.sc.observation(r) for r in self.sc.robots], dim=1)
        h = self.emb[self.sc.label_idx][:, None].expand(-1, self.n_robots, -1)
        return {"observation": obs, "h": h}

    def reset(self) -> dict[str, torch.Tensor]:
        self.env.reset(return_observations=False)
        self.t = torch.zeros_like(self.t)
        return self._gather()

    def step(self, actions: torch.Tensor) -> dict[str, torch.Tensor]:
        """``actions`` (worlds, robots, 2) in [-1, 1] (a third, grip column is ignored)."""
        if not bool(torch.isfinite(actions).all()):
            raise SimulationError("non-finite action from the policy (NaN guard): refusing "
                                  "to step the simulator")
        force = actions[..., :2]
        u = torch.cat([force, torch.zeros_like(force[..., :1])], -1)
        _obs, rews, dones, _info = self.env.step([u[:, i] for i in range(self.n_robots)])
        self.t = self.t + 1
        term = dones.bool()
        trunc = ~term & (self.t >= self.cfg.horizon)
        final = self._gather()
        out_len = self.t.clone()
        ended = term | trunc
        for i in ended.nonzero().flatten().tolist():
            self.env.reset_at(i, return_observations=False)
        self.t = torch.where(ended, 0, self.t)
        out = self._gather()
        out.update(reward=torch.stack(list(rews), dim=1), terminated=term, truncated=trunc,
                   success=term, final_observation=final["observation"],
                   final_h=final["h"], length=out_len)
        return out


__all__ = ["ExploreEnv", "ExploreEnvConfig", "embed", "sentence_pool"]
