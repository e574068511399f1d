"""D_phi: an MLP from a sentence embedding to the four label heads (thesis 3.5.1, eq. 3.13).

The trunk is ``Linear -> ReLU`` per hidden layer (:attr:`DecoderConfig.hidden`: ``(128,)``,
``(128, 128)``, ``(256, 256)``, ...); four linear heads read its last layer: 100 grid-cell
logits (multi-label, BCE), 3 confidence, 5 colour and 5 count logits (each CE). The loss is
equation 3.13, ``a_spat BCE + b_conf CE + c_color CE + d_num CE``, equal weights by default.

The grid's BCE is summed over the 100 cells (and averaged over the batch), like each CE is one
per-sample loss: averaged over the cells too, the spatial term weighs 1/100 of a categorical
one, and at the thesis's Adam 1e-4 the grid was not learnt at all (measured on 3,000 pairs:
training-set centroid error 3.57 cells against the mean-grid baseline's 3.53).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn
from torch.nn import functional as F  # noqa: N812

from clare.errors import DistillError
from clare.explore.labels import COLOURS, CONFIDENCES, COUNTS, GRID


@dataclass(frozen=True)
class DecoderConfig:
    """D_phi's encoder, layout and training settings: the defaults chosen on a validation split
    carved from the training lexicon (docs/benchmarks.md, issue 13); :meth:`thesis` gives the
    thesis's settings (3.5.1)."""

    hidden: tuple[int, ...] = (128, 128)
    lr: float = 1e-3
    batch_size: int = 128
    #: the most epochs (early stopping ends sooner when a validation split is given)
    epochs: int = 400
    a_spat: float = 1.0
    b_conf: float = 1.0
    c_color: float = 1.0
    d_num: float = 1.0
    seed: int = 0
    #: not in the thesis (0 there): dropout after each hidden layer, Adam's L2 weight decay
    dropout: float = 0.5
    weight_decay: float = 1e-4
    #: not in the thesis (0 there: a fixed number of epochs): stop once the validation loss has
    #: not improved for this many epochs and keep its best epoch's weights (needs a validation
    #: split; 0 never stops early)
    patience: int = 30
    #: not in the thesis (one shared trunk there): give each head a trunk of its own, so the
    #: heads do not compete for one representation, and (with ``patience``) keep each head at
    #: its own best validation epoch
    per_head: bool = True
    #: the sentence encoder (:func:`clare.distill.encoders.get_encoder`): MiniLM's vectors of
    #: each word and of each clause, mean- and max-pooled, beside a character-trigram hashing
    #: bag of words (the thesis: one sentence embedding; docs/benchmarks.md, issue 13, third
    #: session)
    encoder: str = "words:all-MiniLM-L6-v2+clauses:all-MiniLM-L6-v2+chash-2048"

    @classmethod
    def thesis(cls, **changes: object) -> DecoderConfig:
        """The thesis's settings (Adam 1e-4, 750 epochs, one shared trunk, no dropout, no
        weight decay, no early stopping, MiniLM alone), with ``changes``."""
        base = {"lr": 1e-4, "epochs": 750, "dropout": 0.0, "weight_decay": 0.0, "patience": 0,
                "per_head": False, "encoder": "all-MiniLM-L6-v2"}
        return cls(**{**base, **changes})  # type: ignore[arg-type]

    def __post_init__(self) -> None:
        if not self.hidden or any(int(h) < 1 for h in self.hidden):
            raise DistillError(f"hidden layers must be positive sizes, got {self.hidden}")
        if self.lr <= 0 or self.batch_size < 1 or self.epochs < 1 or self.patience < 0:
            raise DistillError("lr must be > 0, batch size and epochs >= 1, patience >= 0")
        if not 0.0 <= self.dropout < 1.0 or self.weight_decay < 0:
            raise DistillError("dropout must be in [0, 1), weight decay >= 0")
        if min(self.a_spat, self.b_conf, self.c_color, self.d_num) < 0:
            raise DistillError("loss weights cannot be negative")

    def to_dict(self) -> dict:
        d = asdict(self)
        d["hidden"] = list(self.hidden)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> DecoderConfig:
        d = dict(d)
        d["hidden"] = tuple(int(h) for h in d.get("hidden", (128, 128)))
        return cls(**d)


#: the head -> its term of :func:`loss_terms`
TERMS: dict[str, str] = {"roi": "spat", "confidence": "conf", "colour": "color", "count": "num"}
HEADS: dict[str, int] = {"roi": GRID * GRID, "confidence": len(CONFIDENCES),
                         "colour": len(COLOURS), "count": len(COUNTS)}


def _trunk(dim: int, hidden: tuple[int, ...], dropout: float) -> nn.Sequential:
    layers: list[nn.Module] = []
    width = dim
    for h in hidden:
        layers += [nn.Linear(width, int(h)), nn.ReLU()]
        if dropout:
            layers.append(nn.Dropout(dropout))
        width = int(h)
    return nn.Sequential(*layers)


class DPhi(nn.Module):
    """The decoder: ``forward(g) -> {head: logits}``; one shared trunk, or with ``per_head``
    one trunk per head (``trunks``)."""

    def __init__(self, dim: int, hidden: tuple[int, ...], dropout: float = 0.0,
                 per_head: bool = False) -> None:
        super().__init__()
        width = int(hidden[-1])
        if per_head:
            self.trunks = nn.ModuleDict({k: _trunk(dim, hidden, dropout) for k in HEADS})
        else:
            self.trunk = _trunk(dim, hidden, dropout)
        self.heads = nn.ModuleDict({k: nn.Linear(width, n) for k, n in HEADS.items()})
        self.dim = dim
        self.hidden = tuple(int(h) for h in hidden)
        self.per_head = per_head

    def forward(self, g: torch.Tensor) -> dict[str, torch.Tensor]:
        if self.per_head:
            return {k: head(self.trunks[k](g)) for k, head in self.heads.items()}
        z = self.trunk(g)
        return {k: head(z) for k, head in self.heads.items()}

    def head_parameters(self, head: str) -> list[str]:
        """The state-dict keys that only ``head`` uses (its trunk and read-out; per_head only)."""
        return [k for k in self.state_dict()
                if k.startswith((f"trunks.{head}.", f"heads.{head}."))]


def loss_terms(out: dict[str, torch.Tensor], roi: torch.Tensor, conf: torch.Tensor,
               colour: torch.Tensor, count: torch.Tensor) -> dict[str, torch.Tensor]:
    """The four losses of equation 3.13 (each a mean over the batch; the BCE summed over the
    cells)."""
    bce = F.binary_cross_entropy_with_logits(out["roi"], roi, reduction="none").sum(dim=1)
    return {"spat": bce.mean(),
            "conf": F.cross_entropy(out["confidence"], conf),
            "color": F.cross_entropy(out["colour"], colour),
            "num": F.cross_entropy(out["count"], count)}


def total_loss(terms: dict[str, torch.Tensor], cfg: DecoderConfig) -> torch.Tensor:
    """Equation 3.13: the weighted sum of the four terms."""
    return (cfg.a_spat * terms["spat"] + cfg.b_conf * terms["conf"]
            + cfg.c_color * terms["color"] + cfg.d_num * terms["num"])
