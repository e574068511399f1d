"""Training the learned policy with TorchRL's PPO: MAPPO (or IPPO) on sub-task segments.

One iteration (thesis 4.3, 4.7):

1. collect ``steps`` steps of every world of :class:`~clare.policy.rl_env.SubtaskEnv` with the
   stochastic actor into a TensorDict ``[worlds, steps]`` in TorchRL's layout (group ``robot``,
   ``next`` sub-dict, done/terminated per robot; a finished segment's ``next`` observation and h
   are its last ones, before the world restarts); with ``workers`` (``--workers N``) the
   worlds are split over N Ray workers and collected by TorchRL's ``RayCollector`` into the
   same batch (:mod:`clare.policy.ray_collect`);
2. generalised advantage estimation (TorchRL ``GAE``; truncated segments bootstrap from the
   critic, terminated ones do not);
3. ``epochs`` passes of TorchRL's ``ClipPPOLoss`` (objective + critic + entropy) over shuffled
   minibatches, Adam, gradient clipping. A minibatch whose loss is not finite is skipped and
   counted (``nan_skips``), never applied.

Stopping: after ``iterations``, ``frames`` (env steps x worlds) or ``budget_s`` seconds of wall
time, whichever comes first (the budget is checked between iterations). A ``frames`` or
``iterations`` limit is deterministic on CPU: the same seed gives the same weights (tested
in-process; with workers not tested).

Checkpoints (:mod:`clare.policy.checkpoint`) every ``save_every`` iterations and at the end, a
learning curve ``curve.csv`` and ``curve.png`` in the output directory, and in ``best/`` the
policy at the checkpoint whose last ``BEST_WINDOW`` iterations succeeded in the largest share of
their (stochastic) training segments: a run can peak and decline (docs/benchmarks.md, *fourth
round*), and the last checkpoint is then not the one to run.
"""

from __future__ import annotations

import csv
import math
import random
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from clare.errors import SerializationError, SimulationError
from clare.policy.checkpoint import (
    TRAIN_STATE,
    WEIGHTS,
    load_into,
    load_policy,
    load_train_state,
    save_policy,
)
from clare.policy.network import GROUP, NetConfig, build, env_action
from clare.policy.rewards import RewardConfig
from clare.policy.rl_env import EnvConfig, SubtaskEnv

CURVE_FIELDS = ("iteration", "frames", "wall_s", "frames_per_s", "reward_mean",
                "segments", "segment_success", "loss_objective", "loss_critic",
                "loss_entropy", "nan_skips")


@dataclass(frozen=True)
class PPOConfig:
    """PPO hyper-parameters and limits (shrink for tests)."""

    steps: int = 32  # steps per world per iteration
    epochs: int = 4
    minibatch: int = 512  # (world, step) samples per minibatch
    lr: float = 3e-4
    gamma: float = 0.99
    lmbda: float = 0.95
    clip: float = 0.2
    entropy: float = 1e-3
    critic_coeff: float = 1.0
    max_grad_norm: float = 1.0
    iterations: int | None = None
    frames: int | None = None
    budget_s: float | None = None
    save_every: int = 10
    seed: int = 0
    device: str = "cpu"
    threads: int = 1
    #: collect in this many Ray workers (:mod:`clare.policy.ray_collect`); None: in-process
    workers: int | None = None
    address: str | None = None  # the Ray cluster the workers run on (None: a local Ray)

    def __post_init__(self) -> None:
        if self.steps < 1 or self.epochs < 1 or self.minibatch < 1:
            raise SimulationError("steps, epochs and minibatch must be >= 1")
        if self.workers is not None and self.workers < 1:
            raise SimulationError(f"workers must be >= 1, got {self.workers}")
        if self.iterations is None and self.frames is None and self.budget_s is None:
            raise SimulationError("give iterations, frames or a budget")


@dataclass
class TrainResult:
    """``iterations`` and ``frames`` in total (a resumed run's included); ``session_frames``
    and ``wall_s`` of this call only, so ``frames_per_s`` is this call's speed."""

    directory: Path
    iterations: int
    frames: int
    wall_s: float
    curve: list[dict] = field(default_factory=list)
    session_frames: int | None = None
    best: dict | None = None  # the best checkpoint's windowed success, iteration, frames

    @property
    def frames_per_s(self) -> float:
        n = self.frames if self.session_frames is None else self.session_frames
        return n / max(self.wall_s, 1e-9)


def _task_info(automata) -> list[dict]:
    from clare.automata.canonical import content_hash

    return [{"name": a.name, "hash": content_hash(a), "task": a.task,
             "states": [s.name for s in a.states]} for a in automata]


