"""D_phi as the tracker's frozen auxiliary pathway (thesis 4.2, figure 4.11 iii).

The thesis trains the tracker with an optional second term: the pre-trained semantic decoder
D_phi, *frozen*, reads the hidden state h_t, and what it reads is supervised against the sub-task's
attributes ("north-east", "three", "blue"), so that h keeps the sentence's semantics through the
walk. Here the targets are what D_phi reads from the true sub-task's sentence embedding g_t, so
every walk step is supervised without a label file:

    L_aux = KL(sigmoid(roi(g)) || sigmoid(roi(h))) + sum_k KL(softmax(k(g)) || softmax(k(h))),
            k in {confidence, colour, count}

(the terms of equation 3.13 with soft targets, less the targets' own entropy so that a perfect
match costs 0; the ROI term summed over the cells as in D_phi's own loss).
The tracker's hidden size is its encoder's dimension, so D_phi must read the same encoder's
embeddings: :func:`load` checks that and says which encoder to train D_phi on. With ``states``
the term is taken only at the steps whose spec state is one of them (the sub-tasks whose
sentences carry a label: ``search``, not ``hold``); by default at every step.
"""

from __future__ import annotations

from pathlib import Path

import torch
from torch import nn
from torch.nn import functional as F  # noqa: N812

from clare.decoder.model import HEADS, DPhi
from clare.errors import DistillError

#: the pathway's weight lambda in the tracker's loss when a decoder is given (the thesis: 1)
WEIGHT = 1.0
#: (head, width) in the order of :meth:`DecoderPathway.forward`'s columns
_ORDER = tuple(HEADS.items())


class DecoderPathway(nn.Module):
    """A frozen D_phi for :class:`clare.distill.train.Trainer`'s ``aux``: ``forward(x)`` is the
    four heads' logits side by side ``[..., 113]``; :meth:`loss` the pathway's loss."""

    def __init__(self, model: DPhi, source: dict | None = None,
                 states: tuple[str, ...] = ()) -> None:
        super().__init__()
        self.model = model
        #: the family states the term supervises (empty: every state)
        self.states = tuple(states)
        for p in self.model.parameters():
            p.requires_grad_(False)
        self.model.eval()
        self.source = dict(source or {})

    def train(self, mode: bool = True) -> DecoderPathway:  # frozen: dropout stays off
        super().train(False)
        return self

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        out = self.model(x)
        return torch.cat([out[k] for k, _ in _ORDER], dim=-1)

    def split(self, logits: torch.Tensor) -> dict[str, torch.Tensor]:
        """The columns of :meth:`forward` back into heads."""
        parts = torch.split(logits, [n for _, n in _ORDER], dim=-1)
        return {k: p for (k, _), p in zip(_ORDER, parts, strict=True)}

    def loss(self, pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        """The module docstring's L_aux, averaged over the rows (targets: logits of D_phi(g))."""
        p, t = self.split(pred), self.split(target)
        q = torch.sigmoid(t["roi"])
        total = (F.binary_cross_entropy_with_logits(p["roi"], q, reduction="none")
                 - F.binary_cross_entropy_with_logits(t["roi"], q, reduction="none")
                 ).sum(-1).mean()
        for k in ("confidence", "colour", "count"):
            total = total + F.kl_div(F.log_softmax(p[k], -1), F.log_softmax(t[k], -1),
                                     reduction="batchmean", log_target=True)
        return total

    def describe(self) -> dict:
        """What the tracker's metadata and checkpoint fingerprint record of the pathway."""
        return {"kind": "decoder", **self.source,
                **({"states": list(self.states)} if self.states else {})}


def load(path: str | Path, encoder_id: str, dim: int,
         states: tuple[str, ...] = ()) -> DecoderPathway:
    """The D_phi at ``path`` (``clare decoder train``'s output) as a pathway for a tracker whose
    encoder is ``encoder_id`` with dimension ``dim``; DistillError when D_phi reads another
    encoder's embeddings."""
    from clare.decoder import io

    model, meta = io.load(path)
    theirs = str(meta.get("encoder", "?"))
    if model.dim != dim or _short(theirs) != _short(encoder_id):
        raise DistillError(
            f"{path}: this decoder reads {theirs} embeddings ({model.dim}-d), the tracker's "
            f"encoder is {encoder_id} ({dim}-d)",
            hint=f"train one on the tracker's encoder: clare decoder train PAIRS.jsonl -o DIR "
                 f"--encoder {encoder_id}")
    return DecoderPathway(model, {"path": str(path), "sha256": io.digest(path), "encoder": theirs,
                                  "dim": model.dim}, states)


def _short(encoder_id: str) -> str:
    """An encoder id with each part's model named by its last path component (no
    ``sentence-transformers/`` prefix), a pooling unit (``words:``, ``clauses:``) kept."""
    def one(part: str) -> str:
        unit, sep, rest = part.partition(":")
        if sep and unit in ("words", "clauses"):
            return f"{unit}:{one(rest)}"
        return part.rsplit("/", 1)[-1]

    return "+".join(one(p) for p in encoder_id.split("+"))


__all__ = ["WEIGHT", "DecoderPathway", "load"]
