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
    from clare.distill.dataset import DataConfig
    from clare.distill.train import TrainConfig
    from clare.distill.walks import WalkConfig

    t, w, d = TrainConfig(), WalkConfig(), DataConfig()
    parser.add_argument("tasks", nargs="+", metavar="TASK_FILE", help="task files (.clare)")
    parser.add_argument("-o", "--output", required=True, metavar="MODEL_DIR",
                        help="directory for the model (created; resumed if it holds a run)")
    parser.add_argument("--encoder", default=None, metavar="NAME",
                        help="sentence encoder: all-MiniLM-L6-v2 (default), a local model "
                        "directory, a model id in the local HF cache, or hash-<dim> (tests)")
    parser.add_argument("--budget", type=float, default=600.0, metavar="SECONDS",
                        help="wall-clock training budget (default 600)")
    parser.add_argument("--seed", type=int, default=t.seed, help="random seed (default 0)")
    parser.add_argument("--steps", type=int, default=t.max_steps, metavar="N",
                        help=f"most training steps (default {t.max_steps})")
    parser.add_argument("--batch-size", type=int, default=t.batch_size, metavar="B")
    parser.add_argument("--lr", type=float, default=t.lr)
    parser.add_argument("--grounding", type=float, default=t.grounding, metavar="P",
                        help=f"latent grounding probability per step (default {t.grounding})")
    parser.add_argument("--loss", choices=("bce", "ce"), default=t.loss)
    parser.add_argument("--embed-noise", type=float, default=t.embed_noise, metavar="SIGMA",
                        help="jitter task/sub-task embeddings during training "
                        f"(default {t.embed_noise})")
    parser.add_argument("--sentence-mix", type=float, default=t.sentence_mix, metavar="P",
                        help="mix two training sentences of the same task/sub-task with "
                        f"probability P per position (default {t.sentence_mix})")
    parser.add_argument("--weight-decay", type=float, default=t.weight_decay, metavar="W",
                        help="decoupled weight decay (AdamW; 0 gives plain Adam) "
                        f"(default {t.weight_decay})")
    parser.add_argument("--decay", choices=("all", "decoder"), default=t.decay,
                        help="which weights --weight-decay decays: the read-out (decoder and start "
                        f"cell) or every weight (default {t.decay})")
    parser.add_argument("--init-weight", type=float, default=t.init_weight, metavar="MU",
                        help="weight of the NL-initialisation loss on the start step from every "
                        f"sub-task sentence (default {t.init_weight})")
    parser.add_argument("--start-cell", action=argparse.BooleanOptionalAction,
                        default=t.start_cell,
                        help="give the start step recurrent weights of its own, apart from the "
                        "event dynamics; --no-start-cell shares W_h as in the thesis "
                        f"(default {t.start_cell})")
    parser.add_argument("--reject-weight", type=float, default=t.reject_weight, metavar="W",
                        help="weight of the refusal loss on the engine's off-topic and "
                        "ambiguous sentences (with --sentences; default "
                        f"{t.reject_weight})")
    parser.add_argument("--decoder-hidden", type=int, default=t.decoder_hidden, metavar="N")
    parser.add_argument("--eval-every", type=int, default=t.eval_every, metavar="N")
    parser.add_argument("--patience", type=int, default=t.patience, metavar="N")
    parser.add_argument("--threads", type=int, default=t.threads, metavar="N",
                        help="torch threads (default 1: fastest on a shared 2-core machine)")
    parser.add_argument("--walks", type=int, default=w.walks, metavar="N",
                        help=f"training walks per automaton (default {w.walks})")
    parser.add_argument("--min-length", type=int, default=w.min_length, metavar="N")
    parser.add_argument("--max-length", type=int, default=w.max_length, metavar="N")
    parser.add_argument("--random-start", type=float, default=w.random_start, metavar="P",
                        help="fraction of walks starting from an NL-initialised random state")
    from clare.distill.hold import RECIPE

    parser.add_argument("--dwell-walks", type=int, default=RECIPE["hold"].walks, metavar="N",
                        help="dwell walks per automaton (held events, never grounded; "
                        f"docs/distill.md; default {RECIPE['hold'].walks}, 0: off)")
    parser.add_argument("--engine-sentences", type=int, default=RECIPE["engine_sentences"],
                        metavar="N", help="sentence-engine training sentences added per task and "
                        f"sub-task (default {RECIPE['engine_sentences']}, 0: off)")
    parser.add_argument("--val-walks", type=int, default=d.val_walks, metavar="N",
                        help=f"held-out walks per automaton (default {d.val_walks})")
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
    parser.add_argument("--cache-dir", metavar="DIR", default=None,
                        help="embedding cache (default $CLARE_CACHE_DIR or ~/.cache/clare)")
    parser.add_argument("--refine-rounds", type=int, default=4, metavar="N",
                        help="counterexample-guided refinement rounds after the first fit "
                        "(default 4; 0 turns it off; docs/distill.md)")
    parser.add_argument("--restart", action="store_true",
                        help="discard a checkpoint in MODEL_DIR and start over")
    parser.add_argument("--json", action="store_true", help="print the metrics as JSON")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress output")


