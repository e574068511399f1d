"""Training D_phi (thesis 3.5.1): Adam, minibatches, per-epoch losses.

Two optional sets are measured after every epoch: ``val``, a validation split (carved from the
training lexicon, :func:`clare.explore.describe.validation_split`), and ``test``, the held-out
split. With :attr:`DecoderConfig.patience` > 0 training stops once the validation loss has not
improved for that many epochs and the weights of its best epoch are returned; the test split is
only *measured* (the curves of figures 3.3/3.4), never used to choose weights or stop.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch

from clare.decoder.data import Pairs
from clare.decoder.model import TERMS, DecoderConfig, DPhi, loss_terms, total_loss
from clare.errors import DistillError
from clare.threads import torch_threads


@dataclass(frozen=True)
class History:
    """Per-epoch mean training loss, validation loss (total and per term) and test loss."""

    train: tuple[float, ...]
    val: tuple[float, ...]
    val_terms: tuple[dict[str, float], ...] = field(default=())
    seconds: float = 0.0
    #: this process's CPU time over the training (what an idle machine's wall time approaches)
    cpu_seconds: float = 0.0
    test: tuple[float, ...] = ()
    #: the epoch (0-based) whose weights were returned: the last, or the best validation loss
    #: when stopping early
    best_epoch: int = -1

    def to_dict(self) -> dict:
        return {"train": list(self.train), "val": list(self.val),
                "val_terms": list(self.val_terms), "test": list(self.test),
                "best_epoch": self.best_epoch, "seconds": self.seconds,
                "cpu_seconds": self.cpu_seconds}


def _tensors(p: Pairs) -> tuple[torch.Tensor, ...]:
    t = p.targets
    return (torch.from_numpy(p.embeddings), torch.from_numpy(t.roi),
            torch.from_numpy(t.confidence), torch.from_numpy(t.colour),
            torch.from_numpy(t.count))


@torch.no_grad()
def evaluate_loss(model: DPhi, pairs: Pairs, cfg: DecoderConfig) -> tuple[float, dict]:
    """(total loss of equation 3.13, its terms) on ``pairs``."""
    model.eval()
    g, *y = _tensors(pairs)
    terms = loss_terms(model(g), *y)
    return float(total_loss(terms, cfg)), {k: float(v) for k, v in terms.items()}


class _Best:
    """The weights of the best validation epoch: of the total loss, or per head (each head's
    trunk and read-out at the epoch of its own term's lowest loss) for a per-head model."""

    def __init__(self, per_head: bool) -> None:
        self.per_head = per_head
        self.loss: dict[str, float] = {}
        self.epoch: dict[str, int] = {}
        self.state: dict[str, torch.Tensor] = {}
        self.last_improved = -1

    def update(self, model: DPhi, epoch: int, total: float, terms: dict[str, float]) -> None:
        groups = ({h: (terms[t], model.head_parameters(h)) for h, t in TERMS.items()}
                  if self.per_head else {"all": (total, list(model.state_dict()))})
        sd = model.state_dict()
        for name, (loss, keys) in groups.items():
            if loss < self.loss.get(name, float("inf")):
                self.loss[name], self.epoch[name] = loss, epoch
                self.state.update({k: sd[k].detach().clone() for k in keys})
                self.last_improved = epoch

    def restore(self, model: DPhi) -> int:
        """Load the kept weights; the latest of the kept epochs."""
        model.load_state_dict(self.state)
        return max(self.epoch.values())


def train(cfg: DecoderConfig, data: Pairs, val: Pairs | None = None,
          progress: Callable[[int, float, float | None], None] | None = None,
          threads: int = 1, test: Pairs | None = None) -> tuple[DPhi, History]:
    """Train a fresh D_phi on ``data``; ``val`` and ``test`` are measured after every epoch,
    ``val`` alone decides early stopping (module docstring). ``threads``: torch's thread count
    meanwhile (1 by default: for so small a network more threads only contend, 50x slower on a
    loaded 2-core machine)."""
    with torch_threads(threads):
        return _train(cfg, data, val, test, progress)


def _train(cfg: DecoderConfig, data: Pairs, val: Pairs | None, test: Pairs | None,
           progress: Callable[[int, float, float | None], None] | None,
           ) -> tuple[DPhi, History]:
    if len(data) == 0:
        raise DistillError("no training pairs")
    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    model = DPhi(int(data.embeddings.shape[1]), cfg.hidden, cfg.dropout, cfg.per_head)
    for other in (val, test):
        if other is not None and other.embeddings.shape[1] != model.dim:
            raise DistillError("validation or test embeddings have another dimension than "
                               "training ones")
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    g, roi, conf, colour, count = _tensors(data)
    n = len(data)
    tr, va, vt, te = [], [], [], []
    keep = _Best(cfg.per_head)
    t0, c0 = time.perf_counter(), time.process_time()
    for epoch in range(cfg.epochs):
        model.train()
        order = torch.from_numpy(rng.permutation(n))
        total, seen = 0.0, 0
        for i in range(0, n, cfg.batch_size):
            idx = order[i:i + cfg.batch_size]
            terms = loss_terms(model(g[idx]), roi[idx], conf[idx], colour[idx], count[idx])
            loss = total_loss(terms, cfg)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(idx)
            seen += len(idx)
        tr.append(total / seen)
        if val is not None:
            v, terms_v = evaluate_loss(model, val, cfg)
            va.append(v)
            vt.append(terms_v)
        if test is not None:
            te.append(evaluate_loss(model, test, cfg)[0])
        if progress is not None:
            progress(epoch, tr[-1], va[-1] if va else None)
        if val is not None and cfg.patience:
            keep.update(model, epoch, va[-1], vt[-1])
            if epoch - keep.last_improved >= cfg.patience:
                break
    if val is not None and cfg.patience:
        best_epoch = keep.restore(model)
    else:
        best_epoch = len(tr) - 1
    model.eval()
    return model, History(tuple(tr), tuple(va), tuple(vt), time.perf_counter() - t0,
                          time.process_time() - c0, tuple(te), best_epoch)
