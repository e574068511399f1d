"""Training the tracker: Adam on the thesis 4.6.1 loss, validation, early stop, checkpoints.

    L = BCE(u_t, D(h_t)) + mu * BCE(u_w, D(F(start, E(w) | y))) + lambda * L_aux(M(h_t), M(g_t))

over every step of every walk (the start step included), u_t = [alpha_j || q_t] (thesis 4.1.3).

- **Grounding** (thesis 4.2): with probability ``grounding`` per step, h_t is replaced by the
  embedding of a randomly chosen training sentence of the true sub-task q_t; walks that start in a
  random state always start from h0 = E(a sentence of that state) (NL initialisation, 4.5), and
  walks from the initial state start from h0 = E(its sentence) with probability ``grounding``.
- **NL-initialisation loss** (``init_weight`` mu, default 2): each step adds mu times the
  output loss of the start step alone, decode(F(start, E(w) | y)), on a batch of (task, sub-task,
  sentence) triples drawn uniformly over every (task, state) pair of the family and its training
  sentences. In the walk loss those start steps are a few percent of the positions, and most of
  them start in the initial state; this term trains the sentence -> state map of thesis 4.5 on
  every sub-task equally.
- **Weight decay** (``weight_decay`` w, default 3; 0 gives plain Adam): AdamW's decoupled decay
  on the read-out, i.e. the decoder and the start cell: it smooths the sentence -> state map,
  which otherwise bends around the few training sentences of each state, and leaves the event
  dynamics alone.
- **Start cell** (``start_cell``, default on): the start step's own recurrent weights
  (:mod:`clare.distill.model`); ``start_cell=False, init_weight=0, weight_decay=0`` is the
  thesis's training. What each of these choices measured, and the switches that lost (cross-
  entropy loss, embedding noise, sentence mixing, decay of every weight; removed), is in
  docs/benchmarks.md.
- **Auxiliary pathway** (thesis 4.2, figure 4.11 iii): any frozen ``torch.nn.Module`` M from R^d;
  its outputs on the true sub-task embedding g_t are the targets of its outputs on h_t
  (BCE on sigmoid(M(g_t)), or MSE; a module with a ``loss(pred, target)`` of its own uses that:
  the semantic decoder D_phi, :mod:`clare.decoder.pathway`), weighted by ``aux_weight``. M is
  never updated.
- **Validation** every ``eval_every`` steps on the dataset's held-out splits; the kept model is the
  one with the lowest loss on ``val`` (held-out walks); training stops early once ``val`` has been
  perfect with loss below :data:`STOP_LOSS` for ``patience`` evaluations, or at ``max_steps`` /
  the wall-clock ``budget``. A plateau (``patience`` evaluations without improvement) first
  restores the best weights and halves Adam's step (``lr_drops`` times, ``lr_factor``): at a
  fixed step the held-out loss of the late run swings by 10x between evaluations, so stopping
  there kept an early, noisy optimum. After the last drop a plateau stops the run.
- **Reproducible**: one seed drives the dataset, the initial weights and every batch, grounding
  and sentence draw (a ``torch.Generator``), with deterministic algorithms and a fixed thread
  count; the same seed and step count give the same weights, bit for bit.
- **Resumable**: every evaluation writes ``checkpoint/`` (weights, Adam state and generator state
  in safetensors, the rest in JSON); :func:`fit` continues from it when the run's fingerprint
  (automata hashes, encoder, configs, seed) matches. The budget counts the run's total training
  time, so a resumed run needs a larger ``budget`` or ``max_steps`` to go on; a run that stopped
  because it converged (or stopped improving) stays stopped.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from safetensors.torch import load_file, save_file
from torch import nn

from clare.distill.dataset import Dataset, Split
from clare.distill.model import ModelConfig, TrackerNet
from clare.errors import DistillError
from clare.threads import torch_threads

#: the loss below which a perfect validation counts towards convergence
STOP_LOSS = 2e-3
#: gradient-norm clipping (every run since the first; never a knob anyone turned)
CLIP = 1.0
#: the output loss (BCE per output); cross-entropy lost (docs/benchmarks.md) and was removed
LOSS = "bce"
#: switches removed with issue 15 at the value every run since used, so that the checkpoints
#: and fingerprints of earlier runs still match (docs/benchmarks.md has what they measured)
RETIRED = {"loss": LOSS, "clip": CLIP, "embed_noise": 0.0, "sentence_mix": 0.0,
           "decay": "decoder"}


@dataclass(frozen=True)
class TrainConfig:
    """What a user sets for a training run (all recorded in the checkpoint)."""

    seed: int = 0
    batch_size: int = 128
    lr: float = 3e-3
    max_steps: int = 20000
    #: wall-clock seconds (None: no limit; the commands' default is clare.commands.options)
    budget: float | None = None
    eval_every: int = 100
    patience: int = 5
    #: on a plateau (``patience`` evaluations without a better ``val`` loss) the best weights
    #: are restored and the step multiplied by ``lr_factor``, at most ``lr_drops`` times, before
    #: the run stops for want of improvement (0: stop at the first plateau, as before)
    lr_drops: int = 3
    lr_factor: float = 0.5
    grounding: float = 0.25
    decoder_hidden: int = 256
    threads: int = 1
    #: weight of the auxiliary pathway's loss (with an ``aux`` module; thesis figure 4.11 iii)
    aux_weight: float = 0.0
    aux_loss: str = "bce"
    weight_decay: float = 3.0
    init_weight: float = 2.0
    start_cell: bool = True
    reject_weight: float = 1.0

    def __post_init__(self) -> None:
        if self.aux_loss not in ("bce", "mse"):
            raise DistillError(f"aux_loss must be 'bce' or 'mse', got {self.aux_loss!r}")
        if not 0.0 <= self.grounding <= 1.0:
            raise DistillError(f"grounding must be a probability, got {self.grounding}")
        if self.weight_decay < 0 or self.init_weight < 0 or self.reject_weight < 0:
            raise DistillError("weight_decay, init_weight and reject_weight must be >= 0")
        if self.batch_size < 1 or self.max_steps < 0 or self.eval_every < 1:
            raise DistillError("batch_size, eval_every must be >= 1 and max_steps >= 0")
        if self.lr_drops < 0 or not 0.0 < self.lr_factor < 1.0:
            raise DistillError("lr_drops must be >= 0 and 0 < lr_factor < 1")

    def to_dict(self) -> dict[str, object]:
        return asdict(self)

    def fingerprint(self) -> dict[str, object]:
        """The settings a resumed run must share (budget and step limits may change)."""
        d = {**self.to_dict(), **RETIRED}
        for k in ("budget", "max_steps", "patience"):
            d.pop(k)
        if d["reject_weight"] == 1.0:  # the default: checkpoints from before it existed resume
            d.pop("reject_weight")
        for k in ("lr_drops", "lr_factor"):  # how a plateau is met, not what is learned
            d.pop(k)
        return d


@contextmanager
def determinism(threads: int) -> Iterator[None]:
    """Within the block: a fixed thread count and deterministic algorithms; restored after, so a
    training run leaves the process's torch settings as it found them."""
    det = torch.are_deterministic_algorithms_enabled()
    warn = torch.is_deterministic_algorithms_warn_only_enabled()
    with torch_threads(threads):
        torch.use_deterministic_algorithms(True, warn_only=True)
        try:
            yield
        finally:
            torch.use_deterministic_algorithms(det, warn_only=warn)


