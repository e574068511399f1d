"""``clare verify MODEL_DIR [--depth D] [--epsilon E] [--delta P] [--extract]
[--init-sentences FILE] [--json]``.

Checks a distilled model (``clare distill``'s output) against every automaton of its family:
exhaustive to depth D, statistical (epsilon, delta), long runs, and L* extraction with
``--extract``. Writes ``MODEL_DIR/certificate.json`` (or ``--certificate PATH``), prints a
summary (or the certificate with ``--json``). Exit 0 when every check passes, 1 when any
counterexample is found, 2 on bad usage.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from clare.errors import UsageError

HELP = "check a distilled model against its automata"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("model_dir", metavar="MODEL_DIR", help="a distilled model directory")
    parser.add_argument("--depth", type=int, default=6,
                        help="exhaustive check to this depth (default 6; 0 skips)")
    parser.add_argument("--epsilon", type=float, default=1e-3,
                        help="statistical check: disagreement probability bound (default 1e-3;"
                        " 0 skips)")
    parser.add_argument("--delta", type=float, default=1e-3,
                        help="statistical check: 1 - confidence (default 1e-3)")
    parser.add_argument("--max-length", type=int, default=16,
                        help="statistical check: longest word drawn (default 16, the length "
                        "of distillation's walks; --robustness-steps covers long runs)")
    parser.add_argument("--robustness-steps", type=int, default=10_000,
                        help="length of the long runs (default 10000; 0 skips)")
    parser.add_argument("--extract", action="store_true",
                        help="also extract a Moore machine with L* (written to "
                        "MODEL_DIR/extracted/NAME.json, drawable with `clare show`)")
    parser.add_argument("--init-sentences", metavar="FILE",
                        help="sentences per state for NL initialisation (JSON object or "
                        "'state: sentence' lines)")
    parser.add_argument("--task", action="append", metavar="NAME",
                        help="check only this automaton of the family (repeatable)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random walks")
    parser.add_argument("--threads", type=int, default=1,
                        help="torch threads (default 1: with one core busy, a pool of two made "
                        "the exhaustive check up to 20x slower; docs/verify.md)")
    parser.add_argument("--certificate", metavar="PATH",
                        help="where to write the certificate (default MODEL_DIR/certificate.json)")
    parser.add_argument("--json", action="store_true", help="print the certificate as JSON")


def _config(args: argparse.Namespace):
    from clare.verify.suite import SuiteConfig

    if args.depth < 0 or args.epsilon < 0 or args.robustness_steps < 0 or args.max_length < 1:
        raise UsageError("--depth, --epsilon and --robustness-steps must be >= 0, "
                         "--max-length >= 1")
    if args.epsilon and not (0 < args.epsilon < 1 and 0 < args.delta < 1):
        raise UsageError("--epsilon and --delta must lie in (0, 1)")
    return SuiteConfig(
        depth=args.depth or None, epsilon=args.epsilon or None, delta=args.delta,
        max_length=args.max_length, extract=args.extract,
        robustness_steps=args.robustness_steps or None, seed=args.seed,
    )


def run(args: argparse.Namespace) -> int:
    model_dir = Path(args.model_dir)
    if not model_dir.is_dir():
        raise UsageError(f"{model_dir}: no such model directory",
                         hint="create one with `clare distill TASK_FILES... -o MODEL_DIR`")
    config = _config(args)
    if (model_dir / "manifest.json").is_file():  # an exported bundle (clare export)
        from clare.verify.bundle import run_command

        return run_command(args, config)
    sentences = None
    if args.init_sentences:
        from clare.verify.robustness import load_sentences

        try:
            sentences = load_sentences(args.init_sentences)
        except UnicodeDecodeError:
            raise UsageError(f"{args.init_sentences}: not a UTF-8 text file",
                             hint="give a JSON object or 'state: sentence' lines") from None
    if args.threads < 1:
        raise UsageError("--threads must be >= 1")
    from clare.distill.tracker import Tracker
    from clare.outputs import check_writable, write_text
    from clare.threads import torch_threads
    from clare.verify import certificate
    from clare.verify.verify_model import verify_tracker

    out = Path(args.certificate) if args.certificate else model_dir / "certificate.json"
    check_writable(out, what="certificate")  # before the work, not after it
    tracker = Tracker.load(model_dir)
    with torch_threads(args.threads):
        cert, extractions = verify_tracker(tracker, model_dir, config, sentences, args.task)
    write_text(out, json.dumps(cert, indent=2) + "\n", what="certificate")  # atomic
    if extractions:
        from clare.automata.io_json import dump

        folder = model_dir / "extracted"
        folder.mkdir(exist_ok=True)
        for name, x in extractions.items():
            dump(x.automaton, folder / f"{name}.json")
    if args.json:
        sys.stdout.write(json.dumps(cert, indent=2) + "\n")
    else:
        print(certificate.summary(cert))
        print(f"certificate: {out}")
    return 0 if cert["passed"] else 1