def _rng_state() -> dict[str, torch.Tensor]:
    np_state = np.random.get_state()
    return {"rng.torch": torch.random.get_rng_state(),
            "rng.numpy_keys": torch.as_tensor(np_state[1].astype(np.int64)),
            "rng.numpy_pos": torch.tensor([np_state[2]], dtype=torch.int64)}


def _set_rng_state(state: dict[str, torch.Tensor]) -> None:
    torch.random.set_rng_state(state["rng.torch"])
    np.random.set_state(("MT19937", state["rng.numpy_keys"].numpy().astype(np.uint32),
                         int(state["rng.numpy_pos"][0]), 0, 0.0))


def _flatten_optimizer(opt: torch.optim.Optimizer) -> dict[str, torch.Tensor]:
    out = {}
    for pid, st in opt.state_dict()["state"].items():
        for k, v in st.items():
            out[f"opt.{pid}.{k}"] = v if torch.is_tensor(v) else torch.tensor(v)
    return out


def _restore_optimizer(opt: torch.optim.Optimizer, flat: dict[str, torch.Tensor]) -> None:
    sd = opt.state_dict()
    state: dict[int, dict[str, torch.Tensor]] = {}
    for key, v in flat.items():
        if not key.startswith("opt."):
            continue
        _, pid, name = key.split(".", 2)
        state.setdefault(int(pid), {})[name] = v
    sd["state"] = state
    opt.load_state_dict(sd)


def make_env(env_cfg, automata, tracker, reward, seed: int, device: torch.device):
    """The environment a config names: :class:`~clare.policy.explore_env.ExploreEnv` for an
    :class:`~clare.policy.explore_env.ExploreEnvConfig` (the exploration policy, thesis 3.4:
    whole episodes, no automaton, h the sentence embedding), else
    :class:`~clare.policy.rl_env.SubtaskEnv` (sub-task segments, thesis 4.3)."""
    from clare.policy.explore_env import ExploreEnv, ExploreEnvConfig

    if isinstance(env_cfg, ExploreEnvConfig):
        if automata or tracker is not None:
            raise SimulationError("the explore policy trains on no task and no tracker")
        return ExploreEnv(env_cfg, reward, seed=seed, device=device)
    return SubtaskEnv(env_cfg, automata, tracker, reward or RewardConfig(), seed=seed,
                      device=device)


