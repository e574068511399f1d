"""The ``clare`` command: a thin dispatcher over one module per sub-command in ``clare.commands``.

Each command module defines ``HELP`` (one line), ``add_arguments(parser)`` and ``run(args) -> int``.
Modules are imported only when their command runs, so ``clare check`` never imports torch.

Exit codes: 0 success; 1 the input failed a check (errors in a task file, automata that differ, a
counterexample found); 2 bad usage (unknown option, missing file).
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import sys
from collections.abc import Sequence

from clare.errors import ClareError

#: command name -> module under clare.commands (one job each).
COMMANDS: dict[str, str] = {
    "check": "check",
    "compile": "compile",
    "trace": "trace",
    "equiv": "equiv",
    "show": "show",
    "translate": "translate",
    "paraphrase": "paraphrase",
    "sentences": "sentences",
    "distill": "distill",
    "rollout": "rollout",
    "verify": "verify",
    "pipeline": "pipeline",
    "simulate": "simulate",
    "train-policy": "train_policy",
    "examples": "examples",
    "export": "export",
    "sweep": "sweep",
    "decoder": "decoder",
}

#: one-line help, kept here so ``clare --help`` imports no command module.
SUMMARIES: dict[str, str] = {
    "check": "check a task file and report diagnostics",
    "compile": "compile a task file to the automaton IR (JSON)",
    "trace": "run words through a task's automaton and print the states",
    "equiv": "compare two automata; print a shortest distinguishing word",
    "show": "draw an automaton (SVG, PNG or DOT)",
    "translate": "write a task file from an instruction with an LLM",
    "paraphrase": "deprecated alias of `clare sentences TASK --toml --llm N`",
    "sentences": "generate training and held-out sentences per sub-task (offline or via an LLM)",
    "distill": "train a sentence-conditioned GRU that tracks a family of automata",
    "rollout": "print a distilled model's decoded outputs step by step",
    "verify": "check a distilled model against its automata",
    "pipeline": "check, compile, distil and verify, and write a report",
    "simulate": "run a multi-robot scenario with automata in the loop",
    "train-policy": "train the learned sub-task policy with MAPPO (TorchRL)",
    "examples": "copy the bundled example tasks, environments and transcripts into a directory",
    "export": "export a distilled model as an ONNX bundle that runs without torch",
    "sweep": "run a grid of distill / verify / train-policy jobs on Ray (resumable)",
    "decoder": "train, evaluate and query the semantic decoder D_phi (sentence -> ROI label)",
}


class _Parser(argparse.ArgumentParser):
    """argparse that exits 2 with a one-line message on bad usage (its default, made explicit)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.print_usage(sys.stderr)
        print(f"{self.prog}: error: {message}", file=sys.stderr)
        raise SystemExit(2)


def _available() -> dict[str, str]:
    found = {}
    for name, module in COMMANDS.items():
        if importlib.util.find_spec(f"clare.commands.{module}") is not None:
            found[name] = module
    return found


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The argument parser; with ``only``, just that sub-command's module is imported."""
    from clare import __version__

    parser = _Parser(prog="clare", description="Language-driven task automata for robot teams.")
    parser.add_argument("--version", action="version", version=f"clare {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, module in _available().items():
        p = sub.add_parser(name, help=SUMMARIES.get(name, ""), description=SUMMARIES.get(name))
        if only == name:
            mod = importlib.import_module(f"clare.commands.{module}")
            mod.add_arguments(p)
            if not any(a.dest == "quiet" for a in p._actions):  # -q: every command's bars off
                p.add_argument("-q", "--quiet", action="store_true",
                               help="no progress bars (clare.progress)")
            p.set_defaults(_run=mod.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``clare`` console script."""
    argv = list(sys.argv[1:] if argv is None else argv)
    command = next((a for a in argv if not a.startswith("-")), None)
    parser = build_parser(command if command in COMMANDS else None)
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help(sys.stderr)
        return 2
    from clare import progress

    progress.set_quiet(getattr(args, "quiet", False))
    try:
        return int(args._run(args))
    except ClareError as err:
        print(f"clare {args.command}: error: {err.message}", file=sys.stderr)
        if err.hint:
            print(f"  hint: {err.hint}", file=sys.stderr)
        return err.exit_code
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0


if __name__ == "__main__":
    raise SystemExit(main())
