"""``clare show FILE [-o out.svg|out.png|out.dot|out.hoa] [--minimize [--observe ...]]``.

Draws a task file or an IR JSON file with Graphviz (:mod:`clare.automata.dot`): states labelled
with their descriptions, accepting states double-circled, guards as edge labels. Without ``-o``
the DOT source goes to stdout; ``.svg`` and ``.png`` run a ``dot`` (a system Graphviz, else the
``graphviz-pure`` dependency); ``.hoa`` writes the HOA v1 export (:mod:`clare.automata.hoa`)
instead of a drawing.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from clare.errors import UsageError

HELP = "draw an automaton (SVG, PNG or DOT)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", help="a task file (.clare) or IR JSON file")
    from clare.commands.options import add_out

    add_out(parser, "OUT", "write here; the suffix picks the format (.svg, .png, .dot, .hoa)",
            dest="output")
    parser.add_argument("--minimize", action="store_true", help="draw the minimised automaton")
    parser.add_argument("--observe", choices=("labels", "acceptance"), default="labels",
                        help="what minimisation observes (default: labels)")


def run(args: argparse.Namespace) -> int:
    from clare.automata import dot, hoa
    from clare.commands.equiv import load_automaton

    a = load_automaton(args.file)
    if args.minimize:
        from clare.automata.minimize import minimize

        a = minimize(a, args.observe)
    if not args.output:
        sys.stdout.write(dot.to_dot(a))
        return 0
    out = Path(args.output)
    try:
        if out.suffix.lower() == ".hoa":
            from clare.outputs import write_text

            write_text(out, hoa.to_hoa(a), what="drawing")
        else:
            dot.render(a, out)
    except OSError as err:
        raise UsageError(f"{out}: cannot write: {err}") from None
    print(f"wrote {out}", file=sys.stderr)
    return 0
