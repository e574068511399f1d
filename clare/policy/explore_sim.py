"""Evaluating a trained exploration policy (thesis 3.5.2): episode lengths and coverage.

:func:`evaluate` runs ``episodes`` episodes of the policy's ``explore`` environment (the
configuration stored in its ``policy.json``) with deterministic actions (tanh of the TanhNormal's
location), in rounds of at most ``batch`` parallel worlds; every world of a round runs one episode
(its later restarts are not counted, so short episodes are not over-sampled). Each episode's
length is the step it found all its instructed targets, or the horizon. Coverage counts, per map
cell, the robot-steps spent there (all robots of the counted episodes), divided by the number of
episodes: the heat maps of figures 3.7/3.8 (:func:`write_heatmap`). Round ``k`` reseeds the
episodes at ``seed + k`` (:meth:`~clare.policy.explore_env.ExploreEnv.reseed`), so two policies
(with and without language) or two phrasings evaluated at one seed meet the same worlds: their
lengths compare episode by episode.

With ``instruction`` every robot reads that sentence's embedding (the targets still spawn from
the pool's labels: the heat map shows where the sentence sends the team); with ``label`` too,
the targets spawn from that label (the instruction is true); without an instruction each episode
reads its own label's generated sentence. ``spread`` is the team's spread over time (thesis
figure 3.8, right): at each step, the mean over the robots of the squared distance from the
team's centroid, in cells squared, averaged over the episodes still running at that step.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import torch

from clare.errors import SimulationError

if TYPE_CHECKING:
    from clare.explore.labels import ExploreLabel


@dataclass(frozen=True)
class ExploreEval:
    """Per-episode lengths and successes, the mean coverage per cell (grid x grid), the team's
    spread per step (module docstring; NaN where no episode still ran) and how many episodes
    ran at each step (``running``)."""

    lengths: np.ndarray
    found: np.ndarray
    coverage: np.ndarray
    instruction: str | None
    horizon: int
    spread: np.ndarray
    running: np.ndarray

    @property
    def mean_length(self) -> float:
        return float(self.lengths.mean())

    def to_json(self) -> dict:
        return {"episodes": int(len(self.lengths)), "instruction": self.instruction,
                "horizon": self.horizon, "length_mean": self.mean_length,
                "length_median": float(np.median(self.lengths)),
                "found_rate": float(self.found.mean()),
                "coverage": np.round(self.coverage, 4).tolist(),
                "spread": [None if not np.isfinite(v) else round(float(v), 4)
                           for v in self.spread]}


def env_config(meta: dict, **overrides):
    """The :class:`~clare.policy.explore_env.ExploreEnvConfig` stored in a policy's metadata,
    with ``overrides`` (None values ignored)."""
    from clare.policy.explore_env import ExploreEnvConfig

    if meta.get("scenario") != "explore":
        raise SimulationError(f"this policy was trained on {meta.get('scenario')!r}, "
                              "not on 'explore'")
    try:
        cfg = ExploreEnvConfig(**meta["env"])
    except (KeyError, TypeError) as err:
        raise SimulationError(f"the policy's explore environment is unreadable ({err})") \
            from None
    return replace(cfg, **{k: v for k, v in overrides.items() if v is not None})


def evaluate(policy, episodes: int, instruction: str | None = None, batch: int = 100,
             seed: int = 0, threads: int = 1, label: ExploreLabel | None = None,
             **overrides) -> ExploreEval:
    """Run ``episodes`` episodes of a :class:`~clare.policy.learned.LearnedPolicy` (module
    docstring) on ``threads`` torch threads (one, like training: small tensors on a shared
    CPU run many times slower on several); ``overrides``: fields of the environment config
    (robots, horizon, side, ...)."""
    from clare.threads import torch_threads

    with torch_threads(threads), torch.no_grad():
        return _evaluate(policy, episodes, instruction, batch, seed, label, overrides)


def _evaluate(policy, episodes: int, instruction: str | None, batch: int, seed: int,
              label: ExploreLabel | None, overrides: dict) -> ExploreEval:
    from clare.explore.rewards import RewardConfig
    from clare.policy.explore_env import ExploreEnv

    if episodes < 1 or batch < 1:
        raise SimulationError("episodes and batch must be >= 1")
    base = env_config(policy.meta, **overrides)
    dev = next(policy.actor.parameters()).device
    lengths: list[np.ndarray] = []
    found: list[np.ndarray] = []
    try:
        reward = RewardConfig(**policy.meta.get("reward", {}))
    except TypeError as err:
        raise SimulationError(f"the policy's reward config is unreadable ({err})") from None
    width = min(batch, episodes)
    env = ExploreEnv(replace(base, n_envs=width), reward, seed=seed, instruction=instruction,
                     label=label)
    if env.obs_dim != policy.config.obs_dim or env.h_dim != policy.config.h_dim:
        raise SimulationError(
            f"the policy reads {policy.config.obs_dim}-d observations and "
            f"{policy.config.h_dim}-d sentences, the environment gives {env.obs_dim} and "
            f"{env.h_dim}", hint="run it with the robots and window it was trained with")
    g = env.sc.grid
    visits = np.zeros(g * g)
    spread_sum, running = np.zeros(base.horizon), np.zeros(base.horizon)
    cell = env.sc.side / g
    left, rnd = episodes, 0
    while left > 0:
        env.reseed(seed + rnd)  # every round's worlds the same for any policy and sentences
        rnd += 1
        obs = env.reset()
        live = torch.arange(width) < left  # the last round counts only its first worlds
        counted = live.clone()
        length = torch.full((width,), base.horizon, dtype=torch.long)
        ok = torch.zeros(width, dtype=torch.bool)
        while bool(live.any()):
            action = policy.act(obs["observation"].to(dev), obs["h"].to(dev)).cpu()
            pos = env.sc.robot_pos().cpu()  # where the robots act this step
            visits += np.bincount(env.sc.cells(pos)[live].flatten().numpy(), minlength=g * g)
            var = ((pos - pos.mean(1, keepdim=True)) / cell).pow(2).sum(-1).mean(1)
            at = env.t.cpu().clamp(max=base.horizon - 1)[live].numpy()
            np.add.at(spread_sum, at, var[live].double().numpy())
            np.add.at(running, at, 1)
            nxt = env.step(action)
            ended = live & (nxt["terminated"] | nxt["truncated"])
            length = torch.where(ended, nxt["length"], length)
            ok = ok | (ended & nxt["terminated"])
            live = live & ~ended
            obs = nxt
        lengths.append(length[counted].numpy())
        found.append(ok[counted].numpy())
        left -= int(counted.sum())
    cov = (visits / episodes).reshape(g, g)
    with np.errstate(invalid="ignore", divide="ignore"):
        spread = spread_sum / running
    return ExploreEval(np.concatenate(lengths), np.concatenate(found), cov, instruction,
                       base.horizon, spread, running.astype(np.int64))


def heatmap_path(path: str | Path) -> Path:
    """``path`` as a heat map's file name (SimulationError unless it ends in .png)."""
    path = Path(path)
    if path.suffix.lower() != ".png":
        raise SimulationError(f"cannot write a heat map to {str(path)!r}",
                              hint="give a .png name")
    return path


