"""Command-line options shared by several commands, defined once: ``-o/--out``, the training
options (``clare distill``, ``clare pipeline``) and the verification options (``clare verify``,
``clare pipeline``), with the range checks that turn them into the typed configs.

Defaults come from the config dataclasses (:class:`~clare.distill.train.TrainConfig`,
:class:`~clare.distill.walks.WalkConfig`, :class:`~clare.distill.dataset.DataConfig`,
:class:`~clare.distill.refine.RefineConfig`, :mod:`clare.verify.settings`); the one default that
is the commands' own is :data:`BUDGET` (the library's ``TrainConfig.budget`` is None: no limit).
"""

from __future__ import annotations

import argparse
from typing import Any

from clare.errors import ClareError, UsageError

#: the commands' training wall-clock budget in seconds (``clare distill`` and ``clare pipeline``;
#: the figures of docs/benchmarks.md were measured with it)
BUDGET = 600.0


def add_out(parser: argparse.ArgumentParser, metavar: str, help: str,
            required: bool = False, dest: str = "out") -> None:
    """``-o/--out PATH``, the output option of every command. ``--output``, the old spelling of
    all but ``clare pipeline``, still parses (scripts and docs use it) but is left out of
    ``--help``."""
    action = parser.add_argument("-o", "--out", "--output", dest=dest, metavar=metavar,
                                 required=required, help=help)
    action.option_strings = ["-o", "--out"]  # shown; "--output" stays registered with the parser


def add_address(parser) -> None:
    """``--address ADDR``: the running Ray cluster to join (``clare sweep``, ``clare
    train-policy --workers``); ``parser`` may be a mutually exclusive group."""
    parser.add_argument("--address", metavar="ADDR",
                        help="join a running Ray cluster (auto, HOST:PORT, ray://HOST:PORT)")


def add_training(parser: argparse.ArgumentParser, lengths: bool = True) -> None:
    """The training options (defaults from the config dataclasses). ``lengths``: also the walk
    length options (``clare pipeline`` leaves them out: its ``--max-length`` would be ambiguous
    beside verification's)."""
    from clare.distill.train import TrainConfig

    t = TrainConfig()
    parser.add_argument("--encoder", default=None, metavar="NAME",
                        help="sentence encoder: all-MiniLM-L6-v2 (default), a local model "
                        "directory, a model id in the local HF cache, or hash-<dim> (tests); "
                        "NAME@D projects it to D dimensions, a smaller tracker "
                        "(e.g. all-MiniLM-L6-v2@128)")
    parser.add_argument("--budget", type=float, default=BUDGET, metavar="SECONDS",
                        help=f"wall-clock training budget (default {BUDGET:g})")
    parser.add_argument("--seed", type=int, default=t.seed,
                        help=f"seed of every random draw (default {t.seed})")
    steps = parser.add_argument("--max-steps", "--steps", dest="max_steps", type=int,
                                default=t.max_steps, metavar="N",
                                help=f"most training steps (default {t.max_steps})")
    steps.option_strings = ["--max-steps"]  # "--steps", clare distill's old spelling, still parses
    parser.add_argument("--batch-size", type=int, default=t.batch_size, metavar="B",
                        help=f"walks per batch (default {t.batch_size})")
    parser.add_argument("--lr", type=float, default=t.lr, help=f"Adam's step (default {t.lr:g})")
    parser.add_argument("--grounding", type=float, default=t.grounding, metavar="P",
                        help=f"latent grounding probability per step (default {t.grounding})")
    parser.add_argument("--weight-decay", type=float, default=t.weight_decay, metavar="W",
                        help="decoupled weight decay of the read-out (decoder and start cell; "
                        f"AdamW; 0 gives plain Adam) (default {t.weight_decay})")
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
                        f"ambiguous sentences (with --sentences; default {t.reject_weight})")
    parser.add_argument("--decoder-hidden", type=int, default=t.decoder_hidden, metavar="N",
                        help=f"width of the decoder's hidden layer (default {t.decoder_hidden})")
    parser.add_argument("--eval-every", type=int, default=t.eval_every, metavar="N",
                        help=f"steps between validations (default {t.eval_every})")
    parser.add_argument("--patience", type=int, default=t.patience, metavar="N",
                        help=f"validations without improvement before stopping (default "
                        f"{t.patience})")
    _add_walks(parser, lengths)
    parser.add_argument("--threads", type=int, default=t.threads, metavar="N",
                        help=f"torch threads (default {t.threads}: fastest on a shared 2-core "
                        "machine)")


