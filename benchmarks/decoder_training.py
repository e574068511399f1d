"""Thesis figures 3.3/3.4 and D_phi's held-out table: decoder sizes x encoders, side by side.

    .venv/bin/clare sentences --explore 3000 --heldout-n 600 -o runs/explore.jsonl
    nice -n 10 .venv/bin/python benchmarks/decoder_training.py runs/explore.jsonl \
        [--epochs 750] [--encoders all-MiniLM-L6-v2,hash-384] [--sizes 128 128,128 256,256] \
        [--jobs 3] [--out docs/img/decoder] [--save runs/dphi]

Trains D_phi (thesis defaults: Adam 1e-4, batch 128, eq. 3.13 with equal weights) on the
``train`` split for every (encoder, hidden layout), measures the held-out split (by template
and lexicon) every epoch, and writes ``OUT_fig3_3.png`` (validation loss vs epochs per encoder,
[128, 128]), ``OUT_fig3_4.png`` (per decoder size, one panel per encoder) and ``OUT.json``; prints
the held-out scores beside the training mean / majority baseline. Encoders: every one available
offline (all-MiniLM-L6-v2 is the only sentence-transformers model installed here; ``hash-384``
is the signed-hashing bag of words, a no-semantics reference). Runs go to ``--jobs`` processes
of one torch thread each. ``--save`` also writes the (first encoder, [128, 128]) model.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path


def _one(job: dict) -> dict:
    from clare.decoder import data, io, metrics, predict, train
    from clare.decoder.model import DecoderConfig
    from clare.distill.encoders import get_encoder

    records = data.load(job["data"])
    tr, ho = data.split_records(records)
    enc = get_encoder(job["encoder"])
    P, H = data.make_pairs(tr, enc), data.make_pairs(ho, enc)
    cfg = DecoderConfig.thesis(hidden=tuple(job["hidden"]), epochs=job["epochs"],
                               seed=job["seed"], encoder=job["encoder"])
    model, hist = train.train(cfg, P, H)
    out = {**job, "encoder_id": enc.id, "seconds": hist.seconds, "val": list(hist.val),
           "train": list(hist.train), "val_terms_last": hist.val_terms[-1],
           "heldout": predict.evaluate(model, H.embeddings, H.targets).to_dict(),
           "train_scores": predict.evaluate(model, P.embeddings, P.targets).to_dict(),
           "baseline": metrics.baseline(P.targets, H.targets).to_dict(),
           "load": os.getloadavg()[0]}
    if job.get("save"):
        io.save(model, job["save"], {"encoder": enc.id, "config": cfg.to_dict(),
                                     "data": {"path": job["data"], "digest": data.digest(tr),
                                              "train": len(tr), "heldout": len(ho)},
                                     "baseline": metrics.fit_baseline(P.targets).to_dict(),
                                     "history": hist.to_dict(),
                                     "scores": {"heldout": out["heldout"],
                                                "baseline": out["baseline"]}})
    return out


def _plots(results: list[dict], out: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    encoders = list(dict.fromkeys(r["encoder"] for r in results))
    fig, ax = plt.subplots(figsize=(6, 4))
    for r in results:
        if r["hidden"] == [128, 128]:
            ax.plot(r["val"], label=r["encoder"])
    ax.set(xlabel="epoch", ylabel="validation loss (eq. 3.13, held-out split)",
           title="Fig. 3.3: D_phi [128, 128] per encoder")
    ax.legend()
    fig.tight_layout()
    fig.savefig(f"{out}_fig3_3.png", dpi=120)
    fig, axes = plt.subplots(1, len(encoders), figsize=(5 * len(encoders), 4), squeeze=False)
    for ax, e in zip(axes[0], encoders, strict=True):
        for r in results:
            if r["encoder"] == e:
                ax.plot(r["val"], label=str(r["hidden"]))
        ax.set(xlabel="epoch", ylabel="validation loss", title=f"Fig. 3.4: {e}")
        ax.legend(title="hidden")
    fig.tight_layout()
    fig.savefig(f"{out}_fig3_4.png", dpi=120)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("data")
    ap.add_argument("--epochs", type=int, default=750)
    ap.add_argument("--encoders", default="all-MiniLM-L6-v2,hash-384")
    ap.add_argument("--sizes", nargs="+", default=["128", "128,128", "256,256"])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=3)
    ap.add_argument("--out", default="docs/img/decoder")
    ap.add_argument("--save", default=None)
    args = ap.parse_args(argv)
    jobs = []
    for e in args.encoders.split(","):
        for s in args.sizes:
            hidden = [int(x) for x in s.split(",")]
            save = args.save if (args.save and e == args.encoders.split(",")[0]
                                 and hidden == [128, 128]) else None
            jobs.append({"data": args.data, "encoder": e, "hidden": hidden,
                         "epochs": args.epochs, "seed": args.seed, "save": save})
    # embed once per encoder before the pool (the cache then serves every job)
    from clare.decoder import data
    from clare.distill.encoders import get_encoder

    recs = data.load(args.data)
    for e in args.encoders.split(","):
        t = time.perf_counter()
        enc = get_encoder(e)
        data.make_pairs(recs, enc)
        print(f"embedded {len(recs)} sentences with {e}: {time.perf_counter() - t:.1f} s "
              f"({enc.stats})", file=sys.stderr)
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        results = list(pool.map(_one, jobs))
    wall = time.perf_counter() - t0
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    with open(f"{args.out}.json", "w") as f:
        json.dump({"wall_s": wall, "load_end": os.getloadavg(), "runs": results}, f, indent=1)
    _plots(results, args.out)
    keys = ("centroid_median", "iou_mean", "colour_acc", "count_acc", "confidence_acc")
    print(f"{'encoder':18s} {'hidden':10s} {'train s':>8s} {'load':>5s} "
          + " ".join(f"{k:>15s}" for k in keys))
    for r in results:
        print(f"{r['encoder']:18s} {str(r['hidden']):10s} {r['seconds']:8.1f} {r['load']:5.1f} "
              + " ".join(f"{r['heldout'][k]:15.3f}" for k in keys))
    b = results[0]["baseline"]
    print(f"{'baseline (mean/majority)':38s}  " + " ".join(f"{b[k]:15.3f}" for k in keys))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
