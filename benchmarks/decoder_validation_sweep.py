"""D_phi settings scored on the VALIDATION split only (issue 13); the test split is never loaded.

    .venv/bin/clare sentences --explore 4000 --val-n 600 --heldout-n 600 -o runs/explore13b.jsonl
    nice -n 15 .venv/bin/python benchmarks/decoder_validation_sweep.py runs/explore13b.jsonl \
        runs/sweep13.jsonl '[{"lr": 1e-3, "patience": 30, "dropout": 0.5, "per_head": true,
        "_extra": "chash-2048"}]'

Each JSON object is a :class:`~clare.decoder.model.DecoderConfig` (its ``encoder`` ignored)
plus ``_encoder`` (the encoder, any :func:`~clare.distill.encoders.get_encoder` name, e.g.
``words:all-MiniLM-L6-v2+all-MiniLM-L6-v2+chash-2048``; default ``all-MiniLM-L6-v2``, each
part's vectors cached), ``_extra`` (an encoder whose vectors go beside those, uncached, e.g.
``hash-1024``, ``chash-2048``) and ``_std`` (z-score the inputs by the training mean and
spread). Trains on the ``train`` pairs, stops on the ``val`` pairs, appends one JSON
line of validation scores per setting to OUT.
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np

from clare.decoder import data, predict, train
from clare.decoder.model import DecoderConfig
from clare.distill.encoders import get_encoder


def main(path: str, out: str, grid: str) -> None:
    recs = data.load(path)
    tr = [r for r in recs if r.split == "train"]
    va = data.validation_records(recs)
    embedded: dict[str, tuple[data.Pairs, data.Pairs]] = {}
    with open(out, "a", encoding="utf-8") as f:
        for kw in json.loads(grid):
            std, extra = kw.pop("_std", False), kw.pop("_extra", "")
            name = kw.pop("_encoder", "all-MiniLM-L6-v2")
            if name not in embedded:
                enc = get_encoder(name)
                embedded[name] = data.make_pairs(tr, enc), data.make_pairs(va, enc)
            P, V = embedded[name]
            p, v = P, V
            if std:
                mu, sd = P.embeddings.mean(0), P.embeddings.std(0) + 1e-6
                p = data.Pairs(P.texts, (P.embeddings - mu) / sd, P.targets)
                v = data.Pairs(V.texts, (V.embeddings - mu) / sd, V.targets)
            if extra:
                h = get_encoder(extra, cache=False)
                p = data.Pairs(p.texts, np.concatenate([p.embeddings, h.encode(list(p.texts))], 1),
                               p.targets)
                v = data.Pairs(v.texts, np.concatenate([v.embeddings, h.encode(list(v.texts))], 1),
                               v.targets)
            cfg = DecoderConfig(**{k: tuple(x) if k == "hidden" else x for k, x in kw.items()})
            t = time.time()
            model, hist = train.train(cfg, p, v)
            row = {"encoder": name, "cfg": kw, "std": std, "extra": extra,
                   "epochs": len(hist.train),
                   "best": hist.best_epoch, "sec": round(time.time() - t, 1),
                   "cpu": round(hist.cpu_seconds, 1),
                   "val": predict.evaluate(model, v.embeddings, v.targets).to_dict()}
            print(json.dumps(row), flush=True)
            f.write(json.dumps(row) + "\n")
            f.flush()


if __name__ == "__main__":
    main(*sys.argv[1:4])
