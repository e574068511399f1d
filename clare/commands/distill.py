"""``clare distill TASK_FILES... -o MODEL_DIR``: train a tracker for a family of task automata.

Compiles the task files (one family: their events and state names are joined), draws coverage-
guided walks, embeds the task and sub-task sentences (the task files' own, plus each file's
paraphrase set ``<tasks>/../paraphrases/<stem>.toml`` if there is one, see
:mod:`clare.distill.paraphrases`), trains with validation and early stopping, and writes
``MODEL_DIR/model.safetensors`` + ``model.json`` (+ the resumable ``MODEL_DIR/checkpoint/``).
Running it again on the same directory resumes; ``--restart`` starts over. Same seed (and thread
count), same model. Prints the validation figures; ``--json`` prints them as JSON.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from clare.errors import UsageError

HELP = "train a sentence-conditioned GRU that tracks a family of automata"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from clare.commands import options

    parser.add_argument("tasks", nargs="+", metavar="TASK_FILE", help="task files (.clare)")
    options.add_out(parser, "MODEL_DIR", "directory for the model (created; resumed if it holds "
                    "a run)", required=True)
    options.add_training(parser)
    options.add_stepping(parser)
    parser.add_argument("--paraphrases", metavar="DIR", default=None,
                        help="directory of <task-stem>.toml paraphrase files "
                        "(default: <tasks>/../paraphrases)")
    parser.add_argument("--no-paraphrases", action="store_true",
                        help="use only the sentences in the task files")
    parser.add_argument("--sentences", type=int, default=0, metavar="N",
                        help="train on N sentences per task and per sub-task from the offline "
                        "sentence engine (clare sentences) instead of the paraphrase files; "
                        "its held-out split (by lexicon and template) becomes the held-out "
                        "sentences (default 0: off)")
    parser.add_argument("--sentences-heldout", type=int, default=40, metavar="N",
                        help="held-out engine sentences per label for validation (default 40)")
    parser.add_argument("--sentences-from", action="append", default=[], metavar="FILE",
                        help="JSONL written by clare sentences (repeatable): its train records "
                        "are trained on, its heldout records held out; with --sentences, added "
                        "to the engine's")
    parser.add_argument("--aux-decoder", metavar="PATH", default=None,
                        help="a semantic decoder D_phi (clare decoder train) as the frozen "
                        "auxiliary pathway (thesis 4.2): it must read the tracker's --encoder")
    parser.add_argument("--aux-weight", type=float, default=None, metavar="W",
                        help="the pathway's weight lambda (default with --aux-decoder: 1)")
    parser.add_argument("--aux-states", default=None, metavar="NAME[,NAME]",
                        help="take the pathway's term only at these states (those whose "
                             "sentences carry a label, e.g. search; default every state)")
    parser.add_argument("--cache-dir", metavar="DIR", default=None,
                        help="embedding cache (default $CLARE_CACHE_DIR or ~/.cache/clare)")
    parser.add_argument("--restart", action="store_true",
                        help="discard a checkpoint in MODEL_DIR and start over")
    parser.add_argument("--json", action="store_true", help="print the metrics as JSON")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress output")


def format_metrics(final: dict[str, dict[str, float]]) -> list[str]:
    rows = [f"{'split':<9} {'walks':>6} {'steps':>7} {'state acc':>10} {'task acc':>9} "
            f"{'start acc':>10} {'loss':>8}"]
    for name, m in final.items():
        rows.append(f"{name:<9} {m['walks']:>6} {m['steps']:>7} {m['state_acc']:>10.4%} "
                    f"{m['task_acc']:>9.4%} {m['start_acc']:>10.4%} {m['loss']:>8.5f}")
    return rows


def _pathway(args: argparse.Namespace, train):  # noqa: ANN001, ANN202
    """(TrainConfig with the pathway's weight, the frozen D_phi pathway, the encoder, loaded
    once for both) for --aux-decoder."""
    from dataclasses import replace

    from clare.decoder import pathway
    from clare.distill.encoders import get_encoder

    weight = pathway.WEIGHT if args.aux_weight is None else args.aux_weight
    if weight < 0:
        raise UsageError(f"--aux-weight cannot be negative, got {weight}")
    enc = get_encoder(args.encoder, cache_dir=args.cache_dir)
    states = tuple(n.strip() for n in (args.aux_states or "").split(",") if n.strip())
    if args.aux_states is not None and not states:
        raise UsageError("--aux-states names no state")
    return (replace(train, aux_weight=weight),
            pathway.load(args.aux_decoder, enc.id, enc.dim, states), enc)


def run(args: argparse.Namespace) -> int:
    from clare.distill.paraphrases import find_file
    from clare.distill.paraphrases import load as load_paraphrases
    from clare.dsl import load_task

    for f in args.tasks:
        if not Path(f).is_file():
            raise UsageError(f"no such task file: {f}")
    if args.paraphrases is not None and not Path(args.paraphrases).is_dir():
        raise UsageError(f"--paraphrases {args.paraphrases}: not a directory")
    # the model directory is checked before the (long) training, not after it
    from clare.outputs import check_writable

    out_dir = Path(args.out)
    if out_dir.exists() and not out_dir.is_dir():
        raise UsageError(f"-o {out_dir} is a file, not a model directory")
    check_writable(out_dir / "model.safetensors", what="model")
    from clare.commands import options

    data, train, refine = options.training_configs(args)
    if args.sentences < 0 or args.sentences_heldout < 0:
        raise UsageError("--sentences and --sentences-heldout cannot be negative")
    automata = [load_task(f) for f in args.tasks]
    sets, rejects = [], []
    if args.sentences or args.sentences_from:
        from clare.distill import sentences as engine
        from clare.distill.paraphrases import from_sentences

        records = engine.generate_family(automata, args.sentences, args.sentences_heldout,
                                         seed=args.seed) if args.sentences else []
        for f in args.sentences_from:
            records += engine.load_jsonl(f)
        sets = [from_sentences(a, records, keep_own=False) for a in automata]
        rejects = engine.refusals(records)
    else:
        for f, a in zip(args.tasks, automata, strict=True):
            path = None if args.no_paraphrases else find_file(f, args.paraphrases)
            sets.append(load_paraphrases(a, path))

    from clare.distill.runner import distill

    aux, encoder = None, args.encoder
    if args.aux_decoder is not None:
        train, aux, encoder = _pathway(args, train)
    elif args.aux_weight is not None or args.aux_states is not None:
        raise UsageError(f"{'--aux-weight' if args.aux_weight is not None else '--aux-states'} "
                         "needs --aux-decoder")
    log = (lambda m: None) if args.quiet else (lambda m: print(m, file=sys.stderr))
    on_eval = None
    if not args.quiet and not sys.stderr.isatty():  # no progress bar: one line per evaluation
        def on_eval(e: dict) -> None:
            v = e["val"]
            print(f"step {e['step']} ({e['seconds']:.0f}s): train loss {e['train_loss']:.5f}, "
                  f"val loss {v['loss']:.5f}, state acc {v['state_acc']:.4%}, "
                  f"task acc {v['task_acc']:.4%}", file=sys.stderr, flush=True)
    result = distill(
        automata, args.out, encoder=encoder, data=data, train=train, paraphrases=sets,
        sources=[str(f) for f in args.tasks], restart=args.restart, refine=refine,
        progress=False if args.quiet else None, cache_dir=args.cache_dir, log=log,
        on_eval=on_eval, rejects=rejects, aux=aux,
    )
    m = result.metrics
    if args.json:
        print(json.dumps(m, indent=1, default=float))
    else:
        print(f"wrote {Path(args.out) / 'model.safetensors'} "
              f"({m['steps']} steps, {m['train_seconds']:.1f}s, best step {m['best_step']}, "
              f"stopped: {m['stopped']})")
        for line in format_metrics(m["final"]):
            print(line)
    return 0