def _add_walks(parser: argparse.ArgumentParser, lengths: bool) -> None:
    """The training data's and refinement's options (part of :func:`add_training`)."""
    from clare.distill.dataset import DataConfig
    from clare.distill.refine import RefineConfig
    from clare.distill.walks import WalkConfig

    w, d, r = WalkConfig(), DataConfig(), RefineConfig()
    parser.add_argument("--walks", type=int, default=w.walks, metavar="N",
                        help=f"training walks per automaton (default {w.walks})")
    if lengths:
        parser.add_argument("--min-length", type=int, default=w.min_length, metavar="N",
                            help=f"shortest training walk (default {w.min_length})")
        parser.add_argument("--max-length", type=int, default=w.max_length, metavar="N",
                            help=f"longest training walk (default {w.max_length})")
    parser.add_argument("--random-start", type=float, default=w.random_start, metavar="P",
                        help="fraction of walks starting from an NL-initialised random state "
                        f"(default {w.random_start}; 0 when --grounding is 0)")
    parser.add_argument("--val-walks", type=int, default=d.val_walks, metavar="N",
                        help=f"held-out walks per automaton (default {d.val_walks})")
    from clare.distill.hold import RECIPE

    parser.add_argument("--dwell-walks", type=int, default=RECIPE["hold"].walks, metavar="N",
                        help="dwell walks per automaton (held events, never grounded; "
                        f"docs/distill.md; default {RECIPE['hold'].walks}, 0: off)")
    parser.add_argument("--engine-sentences", type=int, default=RECIPE["engine_sentences"],
                        metavar="N", help="sentence-engine training sentences added per task and "
                        f"sub-task (default {RECIPE['engine_sentences']}, 0: off)")
    parser.add_argument("--refusals", action=argparse.BooleanOptionalAction,
                        default=RECIPE["engine_refusals"],
                        help="with engine sentences, also train the engine's off-topic and "
                        "two-task sentences to be refused (docs/distill.md; default: on)")
    parser.add_argument("--refine-rounds", type=int, default=r.rounds, metavar="N",
                        help="counterexample-guided refinement rounds after the first fit "
                        f"(default {r.rounds}; 0 turns it off; docs/distill.md)")


def training_configs(args: argparse.Namespace) -> tuple[Any, Any, Any]:
    """``(DataConfig, TrainConfig, RefineConfig | None)`` from :func:`add_training`'s options,
    range-checked (a bad value is a :class:`UsageError`). With ``--grounding 0`` no walk starts
    from an NL-initialised state (such walks need a grounded h0)."""
    from dataclasses import replace

    from clare.distill.dataset import DataConfig
    from clare.distill.hold import RECIPE
    from clare.distill.refine import RefineConfig
    from clare.distill.train import TrainConfig
    from clare.distill.walks import WalkConfig

    if args.budget is not None and args.budget <= 0:
        raise UsageError("--budget must be > 0")
    if args.threads < 1 or args.walks < 1 or args.max_steps < 1:
        raise UsageError("--threads, --walks and --max-steps must be >= 1")
    if args.refine_rounds < 0:
        raise UsageError("--refine-rounds must be >= 0")
    if args.dwell_walks < 0 or args.engine_sentences < 0:
        raise UsageError("--dwell-walks and --engine-sentences cannot be negative")
    if not 0 <= args.random_start <= 1:
        raise UsageError("--random-start must lie in [0, 1]")
    w = WalkConfig()
    try:
        walks = WalkConfig(walks=args.walks,
                           min_length=getattr(args, "min_length", w.min_length),
                           max_length=getattr(args, "max_length", w.max_length),
                           random_start=args.random_start if args.grounding > 0 else 0.0)
        # issue 12's recipe (clare.distill.hold.RECIPE): dwell walks and engine sentences
        data = DataConfig(walks=walks, val_walks=args.val_walks,
                          hold=replace(RECIPE["hold"], walks=args.dwell_walks),
                          engine_sentences=args.engine_sentences,
                          engine_refusals=getattr(args, "refusals",
                                                  RECIPE["engine_refusals"]))
        train = TrainConfig(
            seed=args.seed, batch_size=args.batch_size, lr=args.lr, max_steps=args.max_steps,
            budget=args.budget, eval_every=args.eval_every, patience=args.patience,
            grounding=args.grounding, decoder_hidden=args.decoder_hidden, threads=args.threads,
            weight_decay=args.weight_decay, init_weight=args.init_weight,
            start_cell=args.start_cell, reject_weight=args.reject_weight,
        )
        from clare.distill.stepping import STEP_MODE

        stepping = getattr(args, "stepping", None) or STEP_MODE
        refine = RefineConfig(rounds=args.refine_rounds, snap_steps=stepping == "snap") \
            if args.refine_rounds > 0 else None
    except ClareError as err:  # a config's own range check is bad usage here
        raise UsageError(str(err.message)) from None
    return data, train, refine