class _Tensors:
    """A split as torch tensors, plus the sentence pools used to resample sentences."""

    def __init__(self, ds: Dataset, split: Split) -> None:
        w = split.walks
        info = ds.info
        self.n = len(w)
        self.events = torch.as_tensor(w.events)
        self.lengths = torch.as_tensor(w.lengths.astype(np.int64))
        self.task = torch.as_tensor(w.task.astype(np.int64))
        fam = np.full(w.states.shape, -1, dtype=np.int64)
        for j, m in enumerate(info.state_map):
            rows = w.task == j
            local = w.states[rows]
            mapped = np.where(local >= 0, np.asarray(m, dtype=np.int64)[np.maximum(local, 0)], -1)
            fam[rows] = mapped
        self.local = torch.as_tensor(w.states.astype(np.int64))
        self.states = torch.as_tensor(fam)
        self.random_start = torch.as_tensor(w.random_start)
        self.task_text = torch.as_tensor(split.task_text)
        self.state_text = torch.as_tensor(split.state_text)
        self.init_text = torch.as_tensor(split.init_text)


class _Pools:
    """Padded tables of training sentence indices: per task, and per (task, local state)."""

    def __init__(self, ds: Dataset) -> None:
        J = len(ds.automata)
        S = max(a.num_states for a in ds.automata)
        kt = max(len(p) for p in ds.task_train)
        ks = max(len(p) for pools in ds.state_train for p in pools)
        self.task = torch.zeros(J, kt, dtype=torch.long)
        self.task_n = torch.zeros(J, dtype=torch.long)
        self.state = torch.zeros(J, S, ks, dtype=torch.long)
        self.state_n = torch.ones(J, S, dtype=torch.long)
        for j in range(J):
            p = ds.task_train[j]
            self.task[j, : len(p)] = torch.as_tensor(p)
            self.task_n[j] = len(p)
            for q, sp in enumerate(ds.state_train[j]):
                self.state[j, q, : len(sp)] = torch.as_tensor(sp)
                self.state_n[j, q] = len(sp)


