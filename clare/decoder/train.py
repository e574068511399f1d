"""Training D_phi (thesis 3.5.1): Adam, minibatches, a validation loss per epoch.

The validation set is the held-out split (by template and lexicon); it is only *measured*
each epoch (the curves of figures 3.3/3.4), never used to choose weights or stop early: the
model returned is the one after the last epoch.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch

from clare.decoder.data import Pairs
from clare.decoder.model import DecoderConfig, DPhi, loss_terms, total_loss
from clare.errors import DistillError
from clare.threads import torch_threads


@dataclass(frozen=True)
class History:
    """Per-epoch mean training loss and validation loss (total and per term)."""

    train: tuple[float, ...]
    val: tuple[float, ...]
    val_terms: tuple[dict[str, float], ...] = field(default=())
    seconds: float = 0.0
    #: this process's CPU time over the training (what an idle machine's wall time approaches)
    cpu_seconds: float = 0.0

    def to_dict(self) -> dict:
        return {"train": list(self.train), "val": list(self.val),
                "val_terms": list(self.val_terms), "seconds": self.seconds,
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


def train(cfg: DecoderConfig, data: Pairs, val: Pairs | None = None,
          progress: Callable[[int, float, float | None], None] | None = None,
          threads: int = 1) -> tuple[DPhi, History]:
    """Train a fresh D_phi on ``data``; ``val`` is measured after every epoch. ``threads``:
    torch's thread count meanwhile (1 by default: for so small a network more threads only
    contend, 50x slower on a loaded 2-core machine)."""
    with torch_threads(threads):
        return _train(cfg, data, val, progress)


def _train(cfg: DecoderConfig, data: Pairs, val: Pairs | None,
           progress: Callable[[int, float, float | None], None] | None,
           ) -> tuple[DPhi, History]:
    if len(data) == 0:
        raise DistillError("no training pairs")
    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    model = DPhi(int(data.embeddings.shape[1]), cfg.hidden, cfg.dropout)
    if val is not None and val.embeddings.shape[1] != model.dim:
        raise DistillError("validation embeddings have another dimension than training ones")
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    g, roi, conf, colour, count = _tensors(data)
    n = len(data)
    tr, va, vt = [], [], []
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
        if progress is not None:
            progress(epoch, tr[-1], va[-1] if va else None)
    model.eval()
    return model, History(tuple(tr), tuple(va), tuple(vt), time.perf_counter() - t0,
                          time.process_time() - c0)