def add_verification(parser: argparse.ArgumentParser, lengths: bool = True) -> None:
    """The verification options (defaults: :mod:`clare.verify.settings`). ``lengths``: also the
    statistical words' ``--mean-length``/``--max-length``."""
    from clare.verify.settings import DEFAULTS as D

    parser.add_argument("--depth", type=int, default=D.depth,
                        help=f"exhaustive check to this depth (default {D.depth}; 0 skips)")
    parser.add_argument("--epsilon", type=float, default=D.epsilon,
                        help="statistical check: disagreement probability bound (default "
                        f"{D.epsilon:g}; 0 skips)")
    parser.add_argument("--delta", type=float, default=D.delta,
                        help=f"statistical check: 1 - confidence (default {D.delta:g})")
    if lengths:
        parser.add_argument("--mean-length", type=float, default=D.mean_length,
                            help="statistical check: mean of the geometric word lengths "
                            f"(default {D.mean_length:g}, well past distillation's walks)")
        parser.add_argument("--max-length", type=int, default=D.max_length,
                            help="statistical check: longest word drawn (default "
                            f"{D.max_length})")
    parser.add_argument("--robustness-steps", type=int, default=D.robustness_steps,
                        help=f"length of the long runs (default {D.robustness_steps}; 0 skips)")
    parser.add_argument("--extract", action="store_true",
                        help="also extract a Moore machine with L* (written to "
                        "extracted/NAME.json, drawable with `clare show`)")


def add_starts(parser: argparse.ArgumentParser) -> None:
    """``--starts snap|raw``: how a sentence start of a distilled tracker is checked (default:
    :data:`clare.distill.starts.START_MODE`, the way ``Tracker.reset`` runs one)."""
    from clare.distill.starts import START_MODE, START_MODES

    parser.add_argument("--starts", choices=START_MODES, default=START_MODE,
                        help="sentence starts as Tracker.reset runs them: 'snap' decodes the "
                        "sentence and goes on from that state's canonical start, 'raw' from the "
                        f"sentence's own hidden state (default {START_MODE}; docs/verify.md)")


def add_stepping(parser: argparse.ArgumentParser) -> None:
    """``--stepping snap|raw``: how a distilled tracker steps, run and checked (default:
    :data:`clare.distill.stepping.STEP_MODE`, the way ``Tracker.step`` runs)."""
    from clare.distill.stepping import STEP_MODE, STEP_MODES

    parser.add_argument("--stepping", choices=STEP_MODES, default=STEP_MODE,
                        help="'snap': after every step the tracker goes on from the canonical "
                        "hidden state of the state it decodes to, a finite machine that the "
                        "closure check proves for words of every length; 'raw': the network's "
                        f"own hidden state (default {STEP_MODE}; docs/verify.md)")


def suite_config(args: argparse.Namespace) -> Any:
    """The :class:`~clare.verify.settings.SuiteConfig` of :func:`add_verification`'s options
    (0 skips a method), range-checked; ``args.seed`` seeds the checks' random words."""
    from clare.verify.settings import DEFAULTS as D
    from clare.verify.settings import SuiteConfig

    # the statistical lengths are options only where add_verification(lengths=True) gave them
    # (never beside add_training's walk --max-length)
    given = hasattr(args, "mean_length")
    mean_length = args.mean_length if given else D.mean_length
    max_length = args.max_length if given else D.max_length
    if args.depth < 0 or args.epsilon < 0 or args.robustness_steps < 0 or max_length < 1:
        raise UsageError("--depth, --epsilon and --robustness-steps must be >= 0, "
                         "--max-length >= 1")
    if args.epsilon and not (0 < args.epsilon < 1 and 0 < args.delta < 1):
        raise UsageError("--epsilon and --delta must lie in (0, 1)")
    if mean_length < 1:
        raise UsageError("--mean-length must be >= 1")
    return SuiteConfig(
        depth=args.depth or None, epsilon=args.epsilon or None, delta=args.delta,
        mean_length=mean_length, max_length=max_length, extract=args.extract,
        robustness_steps=args.robustness_steps or None, seed=args.seed,
    )