def _optimizer(net: nn.Module, config: TrainConfig) -> torch.optim.Optimizer:
    """Adam, or AdamW when ``weight_decay`` > 0, decaying only the read-out's weights (the
    decoder and the start cell W_s where there is one, i.e. the sentence -> state map, not the
    event dynamics)."""
    if config.weight_decay <= 0:
        return torch.optim.Adam(net.parameters(), lr=config.lr)
    scope = ("decoder.", "w_s.")
    decayed: list[nn.Parameter] = []
    rest: list[nn.Parameter] = []
    for name, p in net.named_parameters():
        (decayed if name.startswith(scope) else rest).append(p)
    groups = [{"params": decayed, "weight_decay": config.weight_decay},
              {"params": rest, "weight_decay": 0.0}]
    return torch.optim.AdamW([g for g in groups if g["params"]], lr=config.lr)


def _targets(info_tasks: int, n_out: int, task: torch.Tensor, states: torch.Tensor) -> torch.Tensor:
    """One-hot u = [alpha || q] of shape [B, T+1, n_out] (zeros where states is -1)."""
    B, T1 = states.shape
    u = torch.zeros(B, T1, n_out)
    u[:, :, :info_tasks].scatter_(2, task[:, None, None].expand(B, T1, 1), 1.0)
    valid = states >= 0
    idx = (states.clamp(min=0) + info_tasks)[..., None]
    u.scatter_(2, idx, valid[..., None].float())
    return u


def output_loss(logits: torch.Tensor, u: torch.Tensor, n_tasks: int, kind: str) -> torch.Tensor:
    """Per-position loss [B, T+1]: BCE summed over outputs, or CE(task) + CE(state)."""
    if kind == "bce":
        return F.binary_cross_entropy_with_logits(logits, u, reduction="none").sum(-1)
    task_lp = F.log_softmax(logits[..., :n_tasks], -1)
    state_lp = F.log_softmax(logits[..., n_tasks:], -1)
    return -(task_lp * u[..., :n_tasks]).sum(-1) - (state_lp * u[..., n_tasks:]).sum(-1)


@dataclass
class Run:
    """The state of a training run (what a checkpoint holds besides tensors)."""

    step: int = 0
    seconds: float = 0.0
    best_loss: float = math.inf
    best_step: int = -1
    evals_since_best: int = 0
    perfect_streak: int = 0
    history: list | None = None
    stopped: str = ""
    #: plateaus met so far by lowering the step (``TrainConfig.lr_drops``)
    lr_drops: int = 0


