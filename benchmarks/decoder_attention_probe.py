"""Would a decoder that picks the words per head read D_phi's categorical heads better? (issue 13)

    OMP_NUM_THREADS=1 nice -n 5 .venv/bin/python benchmarks/decoder_attention_probe.py \
        runs/s13/explore13b.jsonl [--encoder all-MiniLM-L6-v2] [--units words+clauses] \
        [--seed 0] [--heldout] [--json OUT.json]

D_phi reads one pooled vector per sentence, and a colour word is one of about 30 words averaged
and max-pooled with the rest (docs/benchmarks.md, "D_phi with a larger encoder"). This probe
keeps the sentence as a *set* of unit vectors instead (every word and every clause, each encoded
alone by ``--encoder``, :func:`clare.distill.encoders.words` / ``clauses``, plus a flag saying
which kind it is) and gives each categorical head its own attention over the set: a scoring
layer ``tanh(W v) . q_k``, a softmax over the sentence's units, the weighted sum of the units,
then a small MLP to the head's classes (colour 5, count 5, confidence 3). Cross-entropy summed
over the heads, Adam 1e-3, batch 128, early stopping on the validation loss (patience 20).

It trains on the ``train`` pairs and chooses its epoch on the ``val`` pairs (the validation cut
of the training lexicon). The held-out test split is scored only with ``--heldout``, once.
Printed beside it: the pooled D_phi's figures for the same file come from ``clare decoder train``
(docs/benchmarks.md). It is a probe of the architecture, not a D_phi: no ROI head, and it reads
a set, which the tracker's auxiliary pathway (one hidden vector) cannot give it.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch
from torch import nn

from clare.decoder import data
from clare.distill.encoders import clauses, get_encoder, words
from clare.explore.labels import COLOURS, CONFIDENCES, COUNTS

HEADS = {"colour": len(COLOURS), "count": len(COUNTS), "confidence": len(CONFIDENCES)}


def unit_sets(texts: list[str], enc, kinds: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    """``[N, U, d + 1]`` unit vectors (each with a kind flag: 0 word, 1 clause) and ``[N, U]``
    masks, U the most units of any sentence."""
    split = {"words": words, "clauses": clauses}
    per = [[(u, k) for k, kind in enumerate(kinds) for u in split[kind](t)] or [(t, 0)]
           for t in texts]
    distinct = list(dict.fromkeys(u for us in per for u, _ in us))
    vecs = np.asarray(enc.encode(distinct), dtype=np.float32).reshape(len(distinct), -1)
    row = {u: i for i, u in enumerate(distinct)}
    width = max(len(us) for us in per)
    x = np.zeros((len(texts), width, vecs.shape[1] + 1), dtype=np.float32)
    mask = np.zeros((len(texts), width), dtype=bool)
    for i, us in enumerate(per):
        for j, (u, k) in enumerate(us):
            x[i, j, :-1] = vecs[row[u]]
            x[i, j, -1] = k
            mask[i, j] = True
    return x, mask


class HeadAttention(nn.Module):
    """One attention pool and classifier per categorical head."""

    def __init__(self, dim: int, hidden: int = 64) -> None:
        super().__init__()
        self.score = nn.ModuleDict({k: nn.Sequential(nn.Linear(dim, hidden), nn.Tanh(),
                                                     nn.Linear(hidden, 1)) for k in HEADS})
        self.out = nn.ModuleDict({k: nn.Sequential(nn.Linear(dim, hidden), nn.ReLU(),
                                                   nn.Dropout(0.3), nn.Linear(hidden, c))
                                  for k, c in HEADS.items()})

    def forward(self, x: torch.Tensor, mask: torch.Tensor) -> dict[str, torch.Tensor]:
        out = {}
        for k in HEADS:
            s = self.score[k](x).squeeze(-1).masked_fill(~mask, float("-inf"))
            a = torch.softmax(s, dim=-1).unsqueeze(-1)
            out[k] = self.out[k]((a * x).sum(1))
        return out


def _targets(records) -> dict[str, torch.Tensor]:
    t = data.targets([r.explore_label for r in records])
    return {"colour": torch.as_tensor(t.colour), "count": torch.as_tensor(t.count),
            "confidence": torch.as_tensor(t.confidence)}


def _loss(model, x, m, y) -> torch.Tensor:
    out = model(x, m)
    return sum(nn.functional.cross_entropy(out[k], y[k]) for k in HEADS)


@torch.no_grad()
def accuracy(model, x, m, y) -> dict[str, float]:
    model.eval()
    out = model(x, m)
    return {k: float((out[k].argmax(-1) == y[k]).float().mean()) for k in HEADS}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("pairs")
    ap.add_argument("--encoder", default="all-MiniLM-L6-v2")
    ap.add_argument("--units", default="words+clauses", help="words, clauses or words+clauses")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--epochs", type=int, default=300)
    ap.add_argument("--patience", type=int, default=20)
    ap.add_argument("--heldout", action="store_true", help="also score the held-out test split")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    kinds = tuple(args.units.split("+"))
    if not set(kinds) <= {"words", "clauses"}:
        ap.error("--units: words, clauses or words+clauses")
    torch.manual_seed(args.seed)
    rng = np.random.default_rng(args.seed)
    records = data.load(args.pairs)
    train, held = data.split_records(records)
    val = data.validation_records(records)
    if not train or not val:
        sys.exit(f"{args.pairs}: needs train and val pairs (clare sentences --explore --val-n)")
    enc = get_encoder(args.encoder)
    t0 = time.perf_counter()
    sets = {}
    for name, recs in (("train", train), ("val", val)) + ((("heldout", held),)
                                                        if args.heldout else ()):
        x, m = unit_sets([r.text for r in recs], enc, kinds)
        sets[name] = (torch.as_tensor(x), torch.as_tensor(m), _targets(recs))
    embed_s = time.perf_counter() - t0
    x, m, y = sets["train"]
    model = HeadAttention(x.shape[-1])
    opt = torch.optim.Adam(model.parameters(), lr=1e-3, weight_decay=1e-4)
    best, best_state, since, ran = float("inf"), None, 0, 0
    t1 = time.perf_counter()
    for epoch in range(1, args.epochs + 1):
        ran = epoch
        model.train()
        order = rng.permutation(len(x))
        for s in range(0, len(order), 128):
            i = torch.as_tensor(order[s:s + 128])
            opt.zero_grad()
            _loss(model, x[i], m[i], {k: v[i] for k, v in y.items()}).backward()
            opt.step()
        model.eval()
        with torch.no_grad():
            v = float(_loss(model, *sets["val"]))
        if v < best:
            best, since = v, 0
            best_state = {k: t.clone() for k, t in model.state_dict().items()}
        else:
            since += 1
            if since >= args.patience:
                break
    train_s = time.perf_counter() - t1
    model.load_state_dict(best_state)
    result = {"args": vars(args), "epochs": ran, "best_val_loss": best,
              "embed_s": round(embed_s, 1), "train_s": round(train_s, 1),
              "val": accuracy(model, *sets["val"])}
    if args.heldout:
        result["heldout"] = accuracy(model, *sets["heldout"])
    print(f"{args.units} over {args.encoder}: {ran} epochs ({train_s:.0f} s), best val loss "
          f"{best:.3f}")
    for split in ("val", "heldout"):
        if split in result:
            print(f"  {split:<8} " + "  ".join(f"{k} {v:.1%}" for k, v in result[split].items()))
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