class Trainer:
    """State of one training run (networks, optimiser, env, curve)."""

    def __init__(self, automata, tracker, env_cfg: EnvConfig, ppo: PPOConfig,
                 net_overrides: dict | None = None, reward: RewardConfig | None = None,
                 out: Path | None = None, tracker_dir: str | None = None) -> None:
        from torchrl.objectives import ClipPPOLoss, ValueEstimators

        self.ppo = ppo
        self.env_cfg = env_cfg
        self.device = torch.device(ppo.device)
        if self.device.type == "cuda" and not torch.cuda.is_available():
            raise SimulationError("--device cuda: no CUDA device is available")
        self.automata = automata
        self.tracker_dir = tracker_dir
        self.out = out
        torch.manual_seed(ppo.seed)
        np.random.seed(ppo.seed)
        random.seed(ppo.seed)
        self.env = make_env(env_cfg, automata, tracker, reward, ppo.seed, self.device)
        self.reward_cfg = self.env.reward_cfg
        self.net_cfg = NetConfig(obs_dim=self.env.obs_dim, h_dim=self.env.h_dim,
                                 n_robots=env_cfg.robots, radius=self.env.comm_radius,
                                 **{**self.env.net_defaults, **(net_overrides or {})})
        self.actor, self.critic = build(self.net_cfg)
        self.actor.to(self.device)
        self.critic.to(self.device)
        self.loss = ClipPPOLoss(actor_network=self.actor, critic_network=self.critic,
                                clip_epsilon=ppo.clip, entropy_coeff=ppo.entropy,
                                critic_coeff=ppo.critic_coeff, normalize_advantage=True)
        self.loss.set_keys(reward=(GROUP, "reward"), action=(GROUP, "action"),
                           sample_log_prob=(GROUP, "action_log_prob"),
                           value=(GROUP, "state_value"), done=(GROUP, "done"),
                           terminated=(GROUP, "terminated"))
        self.loss.make_value_estimator(ValueEstimators.GAE, gamma=ppo.gamma, lmbda=ppo.lmbda)
        self.opt = torch.optim.Adam(self.loss.parameters(), lr=ppo.lr)
        self.gen = torch.Generator(device="cpu").manual_seed(ppo.seed + 1)
        self.iteration = 0
        self.frames = 0
        self.wall_s = 0.0
        self.best: dict | None = None  # the best checkpoint so far (save)
        self.curve: list[dict] = []
        self.obs = None
        self.tracker = tracker
        self.remote = None  # the RayCollection of ppo.workers, started by the first collect
        if ppo.workers is not None:
            if not isinstance(self.env, SubtaskEnv):
                raise SimulationError("--workers collects sub-task segments only",
                                      hint="train the explore policy in this process")
            if env_cfg.n_envs % ppo.workers:
                raise SimulationError(f"{env_cfg.n_envs} worlds per task do not split over "
                                      f"{ppo.workers} workers",
                                      hint="give a number of envs that the workers divide")
            if self.device.type != "cpu":
                raise SimulationError("--workers collects on CPU workers: use --device cpu")

    # -- collection --------------------------------------------------------------------------

    def worker_specs(self) -> list:
        """What each Ray worker builds (:mod:`clare.policy.ray_collect`): its share of the
        worlds and its own seed; the tracker by its directory where there is one."""
        from dataclasses import replace

        from clare.policy.ray_collect import worker_seed
        from clare.policy.torchrl_env import EnvSpec

        n = self.ppo.workers
        share = replace(self.env_cfg, n_envs=self.env_cfg.n_envs // n)
        # by its absolute directory (a worker need not share this process's working directory)
        tracker = str(Path(self.tracker_dir).resolve()) if self.tracker_dir is not None \
            else self.tracker
        return [EnvSpec(share, tuple(self.automata), tracker, self.reward_cfg, self.net_cfg,
                        worker_seed(self.ppo.seed, k)) for k in range(n)]

    def close(self) -> None:
        """Stop the Ray workers (if any)."""
        if self.remote is not None:
            self.remote.close()
            self.remote = None

    @torch.no_grad()
    def collect(self):
        """One rollout of ``steps`` steps of every world -> TensorDict [worlds, steps]: here,
        or in the Ray workers of ``ppo.workers``."""
        from tensordict import TensorDict

        if self.ppo.workers is not None:
            if self.remote is None:
                from clare.policy.ray_collect import RayCollection

                self.remote = RayCollection(self.worker_specs(), self.actor, self.ppo.steps,
                                            self.ppo.address)
            return self.remote.collect()
        from torchrl.envs.utils import ExplorationType, set_exploration_type

        if self.obs is None:
            self.obs = self.env.reset()
        w, n = self.env.n_worlds, self.env.n_robots
        rows = []
        ended = succeeded = 0
        with set_exploration_type(ExplorationType.RANDOM):
            for _ in range(self.ppo.steps):
                td = TensorDict({GROUP: TensorDict(
                    {"observation": self.obs["observation"], "h": self.obs["h"]},
                    batch_size=[w, n])}, batch_size=[w], device=self.device)
                td = self.actor(td)
                action = td[GROUP, "action"]
                if not bool(torch.isfinite(action).all()):
                    raise SimulationError(
                        "the policy produced a non-finite action (NaN guard): training "
                        "stopped before it reached the simulator",
                        hint="lower the learning rate or resume from the last checkpoint")
                nxt = self.env.step(env_action(action, self.net_cfg))
                done = nxt["terminated"] | nxt["truncated"]
                ended += int(done.sum())
                succeeded += int(nxt["success"].sum())
                td["next"] = TensorDict({GROUP: TensorDict({
                    "observation": nxt["final_observation"],
                    "h": nxt["final_h"],
                    "reward": nxt["reward"][..., None],
                    "done": done[:, None, None].expand(w, n, 1).clone(),
                    "terminated": nxt["terminated"][:, None, None].expand(w, n, 1).clone(),
                }, batch_size=[w, n])}, batch_size=[w], device=self.device)
                rows.append(td)
                self.obs = nxt
        data = torch.stack(rows, dim=1)
        return data, ended, succeeded

    # -- one iteration -----------------------------------------------------------------------

    def iterate(self) -> dict:
        t0 = time.perf_counter()
        data, ended, succeeded = self.collect()
        collect_s = time.perf_counter() - t0
        with torch.no_grad():
            self.loss.value_estimator(data, params=self.loss.critic_network_params,
                                      target_params=self.loss.target_critic_network_params)
        flat = data.reshape(-1)
        total = flat.shape[0]
        sums = {"loss_objective": 0.0, "loss_critic": 0.0, "loss_entropy": 0.0}
        count = skips = 0
        mb = min(self.ppo.minibatch, total)
        for _ in range(self.ppo.epochs):
            perm = torch.randperm(total, generator=self.gen)
            for start in range(0, total - mb + 1, mb):
                batch = flat[perm[start:start + mb].to(self.device)]
                parts = self.loss(batch)
                loss = parts["loss_objective"] + parts["loss_critic"] + parts["loss_entropy"]
                if not bool(torch.isfinite(loss)):
                    skips += 1
                    continue
                self.opt.zero_grad()
                loss.backward()
                torch.nn.utils.clip_grad_norm_(self.loss.parameters(), self.ppo.max_grad_norm)
                self.opt.step()
                for k in sums:
                    sums[k] += float(parts[k].detach())
                count += 1
        frames = total  # worlds x steps (the workers' shares together)
        self.frames += frames
        self.iteration += 1
        dt = time.perf_counter() - t0
        self.wall_s += dt
        row = {
            "iteration": self.iteration, "frames": self.frames, "wall_s": round(self.wall_s, 3),
            "frames_per_s": round(frames / max(dt, 1e-9), 1),
            "reward_mean": float(data["next", GROUP, "reward"].mean()),
            "segments": ended,
            "segment_success": succeeded / ended if ended else float("nan"),
            **{k: (v / count if count else float("nan")) for k, v in sums.items()},
            "nan_skips": skips,
            "collect_s": round(collect_s, 3),  # not in curve.csv: the throughput benchmark's
        }
        self.curve.append(row)
        return row

    # -- persistence -------------------------------------------------------------------------

    def weights(self) -> dict[str, torch.Tensor]:
        out = {f"actor.{k}": v for k, v in self.actor.module[0].module.state_dict().items()}
        out.update({f"critic.{k}": v for k, v in self.critic.module.state_dict().items()})
        for k, t in enumerate(self.env.htab):
            out[f"htab.{k}"] = t.contiguous()
        return out

    def meta(self) -> dict[str, Any]:
        import clare

        return {
            "clare": clare.__version__, "torch": torch.__version__,
            "scenario": self.env_cfg.scenario, "robots": self.env_cfg.robots,
            "tasks": _task_info(self.automata),
            "net": self.net_cfg.to_json(), "env": asdict(self.env_cfg),
            "reward": asdict(self.reward_cfg),
            "ppo": {k: v for k, v in asdict(self.ppo).items()},
            "tracker": {"dir": self.tracker_dir,
                        "family": list(getattr(self.env.tracker, "tasks", ()) or ())},
            "iteration": self.iteration, "frames": self.frames, "wall_s": self.wall_s,
            "best": self.best,
        }

    def save(self, directory: Path) -> None:
        """The checkpoint (resumable), the curve, and ``best/`` when this one is the best."""
        w = windowed_success(self.curve)
        if w is not None and (self.best is None or w > self.best["success"]):
            self.best = {"success": w, "iteration": self.iteration, "frames": self.frames,
                         "window": BEST_WINDOW}
            save_policy(directory / BEST, self.weights(), self.meta())
        state = _flatten_optimizer(self.opt)
        state.update(_rng_state())
        state["gen"] = self.gen.get_state()
        save_policy(directory, self.weights(), self.meta(), state)
        write_curve(directory, self.curve)

    def resume(self, directory: Path) -> None:
        weights, meta = load_policy(directory)
        hint = "resume with the options of the original run, or use a new -o"
        if meta.get("scenario") != self.env_cfg.scenario:
            raise SerializationError(f"{directory / WEIGHTS}: trained on scenario "
                                     f"{meta.get('scenario')!r}, cannot resume this run on "
                                     f"{self.env_cfg.scenario!r}", hint=hint)
        try:
            stored = asdict(NetConfig.from_json(meta.get("net") or {}))
        except (TypeError, SimulationError) as err:
            raise SerializationError(f"{directory / 'policy.json'}: bad network config ({err})",
                                     hint=hint) from None
        diff = [f"{k} {stored[k]!r} -> {v!r}" for k, v in asdict(self.net_cfg).items()
                if stored[k] != v]
        if diff:
            raise SerializationError(f"{directory / WEIGHTS}: trained with another network "
                                     f"({', '.join(diff)}), cannot resume this run", hint=hint)
        if [t["hash"] for t in meta.get("tasks", [])] != \
                [t["hash"] for t in _task_info(self.automata)]:
            raise SerializationError(f"{directory / WEIGHTS}: trained on other tasks")
        path = directory / WEIGHTS
        load_into(self.actor.module[0].module, weights, "actor", path)
        load_into(self.critic.module, weights, "critic", path)
        state = load_train_state(directory)
        try:
            _restore_optimizer(self.opt, state)
            _set_rng_state(state)
            self.gen.set_state(state["gen"])
        except (KeyError, ValueError, RuntimeError) as err:
            raise SerializationError(f"{directory / TRAIN_STATE}: unusable ({err})") from None
        self.iteration = int(meta["iteration"])
        self.frames = int(meta["frames"])
        self.wall_s = float(meta["wall_s"])
        self.curve = read_curve(directory)
        self.best = meta.get("best")


BEST_WINDOW = 15  # iterations pooled for best/ (about 300 segments at 16 worlds per task)
BEST = "best"  # the best checkpoint's subdirectory


def windowed_success(curve: list[dict], window: int = BEST_WINDOW) -> float | None:
    """The share of the segments ended in the last ``window`` iterations that succeeded (None
    before ``window`` iterations, or when none ended)."""
    rows = curve[-window:]
    n = sum(int(r["segments"]) for r in rows)
    if len(rows) < window or n == 0:
        return None
    return sum(float(r["segment_success"]) * int(r["segments"]) for r in rows
               if int(r["segments"])) / n


def write_curve(directory: Path, curve: list[dict]) -> None:
    """``curve.csv`` and ``curve.png`` (reward and segment success against frames)."""
    directory.mkdir(parents=True, exist_ok=True)
    with open(directory / "curve.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=CURVE_FIELDS)
        w.writeheader()
        for row in curve:
            w.writerow({k: row.get(k) for k in CURVE_FIELDS})
    if not curve:
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = [r["frames"] for r in curve]
    fig, ax = plt.subplots(1, 2, figsize=(9, 3.2))
    ax[0].plot(x, [r["reward_mean"] for r in curve])
    ax[0].set_xlabel("frames")
    ax[0].set_ylabel("mean reward per robot-step")
    succ = [r["segment_success"] for r in curve]
    ax[1].plot(x, [s if s == s else math.nan for s in succ])
    ax[1].set_xlabel("frames")
    ax[1].set_ylabel("sub-task success (segments)")
    ax[1].set_ylim(0, 1)
    fig.tight_layout()
    fig.savefig(directory / "curve.png", dpi=110)
    plt.close(fig)


def read_curve(directory: Path) -> list[dict]:
    path = directory / "curve.csv"
    if not path.is_file():
        return []
    out = []
    with open(path) as f:
        for row in csv.DictReader(f):
            out.append({k: (float(v) if k not in ("iteration", "frames", "segments",
                                                 "nan_skips") else int(float(v)))
                        for k, v in row.items()})
    return out


def train(automata, tracker, out: Path, env_cfg: EnvConfig, ppo: PPOConfig,
          net_overrides: dict | None = None, reward: RewardConfig | None = None,
          resume: bool = False, progress: bool = True,
          tracker_dir: str | None = None) -> TrainResult:
    """Train until a limit of ``ppo`` is reached; checkpoint into ``out``."""
    from clare import progress as progress_mod
    from clare.threads import torch_threads

    with torch_threads(ppo.threads):
        trainer = Trainer(automata, tracker, env_cfg, ppo, net_overrides, reward, out,
                          tracker_dir)
        if resume:
            trainer.resume(out)
        start_wall = trainer.wall_s
        start_frames = trainer.frames
        total = ppo.frames or (ppo.iterations * trainer.env.n_worlds * ppo.steps
                               if ppo.iterations else None)
        bar = progress_mod.new(total, "train-policy", unit="frame", initial=trainer.frames,
                               show=progress)
        t_start = time.perf_counter()
        try:
            while True:
                if ppo.iterations is not None and trainer.iteration >= ppo.iterations:
                    break
                if ppo.frames is not None and trainer.frames >= ppo.frames:
                    break
                if ppo.budget_s is not None and time.perf_counter() - t_start >= ppo.budget_s:
                    break
                row = trainer.iterate()
                bar.update(trainer.env.n_worlds * ppo.steps)
                post = {"reward": f"{row['reward_mean']:.3f}",
                        "success": f"{row['segment_success']:.2f}",
                        "fps": f"{row['frames_per_s']:.0f}"}
                if ppo.budget_s is not None:  # the ETA of a budgeted run
                    left = ppo.budget_s - (time.perf_counter() - t_start)
                    post["budget_left"] = f"{max(0.0, left):.0f}s"
                bar.set_postfix(**post)
                if trainer.iteration % ppo.save_every == 0:
                    trainer.save(out)
        finally:
            bar.close()
            trainer.close()
        trainer.save(out)
    return TrainResult(out, trainer.iteration, trainer.frames, trainer.wall_s - start_wall,
                       trainer.curve, session_frames=trainer.frames - start_frames,
                       best=trainer.best)


__all__ = ["PPOConfig", "Trainer", "TrainResult", "train", "write_curve"]