class Trainer:
    """Fits a :class:`TrackerNet` to a :class:`Dataset` (module docstring)."""

    def __init__(
        self,
        dataset: Dataset,
        config: TrainConfig,
        aux: nn.Module | None = None,
    ) -> None:
        self.ds = dataset
        self.config = config
        torch.manual_seed(config.seed)  # the initial weights
        info = dataset.info
        self.n_tasks = len(info.tasks)
        self.model_config = ModelConfig(
            n_events=len(info.events), dim=dataset.dim, n_tasks=self.n_tasks,
            n_states=len(info.states), decoder_hidden=config.decoder_hidden,
            start_cell=config.start_cell,
        )
        self.net = TrackerNet(self.model_config)
        self.opt = _optimizer(self.net, config)
        self.gen = torch.Generator().manual_seed(config.seed + 1)
        self.emb = torch.as_tensor(dataset.embeddings)
        self.pools = _Pools(dataset)
        #: every (task, local state, family state) triple, for the NL-initialisation loss
        self.init_pairs = torch.as_tensor([(j, q, fq) for j, m in enumerate(info.state_map)
                                           for q, fq in enumerate(m)], dtype=torch.long)
        self.rejects = torch.as_tensor(dataset.rejects)
        self.reject_targets = torch.as_tensor(dataset.reject_targets)
        self.set_train(dataset.splits["train"])
        self.evals = {k: _Tensors(dataset, s) for k, s in dataset.splits.items() if k != "train"}
        self.aux = aux
        #: family state indices the auxiliary term supervises (None: every state)
        self.aux_states: torch.Tensor | None = None
        if aux is not None:
            for p in aux.parameters():
                p.requires_grad_(False)
            aux.eval()
            names = tuple(getattr(aux, "states", ()) or ())
            unknown = [n for n in names if n not in info.states]
            if unknown:
                raise DistillError(f"the pathway's states {unknown} are not states of this "
                                   f"family ({', '.join(info.states)})")
            if names:
                self.aux_states = torch.as_tensor([info.states.index(n) for n in names])
        self.run = Run(history=[])
        self.best_state: dict[str, torch.Tensor] | None = None

    def set_train(self, split: Split, extra_from: int | None = None,
                  extra_weight: float = 0.0) -> None:
        """Train on ``split`` from now on (the refinement loop adds walks to it).

        Walks longer than the data's ``max_length`` form a bucket of their own: a batch is drawn
        from it with probability = its share of the walks, with batch_size * max_length /
        longest walks, so a long batch costs about what a short one does. Walks from index
        ``extra_from`` on (refinement walks) form a third bucket, drawn with probability
        ``extra_weight`` at the same cost rule."""
        self.train = _Tensors(self.ds, split)
        short = self.ds.config.walks.max_length
        lengths = self.train.lengths
        n = len(lengths) if extra_from is None else extra_from
        base = lengths[:n]
        #: walks longer than this (the dwell walks of :mod:`.hold`) are a bucket of their own
        #: and are never grounded: they train the dynamics over hundreds of steps unaided
        self.hold_from = max(short, self.ds.config.walks.long_length)
        self.buckets = [torch.nonzero(base <= short).flatten(),
                        torch.nonzero((base > short) & (base <= self.hold_from)).flatten()]
        self.hold = torch.nonzero(base > self.hold_from).flatten()
        longest = int(base[self.buckets[1]].max()) if len(self.buckets[1]) else short
        self.long_batch = max(1, self.config.batch_size * short // max(longest, 1))
        self.p_long = len(self.buckets[1]) / max(len(base) - len(self.hold), 1)
        self.p_hold = len(self.hold) / max(len(base), 1)
        top_hold = int(base[self.hold].max()) if len(self.hold) else short
        self.hold_batch = max(1, self.config.batch_size * short // top_hold)
        self.extra = torch.arange(n, len(lengths))
        self.p_extra = extra_weight if len(self.extra) else 0.0
        top = int(lengths[n:].max()) if len(self.extra) else short
        self.extra_batch = max(1, self.config.batch_size * short // max(top, short))

    # -- one batch ---------------------------------------------------------------------------

    def _batch(self) -> tuple[torch.Tensor, ...]:
        c, tr, g = self.config, self.train, self.gen
        short, longs = self.buckets
        if self.p_extra and float(torch.rand(1, generator=g)) < self.p_extra:
            idx = self.extra[torch.randint(len(self.extra), (self.extra_batch,), generator=g)]
        elif len(self.hold) and float(torch.rand(1, generator=g)) < self.p_hold:
            idx = self.hold[torch.randint(len(self.hold), (self.hold_batch,), generator=g)]
        elif len(longs) and (not len(short) or float(torch.rand(1, generator=g)) < self.p_long):
            idx = longs[torch.randint(len(longs), (self.long_batch,), generator=g)]
        else:
            idx = short[torch.randint(len(short), (c.batch_size,), generator=g)]
        lengths = tr.lengths[idx]
        T = int(lengths.max())
        events = tr.events[idx, :T]
        task = tr.task[idx]
        states = tr.states[idx, : T + 1]
        local = tr.local[idx, : T + 1]
        pos = torch.arange(T + 1)
        states = torch.where(pos[None] <= lengths[:, None], states, -1)
        # resample the task sentence and every sub-task sentence from the training pools
        k = (torch.rand(len(idx), generator=g) * self.pools.task_n[task]).long()
        y = self.emb[self.pools.task[task, k]]
        lq = local.clamp(min=0)
        n = self.pools.state_n[task[:, None], lq]
        ks = (torch.rand(lq.shape, generator=g) * n).long()
        g_emb = self.emb[self.pools.state[task[:, None], lq, ks]]
        ground = (torch.rand(len(idx), T, generator=g) < c.grounding) & (states[:, :T] >= 0)
        ground &= (lengths <= self.hold_from)[:, None]
        start_g = tr.random_start[idx] | (torch.rand(len(idx), generator=g) < c.grounding)
        h0 = torch.where(start_g[:, None], g_emb[:, 0], torch.zeros(1, self.ds.dim))
        return y, h0, events, ground, g_emb, task, states

    def _init_batch(self) -> tuple[torch.Tensor, ...]:
        """(y, E(w), task, family state) for the NL-initialisation loss: uniform over the
        (task, state) pairs, then over their training sentences."""
        g, pools, B = self.gen, self.pools, self.config.batch_size
        pair = torch.randint(len(self.init_pairs), (B,), generator=g)
        task, local = self.init_pairs[pair, 0], self.init_pairs[pair, 1]
        k = (torch.rand(B, generator=g) * pools.task_n[task]).long()
        ks = (torch.rand(B, generator=g) * pools.state_n[task, local]).long()
        y = self.emb[pools.task[task, k]]
        w = self.emb[pools.state[task, local, ks]]
        return y, w, task, self.init_pairs[pair, 2]

    def _init_loss(self, y, w, task, state):  # noqa: ANN001, ANN202
        logits = self.net.decode(self.net.start(w, self.net.context(y)))
        u = _targets(self.n_tasks, logits.shape[-1], task, state[:, None])[:, 0]
        return output_loss(logits, u, self.n_tasks, LOSS).mean()

    def _reject_loss(self) -> torch.Tensor:
        """Refusal (``reject_weight``): a task sentence that means no task (or two tasks
        equally) gets task targets 0 (1/2 on each); a sub-task sentence that means nothing,
        given a real task, gets state targets 0 and the true task. Start steps only, like the
        NL-initialisation loss."""
        g, B, J = self.gen, self.config.batch_size, self.n_tasks
        k = torch.randint(len(self.rejects), (B,), generator=g)
        y = self.emb[self.rejects[k]]
        target = self.reject_targets[k]
        logits = self.net.decode(self.net.start(torch.zeros(B, self.ds.dim),
                                                self.net.context(y)))
        loss = self._block_loss(logits[:, :J], target).mean()
        none = self.rejects[self.reject_targets.sum(-1) == 0]
        if len(none):
            wy, w, task, _ = self._init_batch()
            w = self.emb[none[torch.randint(len(none), (B,), generator=g)]]
            logits = self.net.decode(self.net.start(w, self.net.context(wy)))
            t = torch.zeros(B, J).scatter_(1, task[:, None], 1.0)
            loss = loss + (self._block_loss(logits[:, :J], t)
                           + self._block_loss(logits[:, J:], torch.zeros_like(logits[:, J:]))
                           ).mean()
        return loss

    def _block_loss(self, logits: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        return F.binary_cross_entropy_with_logits(logits, target, reduction="none").sum(-1)

    def _loss(self, y, h0, events, ground, g_emb, task, states):  # noqa: ANN001, ANN202
        hidden, logits = self.net.unroll(y, h0, events, ground, g_emb[:, :-1])
        u = _targets(self.n_tasks, logits.shape[-1], task, states)
        valid = states >= 0
        per = output_loss(logits, u, self.n_tasks, LOSS)
        loss = per[valid].mean()
        if self.aux is not None and self.config.aux_weight > 0:
            if self.aux_states is not None:
                valid = valid & torch.isin(states, self.aux_states)
                if not bool(valid.any()):
                    return loss
            with torch.no_grad():
                target = self.aux(g_emb[valid])
            pred = self.aux(hidden[valid])
            if callable(getattr(self.aux, "loss", None)):  # a pathway with a loss of its own
                aux = self.aux.loss(pred, target)
            elif self.config.aux_loss == "bce":
                aux = F.binary_cross_entropy_with_logits(pred, torch.sigmoid(target))
            else:
                aux = F.mse_loss(pred, target)
            loss = loss + self.config.aux_weight * aux
        return loss

    def train_step(self) -> float:
        self.net.train()
        loss = self._loss(*self._batch())
        if self.config.init_weight > 0:
            loss = loss + self.config.init_weight * self._init_loss(*self._init_batch())
        if self.config.reject_weight > 0 and len(self.rejects):
            loss = loss + self.config.reject_weight * self._reject_loss()
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        nn.utils.clip_grad_norm_(self.net.parameters(), CLIP)
        self.opt.step()
        self.run.step += 1
        return float(loss.detach())

    # -- evaluation --------------------------------------------------------------------------

    def lower_step(self, entry: dict) -> None:
        """A plateau: go back to the best weights and take smaller steps from there (the step
        is recorded in ``entry``)."""
        run = self.run
        if self.best_state is not None:
            self.net.load_state_dict(self.best_state)
        for group in self.opt.param_groups:
            group["lr"] *= self.config.lr_factor
        run.lr_drops += 1
        run.evals_since_best = 0
        entry["lr"] = self.opt.param_groups[0]["lr"]

    @torch.no_grad()
    def evaluate(self, name: str, chunk: int = 2048) -> dict[str, float]:
        """Loss and accuracies of the current model on one held-out split."""
        return evaluate_split(self.net, self.emb, self.evals[name], self.n_tasks, LOSS, chunk)

    def evaluate_all(self) -> dict[str, dict[str, float]]:
        self.net.eval()
        return {name: self.evaluate(name) for name in self.evals}

    # -- the loop ----------------------------------------------------------------------------

    def fit(
        self,
        checkpoint_dir: Path | None = None,
        progress: bool | None = None,
        on_eval: Callable[[dict], None] | None = None,
    ) -> Run:
        with determinism(self.config.threads):
            return self._fit(checkpoint_dir, progress, on_eval)

    def _fit(
        self,
        checkpoint_dir: Path | None,
        progress: bool | None,
        on_eval: Callable[[dict], None] | None,
    ) -> Run:
        from clare import progress as progress_mod

        c, run = self.config, self.run
        bar = None
        if progress_mod.enabled(progress):  # clare.progress: stderr, off with -q
            bar = progress_mod.new(c.max_steps, "train", unit="step", initial=run.step)
        start = time.perf_counter() - run.seconds
        losses: list[float] = []
        while not run.stopped:
            if run.step >= c.max_steps:
                run.stopped = "max_steps"
                break
            if c.budget is not None and time.perf_counter() - start >= c.budget:
                run.stopped = "budget"
                break
            losses.append(self.train_step())
            if bar is not None:
                bar.update(1)
            if run.step % c.eval_every == 0:
                run.seconds = time.perf_counter() - start
                self._after_eval(float(np.mean(losses)), bar, on_eval)
                losses = []
                if checkpoint_dir is not None:
                    save_checkpoint(self, checkpoint_dir)
        run.seconds = time.perf_counter() - start
        if bar is not None:
            bar.close()
        if self.best_state is None or run.step % c.eval_every:
            self._after_eval(float(np.mean(losses)) if losses else float("nan"), None, on_eval)
        if checkpoint_dir is not None:
            save_checkpoint(self, checkpoint_dir)  # the last weights: a resumed run goes on here
        if self.best_state is not None:
            self.net.load_state_dict(self.best_state)
        return run

    def _after_eval(self, train_loss: float, bar, on_eval) -> None:  # noqa: ANN001
        c, run = self.config, self.run
        metrics = self.evaluate_all()
        entry = {"step": run.step, "seconds": round(run.seconds, 3), "train_loss": train_loss,
                 **{k: v for k, v in metrics.items()}}
        run.history.append(entry)
        val = metrics["val"]
        if val["loss"] < run.best_loss * (1 - 1e-3):
            run.best_loss = val["loss"]
            run.best_step = run.step
            run.evals_since_best = 0
            self.best_state = {k: v.detach().clone() for k, v in self.net.state_dict().items()}
        else:
            run.evals_since_best += 1
        perfect = val["state_acc"] == 1.0 and val["task_acc"] == 1.0 and val["loss"] < STOP_LOSS
        run.perfect_streak = run.perfect_streak + 1 if perfect else 0
        if run.perfect_streak >= c.patience:
            run.stopped = "converged"
        elif run.evals_since_best >= c.patience and run.best_step >= 0 and run.step > 0:
            if run.lr_drops < c.lr_drops:
                self.lower_step(entry)
            else:
                run.stopped = "no_improvement"
        if bar is not None:
            bar.set_postfix(loss=f"{train_loss:.4f}", val=f"{val['loss']:.4f}",
                            acc=f"{val['state_acc']:.4f}")
        if on_eval is not None:
            on_eval(entry)


@torch.no_grad()
def evaluate_split(
    net: TrackerNet, emb: torch.Tensor, data: _Tensors, n_tasks: int, loss_kind: str,
    chunk: int = 2048,
) -> dict[str, float]:
    """Mean loss, per-step state/task accuracy, whole-walk accuracy and start-step accuracy.

    Walks are run longest first, in chunks of at most ``chunk`` walks at least half as long
    as the chunk's longest, so that a few dwell walks do not pad every other walk to their
    length (the held-out splits are mostly walks of about 16 steps beside a few of 256: padded
    to the longest, an evaluation ran 7x the steps it needed)."""
    tot = {"loss": 0.0, "state": 0, "task": 0, "both": 0, "steps": 0, "walks_ok": 0,
           "start_state": 0, "start_both": 0}
    order = torch.argsort(data.lengths, descending=True, stable=True)
    sorted_lengths = data.lengths[order]
    i = 0
    while i < data.n:
        # the first walk at most half as long as this chunk's longest ends the chunk
        short = int(torch.searchsorted(-sorted_lengths, -(int(sorted_lengths[i]) // 2),
                                       right=True))
        sl = order[i:max(i + 1, min(i + chunk, short))]
        i += len(sl)
        lengths = data.lengths[sl]
        T = int(lengths.max())
        events = data.events[sl, :T]
        states = data.states[sl, : T + 1]
        pos = torch.arange(T + 1)
        states = torch.where(pos[None] <= lengths[:, None], states, -1)
        task = data.task[sl]
        y = emb[data.task_text[sl]]
        init = data.init_text[sl]
        h0 = torch.where((init >= 0)[:, None], emb[init.clamp(min=0)], torch.zeros(1, emb.shape[1]))
        _, logits = net.unroll(y, h0, events)
        u = _targets(n_tasks, logits.shape[-1], task, states)
        valid = states >= 0
        tot["loss"] += float(output_loss(logits, u, n_tasks, loss_kind)[valid].sum())
        s_hat = logits[..., n_tasks:].argmax(-1)
        t_hat = logits[..., :n_tasks].argmax(-1)
        s_ok = (s_hat == states) & valid
        t_ok = (t_hat == task[:, None]) & valid
        both = s_ok & t_ok
        tot["state"] += int(s_ok.sum())
        tot["task"] += int(t_ok.sum())
        tot["both"] += int(both.sum())
        tot["steps"] += int(valid.sum())
        tot["walks_ok"] += int((both | ~valid).all(-1).sum())
        tot["start_state"] += int(s_ok[:, 0].sum())
        tot["start_both"] += int(both[:, 0].sum())
    n, steps = data.n, max(tot["steps"], 1)
    return {
        "loss": tot["loss"] / steps,
        "state_acc": tot["state"] / steps,
        "task_acc": tot["task"] / steps,
        "acc": tot["both"] / steps,
        "walk_acc": tot["walks_ok"] / max(n, 1),
        "start_state_acc": tot["start_state"] / max(n, 1),
        "start_acc": tot["start_both"] / max(n, 1),
        "steps": tot["steps"],
        "walks": n,
    }


# -- checkpoints ---------------------------------------------------------------------------------


def aux_description(aux: nn.Module | None) -> object:
    """What a run records of its auxiliary module: the module's ``describe()`` when it has one
    (the decoder pathway: its file and digest), else its class name."""
    if aux is None:
        return None
    describe = getattr(aux, "describe", None)
    return describe() if callable(describe) else type(aux).__name__


def _fingerprint(trainer: Trainer) -> dict[str, object]:
    from clare.automata.canonical import content_hash

    ds = trainer.ds
    return {
        "automata": [content_hash(a) for a in ds.automata],
        "encoder": ds.encoder_id,
        "data": ds.config.to_dict(),
        "data_seed": ds.seed,
        "train": trainer.config.fingerprint(),
        "aux": aux_description(trainer.aux),
    }


def save_checkpoint(trainer: Trainer, directory: Path) -> None:
    """Write ``directory/train_state.{safetensors,json}`` atomically (resumable state)."""
    directory.mkdir(parents=True, exist_ok=True)
    tensors = {f"net.{k}": v.contiguous() for k, v in trainer.net.state_dict().items()}
    if trainer.best_state is not None:
        tensors.update({f"best.{k}": v.contiguous() for k, v in trainer.best_state.items()})
    opt = trainer.opt.state_dict()
    opt_meta = {"param_groups": opt["param_groups"], "state": {}}
    for pid, st in opt["state"].items():
        opt_meta["state"][str(pid)] = {}
        for key, val in st.items():
            if torch.is_tensor(val):
                tensors[f"opt.{pid}.{key}"] = val.contiguous()
                opt_meta["state"][str(pid)][key] = "tensor"
            else:
                opt_meta["state"][str(pid)][key] = val
    tensors["gen_state"] = trainer.gen.get_state()
    tensors["torch_rng"] = torch.get_rng_state()
    run = asdict(trainer.run)
    meta = {"format": "clare.train_state/1", "fingerprint": _fingerprint(trainer),
            "run": run, "optimizer": opt_meta}
    tmp = directory / "train_state.safetensors.tmp"
    save_file(tensors, str(tmp))
    tmp.replace(directory / "train_state.safetensors")
    tmpj = directory / "train_state.json.tmp"
    tmpj.write_text(json.dumps(meta, indent=1, default=float))
    tmpj.replace(directory / "train_state.json")


def load_checkpoint(trainer: Trainer, directory: Path) -> bool:
    """Restore a run saved by :func:`save_checkpoint`; False if there is none.

    Raises DistillError if the checkpoint belongs to a run with other settings."""
    meta_path = directory / "train_state.json"
    if not meta_path.exists():
        return False
    try:
        meta = json.loads(meta_path.read_text())
        tensors = load_file(str(directory / "train_state.safetensors"))
    except (OSError, ValueError) as err:
        raise DistillError(f"{directory}: unreadable checkpoint: {err}") from None
    if meta.get("fingerprint") != json.loads(json.dumps(_fingerprint(trainer), default=float)):
        raise DistillError(
            f"{directory} holds a checkpoint of a run with other automata or settings",
            hint="use --restart to discard it, or another output directory",
        )
    trainer.net.load_state_dict({k[4:]: v for k, v in tensors.items() if k.startswith("net.")})
    best = {k[5:]: v for k, v in tensors.items() if k.startswith("best.")}
    trainer.best_state = best or None
    opt_meta = meta["optimizer"]
    state = {}
    for pid, st in opt_meta["state"].items():
        state[int(pid)] = {key: (tensors[f"opt.{pid}.{key}"] if val == "tensor" else val)
                           for key, val in st.items()}
    trainer.opt.load_state_dict({"state": state, "param_groups": opt_meta["param_groups"]})
    trainer.gen.set_state(tensors["gen_state"])
    torch.set_rng_state(tensors["torch_rng"])
    run = meta["run"]
    if run.get("stopped") in ("budget", "max_steps"):
        run["stopped"] = ""  # a larger budget or step limit continues; a converged run stays done
    trainer.run = Run(**run)
    return True
