"""``clare verify MODEL_DIR [--depth D] [--epsilon E] [--delta P] [--extract]
[--init-sentences FILE] [--json]``, or ``clare verify --model package.module:factory --task FILE``.

Checks a distilled model (``clare distill``'s output) against every automaton of its family:
exhaustive to depth D, statistical (epsilon, delta), long runs, and L* extraction with
``--extract`` (the default suite of :mod:`clare.verify.settings`). Writes
``MODEL_DIR/certificate.json`` (or ``--certificate PATH``), prints a summary (or the certificate
with ``--json``). With ``--model``, ``factory()`` (imported from the current directory or the
Python path) returns any model ``clare.verify.check`` accepts, and ``--task`` names the task
files (``.clare``, or IR ``.json``) to check it against; the certificate is written only with
``--certificate``. With ``--init-sentences FILE`` every sentence is a start of every check.
Exit 0 when every check passes, 1 when any counterexample is found, 2 on bad usage.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from clare.errors import UsageError

HELP = "check a distilled model against its automata"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from clare.commands import options

    parser.add_argument("model_dir", metavar="MODEL_DIR", nargs="?",
                        help="a distilled model directory (or --model)")
    parser.add_argument("--model", metavar="MODULE:FACTORY",
                        help="check your own model: FACTORY() from MODULE returns it "
                        "(e.g. mypkg.rnn:load); needs --task FILE")
    options.add_verification(parser)
    options.add_starts(parser)
    options.add_stepping(parser)
    parser.add_argument("--init-sentences", metavar="FILE",
                        help="sentences per state for NL initialisation (JSON object or "
                        "'state: sentence' lines)")
    parser.add_argument("--task", action="append", metavar="NAME",
                        help="check only this automaton of the family (repeatable); with "
                        "--model: a task file to check the model against (repeatable)")
    from clare.verify.settings import SEED

    parser.add_argument("--seed", type=int, default=SEED,
                        help=f"seed of the random walks (default {SEED})")
    parser.add_argument("--threads", type=int, default=1,
                        help="torch threads (default 1: with one core busy, a pool of two made "
                        "the exhaustive check up to 20x slower; docs/verify.md)")
    parser.add_argument("--certificate", metavar="PATH",
                        help="where to write the certificate (default MODEL_DIR/certificate.json)")
    parser.add_argument("--json", action="store_true", help="print the certificate as JSON")


def _config(args: argparse.Namespace):  # noqa: ANN202
    from clare.commands import options

    return options.suite_config(args)


def init_sentences(args: argparse.Namespace) -> dict[str, list[str]] | None:
    """``--init-sentences FILE`` read (state -> sentences), or None."""
    if not args.init_sentences:
        return None
    from clare.verify.robustness import load_sentences

    try:
        return load_sentences(args.init_sentences)
    except UnicodeDecodeError:
        raise UsageError(f"{args.init_sentences}: not a UTF-8 text file",
                         hint="give a JSON object or 'state: sentence' lines") from None


def load_factory(spec: str):
    """``package.module:factory`` -> the factory's return value (the current directory is
    searched first, as ``python -m`` would)."""
    import importlib
    import os

    module, sep, name = spec.partition(":")
    if not sep or not module or not name.isidentifier():
        raise UsageError(f"--model {spec!r}: expected package.module:factory")
    if os.getcwd() not in sys.path:
        sys.path.insert(0, os.getcwd())
    try:
        mod = importlib.import_module(module)
    except ImportError as err:
        raise UsageError(f"--model {spec!r}: cannot import {module!r} ({err})",
                         hint="run from the directory that holds the package, or install it"
                         ) from None
    factory = getattr(mod, name, None)
    if not callable(factory):
        raise UsageError(f"--model {spec!r}: {module!r} has no callable {name!r}")
    return factory()


def run_model(args: argparse.Namespace, config, sentences) -> int:
    """``clare verify --model MODULE:FACTORY --task FILE...``."""
    from clare.threads import torch_threads
    from clare.verify import certificate
    from clare.verify.api import check, load_automaton

    if args.model_dir:
        raise UsageError("give MODEL_DIR or --model, not both")
    if not args.task:
        raise UsageError("--model needs --task FILE (the task file to check the model against)")
    automata = [load_automaton(path) for path in args.task]
    from clare import progress

    with torch_threads(args.threads):
        model = load_factory(args.model)
        reports = []
        with progress.bar(len(automata), "verify", unit="automaton") as bar:
            for a in automata:
                reports.append(check(model, a, sentences=sentences, **config.to_dict()))
                bar.update(1)
    cert = certificate.bundle([r.certificate(model=f"factory:{args.model}") for r in reports])
    if args.certificate:
        certificate.write(cert, Path(args.certificate))
    if args.json:
        sys.stdout.write(json.dumps(cert, indent=2) + "\n")
    else:
        print(certificate.summary(cert))
        if args.certificate:
            print(f"certificate: {args.certificate}")
    return 0 if cert["passed"] else 1


def run(args: argparse.Namespace) -> int:
    if args.threads < 1:
        raise UsageError("--threads must be >= 1")
    if args.model:
        return run_model(args, _config(args), init_sentences(args))
    if not args.model_dir:
        raise UsageError("give a MODEL_DIR, or --model MODULE:FACTORY --task FILE")
    model_dir = Path(args.model_dir)
    if not model_dir.is_dir():
        raise UsageError(f"{model_dir}: no such model directory",
                         hint="create one with `clare distill TASK_FILES... -o MODEL_DIR`")
    config = _config(args)
    if (model_dir / "manifest.json").is_file():  # an exported bundle (clare export)
        from clare.verify.bundle import run_command

        return run_command(args, config, init_sentences(args))
    sentences = init_sentences(args)
    from clare.distill.tracker import Tracker
    from clare.outputs import check_writable
    from clare.threads import torch_threads
    from clare.verify import certificate
    from clare.verify.verify_model import verify_tracker

    out = Path(args.certificate) if args.certificate else model_dir / "certificate.json"
    check_writable(out, what="certificate")  # before the work, not after it
    tracker = Tracker.load(model_dir)
    with torch_threads(args.threads):
        cert, extractions = verify_tracker(tracker, model_dir, config, sentences, args.task,
                                           starts=args.starts, stepping=args.stepping)
    certificate.write(cert, out)  # atomic
    if extractions:
        from clare.automata.io_json import dump

        folder = model_dir / "extracted"
        folder.mkdir(exist_ok=True)
        for name, x in extractions.items():
            dump(x.automaton, folder / f"{name}.json")
    if args.json:
        sys.stdout.write(json.dumps(cert.to_dict(), indent=2) + "\n")
    else:
        print(certificate.summary(cert))
        print(f"certificate: {out}")
    return 0 if cert.passed else 1
