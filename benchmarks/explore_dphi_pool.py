"""How well a D_phi reads the exploration policy's own sentences, and whether it trained on them.

The policy's episodes draw from :func:`clare.policy.explore_env.sentence_pool` (``pool``
generated pairs of the training lexicon, and with ``split="heldout"`` the same labels in the
held-out templates and lexicon). For each phrasing: how many of the pool's sentences (and label
keys) are in the decoder's training data, and D_phi's scores on the pool
(:mod:`clare.decoder.metrics`) beside the training-mean baseline::

    python benchmarks/explore_dphi_pool.py runs/s13/dphi13 runs/s13/explore13b.jsonl --pool 256
"""

from __future__ import annotations

import argparse
import json


def main() -> None:
    from clare.decoder import data, io
    from clare.decoder.metrics import baseline
    from clare.decoder.predict import evaluate
    from clare.distill.encoders import get_encoder
    from clare.policy.explore_env import ExploreEnvConfig, sentence_pool

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("decoder", help="the D_phi MODEL (clare decoder train -o MODEL)")
    ap.add_argument("data", help="the JSONL it was trained on (clare sentences --explore)")
    ap.add_argument("--pool", type=int, default=ExploreEnvConfig.pool)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    model, meta = io.load(args.decoder)
    enc = get_encoder(meta["encoder"])
    records = data.load(args.data)
    train = [r for r in records if r.split == "train"]
    rows = {}
    for split in ("train", "heldout"):
        pool = sentence_pool(ExploreEnvConfig(pool=args.pool, split=split))
        pairs = data.make_pairs(pool, enc)
        s = evaluate(model, pairs.embeddings, pairs.targets)
        b = baseline(data.targets([r.explore_label for r in train]), pairs.targets)
        seen = {k: {r.text for r in records if r.split == k} for k in ("train", "val", "heldout")}
        keys = {r.state for r in train}
        rows[split] = {"scores": s.to_dict(), "baseline_centroid_median": b.centroid_median,
                       "texts_in": {k: sum(r.text in v for r in pool) for k, v in seen.items()},
                       "label_keys_in_train": sum(r.state in keys for r in pool)}
        print(f"pool phrasing {split}: {len(pool)} sentences; in D_phi's data (train/val/heldout)"
              f" {rows[split]['texts_in']}; label keys in its training split "
              f"{rows[split]['label_keys_in_train']}")
        print(f"  centroid median {s.centroid_median:.2f} cells (baseline "
              f"{b.centroid_median:.2f}), mean {s.centroid_mean:.2f}, IoU {s.iou_mean:.3f}, "
              f"colour {s.colour_acc:.3f}, count {s.count_acc:.3f}, "
              f"confidence {s.confidence_acc:.3f}")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump({"args": vars(args), "encoder": meta["encoder"], "rows": rows}, f,
                      indent=1)


if __name__ == "__main__":
    main()
