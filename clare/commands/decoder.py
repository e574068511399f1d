"""``clare decoder train|eval|show``: the semantic decoder D_phi (thesis 3.5.1).

- ``train DATA.jsonl -o MODEL``: embed the pairs of ``clare sentences --explore`` (cached),
  train D_phi on the ``train`` split (Adam, eq. 3.13), measure the held-out split's loss every
  epoch; write ``MODEL.safetensors`` and ``MODEL.json`` (encoder, layout, config, data digest,
  loss history, held-out scores and the training mean / majority baseline).
- ``eval MODEL DATA.jsonl``: centroid error, top-m IoU, colour, count and confidence accuracy
  on a split, beside the baseline; ``--check`` exits 1 when a target is missed.
- ``show MODEL SENTENCE``: decode one sentence; print the categorical heads and the grid, draw
  the predicted grid as a PNG.

Exit 0 on success, 1 on unusable data or a model that cannot be read (or a missed target with
``--check``), 2 on bad usage (a missing file, a bad option value).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from clare.decoder.model import DecoderConfig
from clare.errors import DistillError, UsageError

HELP = "train, evaluate and query the semantic decoder D_phi (sentence -> ROI label)"


def _hidden(text: str) -> tuple[int, ...]:
    try:
        out = tuple(int(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected sizes like 128,128, got {text!r}") from None
    if not out or min(out) < 1:
        raise argparse.ArgumentTypeError(f"hidden sizes must be positive, got {text!r}")
    return out


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="action", metavar="ACTION", parser_class=type(parser))
    sub.required = True
    t = sub.add_parser("train", help="train D_phi on exploration pairs")
    t.add_argument("data", metavar="DATA.jsonl", help="pairs from clare sentences --explore")
    t.add_argument("-o", "--output", required=True, metavar="MODEL",
                   help="writes MODEL.safetensors and MODEL.json")
    d = DecoderConfig()
    t.add_argument("--encoder", default=d.encoder,
                   help=f"sentence encoder, A+B side by side (default {d.encoder}; thesis: "
                        "all-MiniLM-L6-v2)")
    t.add_argument("--hidden", type=_hidden, default=d.hidden, metavar="H,H",
                   help=f"hidden layer sizes (default {','.join(map(str, d.hidden))}; thesis: "
                        "128 / 128,128 / 256,256)")
    t.add_argument("--epochs", type=int, default=d.epochs,
                   help=f"most epochs (default {d.epochs})")
    t.add_argument("--lr", type=float, default=d.lr,
                   help=f"Adam learning rate (default {d.lr:g})")
    t.add_argument("--batch-size", type=int, default=d.batch_size,
                   help=f"batch size (default {d.batch_size})")
    t.add_argument("--dropout", type=float, default=d.dropout,
                   help=f"dropout (default {d.dropout:g}; thesis 0)")
    t.add_argument("--weight-decay", type=float, default=d.weight_decay,
                   help=f"Adam weight decay (default {d.weight_decay:g}; thesis 0)")
    t.add_argument("--weights", type=float, nargs=4,
                   default=(d.a_spat, d.b_conf, d.c_color, d.d_num),
                   metavar=("A", "B", "C", "D"),
                   help="eq. 3.13 weights of the grid, confidence, colour and count losses "
                        f"(default {d.a_spat:g} {d.b_conf:g} {d.c_color:g} {d.d_num:g})")
    t.add_argument("--patience", type=int, default=d.patience,
                   help="stop once the validation split's loss (split 'val', from clare "
                        "sentences --explore --val-n) has not improved for this many epochs, "
                        f"keep the best epoch's weights (default {d.patience}; 0 never)")
    t.add_argument("--per-head", action=argparse.BooleanOptionalAction, default=d.per_head,
                   help="one trunk per head, each kept at its own best validation epoch "
                        f"(default {'on' if d.per_head else 'off'}; thesis: one shared trunk)")
    t.add_argument("--seed", type=int, default=d.seed)
    t.add_argument("--cache-dir", metavar="DIR", help="embedding cache (default ~/.cache/clare)")
    t.add_argument("--json", action="store_true", help="print the summary as JSON")
    e = sub.add_parser("eval", help="score D_phi on a split beside the mean/majority baseline")
    e.add_argument("model", metavar="MODEL")
    e.add_argument("data", metavar="DATA.jsonl")
    e.add_argument("--split", choices=("heldout", "val", "train", "all"), default="heldout")
    e.add_argument("--check", action="store_true",
                   help="exit 1 when a target (centroid <= 1 cell, colour and count >= 98%%, "
                        "confidence >= 95%%) is missed")
    e.add_argument("--cache-dir", metavar="DIR")
    e.add_argument("--json", action="store_true")
    s = sub.add_parser("show", help="decode one sentence: heads printed, grid drawn")
    s.add_argument("model", metavar="MODEL")
    s.add_argument("sentence", metavar="SENTENCE")
    s.add_argument("-o", "--output", default="decoded.png", metavar="PNG",
                   help="where to draw the predicted grid (default decoded.png)")
    s.add_argument("--cache-dir", metavar="DIR")
    s.add_argument("--json", action="store_true")


def _data(path: str):
    from clare.decoder import data

    if not Path(path).is_file():
        raise UsageError(f"no such data file: {path}",
                         hint="make one with `clare sentences --explore 3000 -o DATA.jsonl`")
    return data.load(path)


def _model(path: str):
    from clare.decoder import io

    w, m = io.paths(path)
    if not w.is_file() or not m.is_file():
        raise UsageError(f"no such decoder: {w} and {m} are both needed",
                         hint="train one with `clare decoder train`")
    return io.load(path)


def _encoder(name: str | None, cache_dir: str | None):
    from clare.distill.encoders import get_encoder

    return get_encoder(name, cache_dir=cache_dir)


def _train(args: argparse.Namespace) -> int:
    from clare.decoder import data, io, metrics, predict, train

    if args.epochs < 1 or args.batch_size < 1 or args.lr <= 0 or args.patience < 0:
        raise UsageError("--epochs and --batch-size must be >= 1, --lr > 0, --patience >= 0")
    if not 0 <= args.dropout < 1 or args.weight_decay < 0 or min(args.weights) < 0:
        raise UsageError("--dropout must be in [0, 1), --weight-decay and --weights >= 0")
    out = Path(args.output)
    if not out.parent.is_dir():
        raise UsageError(f"no such directory: {out.parent}")
    records = _data(args.data)
    tr, ho = data.split_records(records)
    vr = data.validation_records(records)
    if not tr:
        raise DistillError(f"{args.data}: no training pairs (split 'train')")
    cfg = DecoderConfig(hidden=args.hidden, lr=args.lr, batch_size=args.batch_size,
                        epochs=args.epochs, a_spat=args.weights[0], b_conf=args.weights[1],
                        c_color=args.weights[2], d_num=args.weights[3], seed=args.seed,
                        dropout=args.dropout, weight_decay=args.weight_decay,
                        patience=args.patience, per_head=args.per_head,
                        encoder=args.encoder)
    enc = _encoder(args.encoder, args.cache_dir)
    train_pairs = data.make_pairs(tr, enc)
    held_pairs = data.make_pairs(ho, enc) if ho else None
    val_pairs = data.make_pairs(vr, enc) if vr else None
    bar = None
    if sys.stderr.isatty() and not args.json:
        from tqdm import tqdm

        bar = tqdm(total=cfg.epochs, desc="D_phi", unit="epoch")

    def tick(epoch: int, loss: float, val: float | None) -> None:
        if bar is not None:
            bar.update(1)
            bar.set_postfix(loss=f"{loss:.3f}", val="-" if val is None else f"{val:.3f}")

    # the held-out split is only measured, never used to stop: without a validation split
    # the model is the last epoch's
    model, hist = train.train(cfg, train_pairs, val_pairs, progress=tick, test=held_pairs)
    if bar is not None:
        bar.close()
    base = metrics.fit_baseline(train_pairs.targets)
    summary: dict = {"output": str(out), "encoder": enc.id, "train_pairs": len(tr),
                     "val_pairs": len(vr), "heldout_pairs": len(ho),
                     "epochs": len(hist.train), "best_epoch": hist.best_epoch,
                     "train_seconds": round(hist.seconds, 1),
                     "train_cpu_seconds": round(hist.cpu_seconds, 1)}
    if val_pairs is not None:
        summary["val"] = predict.evaluate(model, val_pairs.embeddings,
                                          val_pairs.targets).to_dict()
        summary["val_baseline"] = base.scores(val_pairs.targets).to_dict()
    if held_pairs is not None:
        summary["heldout"] = predict.evaluate(model, held_pairs.embeddings,
                                              held_pairs.targets).to_dict()
        summary["baseline"] = base.scores(held_pairs.targets).to_dict()
    meta = {"encoder": enc.id, "config": cfg.to_dict(), "data": {
        "path": str(args.data), "digest": data.digest(tr), "train": len(tr), "val": len(vr),
        "heldout": len(ho)}, "baseline": base.to_dict(), "history": hist.to_dict(),
        "scores": {k: summary[k] for k in ("val", "val_baseline", "heldout", "baseline")
                   if k in summary}}
    io.save(model, out, meta)
    if args.json:
        print(json.dumps(summary, indent=1))
    else:
        print(f"trained D_phi {list(cfg.hidden)} on {len(tr)} pairs ({enc.id}), "
              f"{len(hist.train)} epochs (weights of epoch {hist.best_epoch + 1}) in "
              f"{hist.seconds:.1f} s ({hist.cpu_seconds:.1f} s CPU); wrote {io.paths(out)[0]} "
              f"and {io.paths(out)[1]}")
        if "val" in summary:
            print("validation split:")
            _table(summary["val"], summary["val_baseline"], len(vr))
        if "heldout" in summary:
            print("held-out split:")
            _table(summary["heldout"], summary["baseline"], len(ho))
    return 0


def _table(s: dict, b: dict, n: int) -> None:
    rows = (("centroid error, median (cells)", "centroid_median", "{:.2f}"),
            ("centroid error, mean (cells)", "centroid_mean", "{:.2f}"),
            ("top-m IoU, mean", "iou_mean", "{:.3f}"),
            ("colour accuracy", "colour_acc", "{:.1%}"),
            ("count accuracy", "count_acc", "{:.1%}"),
            ("confidence accuracy", "confidence_acc", "{:.1%}"))
    print(f"pairs: {n}")
    print(f"  {'metric':32s} {'D_phi':>8s} {'baseline':>9s}")
    for name, key, fmt in rows:
        print(f"  {name:32s} {fmt.format(s[key]):>8s} {fmt.format(b[key]):>9s}")


def _eval(args: argparse.Namespace) -> int:
    from clare.decoder import data, metrics, predict

    model, meta = _model(args.model)
    records = _data(args.data)
    if args.split != "all":
        records = [r for r in records if r.split == args.split]
    if not records:
        raise DistillError(f"{args.data}: no pairs in split {args.split!r}")
    enc = _encoder(meta.get("encoder"), args.cache_dir)
    if enc.dim != model.dim:
        raise DistillError(f"the decoder reads {model.dim}-d embeddings, the encoder "
                           f"{enc.id} writes {enc.dim}-d")
    pairs = data.make_pairs(records, enc)
    s = predict.evaluate(model, pairs.embeddings, pairs.targets)
    b = metrics.Baseline.from_dict(meta["baseline"]).scores(pairs.targets)
    misses = s.misses()
    if args.json:
        print(json.dumps({"split": args.split, "n": len(records), "decoder": s.to_dict(),
                          "baseline": b.to_dict(), "targets": metrics.TARGETS,
                          "missed": misses}, indent=1))
    else:
        print(f"D_phi {meta.get('hidden')} ({meta.get('encoder')}) on {args.data} "
              f"[{args.split}]")
        _table(s.to_dict(), b.to_dict(), len(records))
        print("targets met" if not misses else f"targets missed: {', '.join(misses)}")
    return 1 if args.check and misses else 0


def _show(args: argparse.Namespace) -> int:
    from clare.decoder.predict import predict_one
    from clare.explore.render import grid_image

    if not args.sentence.strip():
        raise UsageError("the sentence is empty")
    model, meta = _model(args.model)
    out = Path(args.output)
    if not out.parent.is_dir():
        raise UsageError(f"no such directory: {out.parent}")
    enc = _encoder(meta.get("encoder"), args.cache_dir)
    if enc.dim != model.dim:
        raise DistillError(f"the decoder reads {model.dim}-d embeddings, the encoder "
                           f"{enc.id} writes {enc.dim}-d")
    p = predict_one(model, enc.encode([args.sentence])[0])
    grid_image(p.grid, p.colour, probabilities=True).save(out, format="PNG")
    if args.json:
        print(json.dumps({"sentence": args.sentence, "png": str(out), **p.to_dict()}))
        return 0
    print(f"colour:     {p.colour} ({p.colour_p:.0%})")
    print(f"count:      {p.count} ({p.count_p:.0%})")
    print(f"confidence: {p.confidence} ({p.confidence_p:.0%})")
    print("grid (north up; # > 0.5, + > 0.25, . else):")
    for row in p.grid:
        print("  " + "".join("#" if v > 0.5 else "+" if v > 0.25 else "." for v in row))
    print(f"drew {out}")
    return 0


def run(args: argparse.Namespace) -> int:
    return {"train": _train, "eval": _eval, "show": _show}[args.action](args)
