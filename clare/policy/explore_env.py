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
labels, so the text is a hint, right or wrong); with ``label`` as well, every world's targets
spawn from that label: the instruction is true (figures 3.7/3.8 as the thesis shows them, the
team sent where the targets are).

With ``decoder`` (thesis 4.2's idea, issue 13: MiniLM alone barely carries the ROI's position)
the policy reads instead what a frozen D_phi reads from the sentence, each sentence decoded
once (:func:`decode`): (a) the decoded ROI grid (sigmoid of the 100 cell logits) as a third
channel of every robot's map, so the map head's local window sees "the instruction says here"
beside the visited and seen cells; (b) ``h`` = that grid || the colour, count and confidence
distributions || the robot's offset (x, y) to the grid's probability-weighted centroid (115-d).
Only D_phi's prediction from the words goes in, never the label. Without language both are
zeros, so the with/without comparison keeps one network.

An episode *terminates* when the team has covered all its instructed targets (the scenario's
``done``) and is *truncated* at ``horizon``; finished worlds restart on a fresh label at once
(``final_observation`` / ``final_h`` are the finished episode's last ones). Actions are the
holonomic force (worlds, robots, 2); the scenario's unused grip is sent as 0.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import torch

from clare.errors import SimulationError
from clare.explore.labels import ExploreLabel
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
    #: a frozen D_phi (``clare decoder train -o MODEL``; its path, :func:`with_decoder`): the
    #: policy then reads D_phi's decoding of the sentence, not g (module docstring); ``encoder``
    #: must be D_phi's own
    decoder: str | None = None
    #: sha256 of D_phi's weights (:func:`with_decoder`), checked when the environment loads it
    decoder_digest: str | None = None

    @property
    def map_channels(self) -> int:
        """Channels of the local map window: visited, seen, and with a decoder the decoded ROI
        grid."""
        return 2 if self.decoder is None else 3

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


def with_decoder(cfg: ExploreEnvConfig, path: str | Path) -> ExploreEnvConfig:
    """``cfg`` reading the D_phi at ``path`` (a ``MODEL`` of ``clare decoder train -o MODEL``,
    with or without its suffix): its absolute path, its weights' digest and its encoder."""
    from clare.decoder import io

    model, meta = _load_decoder(path)
    del model
    return replace(cfg, decoder=decoder_path(path), decoder_digest=io.digest(path),
                   encoder=str(meta.get("encoder")))


def decoder_path(path: str | Path) -> str:
    """How a config names the D_phi at ``path`` (with or without its suffix): the absolute
    path of its weights without the suffix."""
    from clare.decoder import io

    wpath, _ = io.paths(path)
    return str(wpath.resolve().with_suffix(""))


def _load_decoder(path: str | Path):
    from clare.decoder import io
    from clare.errors import SerializationError

    try:
        return io.load(path)
    except SerializationError as err:
        raise SimulationError(f"explore: cannot read the decoder: {err.message}",
                              hint=err.hint) from None


@dataclass(frozen=True)
class DecodedPrompt:
    """D_phi's reading of N sentences (thesis 4.2 applied to the exploration policy): the ROI
    grid's probabilities ``roi`` (N, 100), and ``summary`` (N, 13): the colour, count and
    confidence distributions. Never the labels: only the sentences go in."""

    roi: torch.Tensor
    summary: torch.Tensor

    @property
    def h_dim(self) -> int:
        """Per robot, h = roi (100) || summary (13) || the offset to the decoded ROI's
        centroid (2)."""
        return int(self.roi.shape[-1] + self.summary.shape[-1] + 2)


def decode(texts: list[str], cfg: ExploreEnvConfig) -> DecodedPrompt:
    """Run ``texts`` once through the frozen D_phi of ``cfg.decoder``
    (:func:`clare.decoder.predict.probabilities`)."""
    from clare.decoder import io
    from clare.decoder.predict import probabilities

    if cfg.decoder is None:
        raise SimulationError("explore: no decoder configured")
    if not io.paths(cfg.decoder)[0].is_file():
        raise SimulationError(f"explore: the policy's decoder {cfg.decoder} is not there",
                              hint="if it moved, give its new path: clare simulate explore "
                                   "--decoder MODEL")
    model, meta = _load_decoder(cfg.decoder)
    if cfg.decoder_digest is not None and \
            io.digest(cfg.decoder) != cfg.decoder_digest:
        raise SimulationError(f"explore: the decoder {cfg.decoder} is not the one this "
                              "configuration was made with (its weights changed)",
                              hint="train again, or restore that decoder")
    if str(meta.get("encoder")) != cfg.encoder:
        raise SimulationError(f"explore: the decoder reads {meta.get('encoder')!r} embeddings, "
                              f"the configuration's encoder is {cfg.encoder!r}",
                              hint="use with_decoder (the CLI's --decoder) to set both")
    g = embed(texts, cfg.encoder)
    if g.shape[-1] != model.dim:
        raise SimulationError(f"explore: the decoder reads {model.dim}-d embeddings, the "
                              f"encoder gives {g.shape[-1]}")
    p = {k: torch.as_tensor(v) for k, v in probabilities(model, g.numpy()).items()}
    return DecodedPrompt(p["roi"], torch.cat([p["colour"], p["count"], p["confidence"]], -1))


def embed(texts: list[str], encoder: str) -> torch.Tensor:
    """(len(texts), d) float32 embeddings by the named encoder (:func:`get_encoder`)."""
    from clare.distill.encoders import get_encoder

    enc = get_encoder(encoder, cache=not encoder.lower().startswith(("hash", "chash")))
    return torch.as_tensor(np.asarray(enc.encode(texts), dtype=np.float32))


class ExploreEnv:
    """The environment of the module docstring, batched over worlds x robots."""

    def __init__(self, cfg: ExploreEnvConfig, reward: RewardConfig | None = None,
                 seed: int = 0, device: str | torch.device = "cpu",
                 instruction: str | None = None,
                 label: ExploreLabel | None = None) -> None:
        from vmas import make_env

        from clare.policy.scenarios.explore import Scenario

        self.cfg = cfg
        self.reward_cfg = reward or RewardConfig()
        if not isinstance(self.reward_cfg, RewardConfig):
            raise SimulationError("explore: reward must be a clare.explore.rewards.RewardConfig")
        self.device = torch.device(device)
        if label is not None and not instruction:
            raise SimulationError("explore: a label is the truth of an instruction; give both")
        self.records = sentence_pool(cfg)
        labels = [label] * len(self.records) if label is not None else \
            [r.explore_label for r in self.records]
        texts = [instruction] * len(self.records) if instruction else \
            [r.text for r in self.records]
        self.decoded: DecodedPrompt | None = None
        extra = {}
        if cfg.decoder is None:
            emb = embed(texts, cfg.encoder).to(self.device)
            self.emb = emb if cfg.language else torch.zeros_like(emb)
        else:  # the decoded prompt: (a) the map's third channel, (b) h (module docstring)
            dec = decode(texts, cfg)
            if not cfg.language:
                dec = DecodedPrompt(torch.zeros_like(dec.roi), torch.zeros_like(dec.summary))
            self.decoded = DecodedPrompt(dec.roi.to(self.device), dec.summary.to(self.device))
            self.emb = torch.cat([self.decoded.roi, self.decoded.summary], -1)
            extra["prompt_maps"] = self.decoded.roi
        self.env = make_env(Scenario(), num_envs=cfg.n_envs, device=self.device, seed=seed,
                            clamp_actions=True, n_robots=cfg.robots, side=cfg.side,
                            window=cfg.window, language=cfg.language, labels=labels,
                            reward=self.reward_cfg, distractors=cfg.distractors, **extra)
        self.sc = self.env.scenario
        self.n_robots = cfg.robots
        self.n_worlds = cfg.n_envs
        self.obs_dim = int(self.sc.observation(self.sc.robots[0]).shape[-1])
        self.h_dim = int(self.emb.shape[-1]) if self.decoded is None else self.decoded.h_dim
        if self.decoded is not None:  # the decoded ROI's centroid (x, y) per pool entry
            self.centroid = self._centroids(self.decoded.roi)
        self.comm_radius = float(self.sc.COMM_RADIUS)
        self.htab: list[torch.Tensor] = []  # no automaton states: nothing to tabulate
        self.tracker = None
        #: the network settings this environment needs (the Trainer's defaults)
        self.net_defaults = {"window": cfg.window, "action_dim": 2, "grip": "box",
                             "map_channels": cfg.map_channels}
        self.t = torch.zeros(cfg.n_envs, dtype=torch.long, device=self.device)
        self.reseed(seed)

    def reseed(self, seed: int) -> None:
        """Restart every random draw of the episodes (labels, spawns) at ``seed``: the next
        :meth:`reset` sets up the same worlds for every environment reseeded alike, whatever
        the policy and the sentences (a paired comparison). VMAS keeps one random state for
        all its environments: reseed right before the reset."""
        self.env.seed(seed)
        self.sc.reseed(seed)

    def _centroids(self, roi: torch.Tensor) -> torch.Tensor:
        """(N, 2) probability-weighted centroids (x, y) of (N, grid^2) ROI grids, in the
        arena's coordinates (row 0 the north); (0, 0) for an all-zero grid."""
        g, side = self.sc.grid, self.sc.side
        idx = torch.arange(g * g, device=roi.device)
        x = -side / 2 + (idx % g + 0.5) * side / g
        y = side / 2 - (idx // g + 0.5) * side / g
        mass = roi.sum(-1, keepdim=True)
        xy = torch.stack([roi @ x, roi @ y], -1) / mass.clamp_min(1e-6)
        return torch.where(mass > 0, xy, 0.0)

    def _gather(self) -> dict[str, torch.Tensor]:
        obs = torch.stack([self.sc.observation(r) for r in self.sc.robots], dim=1)
        h = self.emb[self.sc.label_idx][:, None].expand(-1, self.n_robots, -1)
        if self.decoded is not None:  # || the robot-relative offset to the decoded centroid
            off = self.centroid[self.sc.label_idx][:, None] - self.sc.robot_pos()
            if not self.cfg.language:
                off = torch.zeros_like(off)
            h = torch.cat([h, off], -1)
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


__all__ = ["DecodedPrompt", "ExploreEnv", "ExploreEnvConfig", "decode", "embed",
           "sentence_pool", "with_decoder"]