def _configs(args: argparse.Namespace):  # noqa: ANN202
    from clare.distill.dataset import DataConfig
    from clare.distill.train import TrainConfig
    from clare.distill.walks import WalkConfig

    walks = WalkConfig(walks=args.walks, min_length=args.min_length, max_length=args.max_length,
                       random_start=args.random_start if args.grounding > 0 else 0.0)
    from dataclasses import replace

    from clare.distill.hold import RECIPE

    if args.dwell_walks < 0 or args.engine_sentences < 0:
        raise UsageError("--dwell-walks and --engine-sentences cannot be negative")
    data = DataConfig(walks=walks, val_walks=args.val_walks,
                      hold=replace(RECIPE["hold"], walks=args.dwell_walks),
                      engine_sentences=args.engine_sentences)
    train = TrainConfig(
        seed=args.seed, batch_size=args.batch_size, lr=args.lr, max_steps=args.steps,
        budget=args.budget, eval_every=args.eval_every, patience=args.patience,
        grounding=args.grounding, decoder_hidden=args.decoder_hidden, loss=args.loss,
        threads=args.threads, embed_noise=args.embed_noise, sentence_mix=args.sentence_mix,
        weight_decay=args.weight_decay, init_weight=args.init_weight,
        decay=args.decay, start_cell=args.start_cell, reject_weight=args.reject_weight,
    )
    from clare.distill.refine import RefineConfig

    refine = RefineConfig(rounds=args.refine_rounds) if args.refine_rounds > 0 else None
    return data, train, refine


def format_metrics(final: dict[str, dict[str, float]]) -> list[str]:
    rows = [f"{'split':<9} {'walks':>6} {'steps':>7} {'state acc':>10} {'task acc':>9} "
            f"{'start acc':>10} {'loss':>8}"]
    for name, m in final.items():
        rows.append(f"{name:<9} {m['walks']:>6} {m['steps']:>7} {m['state_acc']:>10.4%} "
                    f"{m['task_acc']:>9.4%} {m['start_acc']:>10.4%} {m['loss']:>8.5f}")
    return rows


def run(args: argparse.Namespace) -> int:
    from clare.distill.paraphrases import find_file
    from clare.distill.paraphrases import load as load_paraphrases
    from clare.dsl import load_task

    for f in args.tasks:
        if not Path(f).is_file():
            raise UsageError(f"no such task file: {f}")
    if args.budget is not None and args.budget <= 0:
        raise UsageError("--budget must be positive")
    if args.paraphrases is not None and not Path(args.paraphrases).is_dir():
        raise UsageError(f"--paraphrases {args.paraphrases}: not a directory")
    # the model directory is checked before the (long) training, not after it
    from clare.outputs import check_writable

    out_dir = Path(args.output)
    if out_dir.exists() and not out_dir.is_dir():
        raise UsageError(f"-o {out_dir} is a file, not a model directory")
    check_writable(out_dir / "model.safetensors", what="model")
    try:
        data, train, refine = _configs(args)
    except Exception as err:  # a DistillError from a config check is bad usage here
        raise UsageError(str(err)) from None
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
        rejects = [(r.text, () if r.task == engine.NONE else tuple(r.task.split("|")))
                   for r in records if r.split == "train"
                   and (r.task == engine.NONE or "|" in r.task)]
    else:
        for f, a in zip(args.tasks, automata, strict=True):
            path = None if args.no_paraphrases else find_file(f, args.paraphrases)
            sets.append(load_paraphrases(a, path))

    from clare.distill.runner import distill

    log = (lambda m: None) if args.quiet else (lambda m: print(m, file=sys.stderr))
    on_eval = None
    if not args.quiet and not sys.stderr.isatty():  # no progress bar: one line per evaluation
        def on_eval(e: dict) -> None:
            v = e["val"]
            print(f"step {e['step']} ({e['seconds']:.0f}s): train loss {e['train_loss']:.5f}, "
                  f"val loss {v['loss']:.5f}, state acc {v['state_acc']:.4%}, "
                  f"task acc {v['task_acc']:.4%}", file=sys.stderr, flush=True)
    result = distill(
        automata, args.output, encoder=args.encoder, data=data, train=train, paraphrases=sets,
        sources=[str(f) for f in args.tasks], restart=args.restart, refine=refine,
        progress=False if args.quiet else None, cache_dir=args.cache_dir, log=log,
        on_eval=on_eval, rejects=rejects,
    )
    m = result.metrics
    if args.json:
        print(json.dumps(m, indent=1, default=float))
    else:
        print(f"wrote {Path(args.output) / 'model.safetensors'} "
              f"({m['steps']} steps, {m['train_seconds']:.1f}s, best step {m['best_step']}, "
              f"stopped: {m['stopped']})")
        for line in format_metrics(m["final"]):
            print(line)
    return 0
