"""How far an encoder's own semantics carries D_phi's categorical words to unseen ones (issue 13).

    nice -n 10 .venv/bin/python benchmarks/decoder_lexicon_neighbours.py runs/explore13b.jsonl \
        [ENCODER] [SPLIT] [TEMPLATE]

For each categorical list of the generator (colour words, count phrasings, confidence
sentences), every entry that the ``SPLIT`` pairs use (default ``val``, the validation cut of
the training lexicon; the held-out split is not read unless asked) is encoded alone by
``ENCODER`` (default ``all-MiniLM-L6-v2``) and labelled by (a) its nearest training entry
(cosine, 1-NN) and (b) the nearest class mean of the training entries. ``TEMPLATE`` (default
``{}``, the entry alone) places every colour and count entry in a context before it is encoded
(``"the colour {}"``, ``"{} targets"``); confidence entries are whole sentences and are encoded
as they are. What this measures is
the ceiling of "generalise through the encoder's semantics": a word the encoder puts nearer
another class's words will not be read right by a decoder that only sees that encoder.
"""

from __future__ import annotations

import sys

import numpy as np

from clare.decoder import data
from clare.distill.encoders import get_encoder


def lexicon(records: list, split: str, key: str) -> dict[str, str]:
    """entry -> class of list ``key`` (``colour``, ``count``, ``confidence``) in ``split``."""
    out: dict[str, str] = {}
    for r in records:
        if r.split != split:
            continue
        for entry in r.lexicon:
            name, _, value = entry.partition("=")
            if name.startswith(key + ":"):
                out[value] = name.split(":", 1)[1]
    return out


def main(path: str, encoder: str = "all-MiniLM-L6-v2", split: str = "val",
         template: str = "{}") -> None:
    records = data.load(path)
    enc = get_encoder(encoder)
    for key in ("colour", "count", "confidence"):
        tr, te = lexicon(records, "train", key), lexicon(records, split, key)
        tw, vw = list(tr), list(te)
        form = "{}" if key == "confidence" else template
        t = enc.encode([form.format(w) for w in tw])
        v = enc.encode([form.format(w) for w in vw])
        nn = (v @ t.T).argmax(axis=1)
        classes = sorted(set(tr.values()))
        means = np.stack([t[[i for i, w in enumerate(tw) if tr[w] == c]].mean(axis=0)
                          for c in classes])
        near = (v @ means.T).argmax(axis=1)
        acc_nn = np.mean([tr[tw[j]] == te[w] for w, j in zip(vw, nn, strict=True)])
        acc_mean = np.mean([classes[k] == te[w] for w, k in zip(vw, near, strict=True)])
        wrong = [f"{w!r} ({te[w]}) -> {tw[j]!r} ({tr[tw[j]]})"
                 for w, j in zip(vw, nn, strict=True) if tr[tw[j]] != te[w]]
        print(f"{key} ({form!r}): {len(tw)} training entries, {len(vw)} {split} entries; "
              f"1-NN {acc_nn:.1%}, nearest class mean {acc_mean:.1%}")
        for line in wrong:
            print("   ", line)


if __name__ == "__main__":
    main(*sys.argv[1:5])
