"""``clare compile FILE [--minimize] [--observe labels|acceptance] [-o OUT]``: the IR as JSON.

The output is ``clare.automata.io_json.to_dict`` of the (optionally minimised) automaton plus
``"hash"``, its content hash under the chosen observation. Errors in the file are printed as
diagnostics on stderr and exit 1; warnings are printed on stderr and do not stop compilation.
"""

from __future__ import annotations

import argparse
import json
import sys

from clare.dsl.limits import add_limit_arguments, limits_from_args

HELP = "compile a task file to the automaton IR (JSON)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", help="the task file (.clare)")
    parser.add_argument("--minimize", action="store_true",
                        help="minimise (Hopcroft) under the observation before writing")
    parser.add_argument("--observe", choices=("labels", "acceptance"), default="labels",
                        help="what minimisation and the hash observe: state labels "
                        "(description and acceptance; default) or acceptance only")
    from clare.commands.options import add_out

    add_out(parser, "OUT", "write the JSON here, not stdout", dest="output")
    add_limit_arguments(parser)


def compile_dict(a, minimize: bool = False, observe: str = "labels") -> dict:  # noqa: ANN001
    """The JSON document ``clare compile`` writes for an automaton."""
    from clare.automata.canonical import content_hash
    from clare.automata.io_json import to_dict
    from clare.automata.minimize import minimize as minimise

    if minimize:
        a = minimise(a, observe=observe)
    doc = dict(to_dict(a))
    doc["hash"] = content_hash(a, observe=observe)
    return doc


def run(args: argparse.Namespace) -> int:
    from clare.dsl import check_file
    from clare.outputs import check_writable, write_text

    if args.output:
        check_writable(args.output, what="IR file")
    result = check_file(args.file, limits_from_args(args))
    for d in result.diagnostics:
        if d.severity != "info":
            print(d.format(), file=sys.stderr)
    if result.automaton is None:
        n = len(result.errors)
        print(f"{args.file}: not compiled ({n} error{'' if n == 1 else 's'})", file=sys.stderr)
        return 1
    text = json.dumps(compile_dict(result.automaton, args.minimize, args.observe), indent=2)
    if args.output:
        write_text(args.output, text + "\n", what="IR file")
    else:
        print(text)
    return 0