def write_heatmap(result: ExploreEval, path: str | Path, title: str = "") -> Path:
    """The coverage grid as a PNG heat map (row 0 the north, as the ROI grids are drawn)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = heatmap_path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(4.2, 3.8))
    im = ax.imshow(result.coverage, cmap="viridis", origin="upper")
    fig.colorbar(im, ax=ax, label="robot-steps per episode")
    ax.set_xticks([])
    ax.set_yticks([])
    text = title or (result.instruction or "the generator's sentences")
    ax.set_title(f"{text[:60]}\n{len(result.lengths)} episodes, mean length "
                 f"{result.mean_length:.1f}", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_spread(results: dict[str, ExploreEval], path: str | Path, title: str = "",
                 least: float = 0.05) -> Path:
    """The team's spread per step (:attr:`ExploreEval.spread`), one line per result, drawn
    while at least ``least`` of its episodes still run (a mean over a few stragglers says
    little): how fast the team gathers in the area a prompt names (thesis figure 3.8, right)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = heatmap_path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(4.8, 3.4))
    for name, res in results.items():
        shown = np.where(res.running >= least * len(res.lengths), res.spread, np.nan)
        ax.plot(np.arange(len(shown)), shown, label=name)
    ax.set_xlabel(f"step (while >= {least:.0%} of the episodes run)")
    ax.set_ylabel("team spread (cells$^2$)")
    ax.set_title(title or "team spread over the running episodes", fontsize=8)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


__all__ = ["ExploreEval", "env_config", "evaluate", "heatmap_path", "write_heatmap",
           "write_spread"]
