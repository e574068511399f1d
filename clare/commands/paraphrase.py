"""``clare paraphrase TASK.clare --n 20``: more task and state paraphrases through an LLM.

They go to the ``train`` lists of a paraphrase file in the distiller's format, by default
``TASK.paraphrases.toml`` beside the task file (or ``-o``), never into the task file and never into
``heldout`` lists: the paraphrases people wrote are what held-out sets are drawn from (see
:mod:`clare.dsl.llm.paraphrasing`). Re-running adds to the file, deduplicated. Exit 0 when every
list reached its count, 1 when the backend failed or the rounds ran out first (what was gathered is
still saved), 2 on bad usage.

**Deprecated**: this is ``clare sentences TASK.clare --toml --llm N [--state-n N]`` under its
old name (one way to make sentences, :mod:`clare.commands.sentences`); it stays as an alias
because the LLM front end's tests and docs/translate.md call it.
"""

from __future__ import annotations

import argparse
import sys

HELP = "deprecated alias of `clare sentences TASK --toml --llm N`"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from clare.dsl.llm.cli_support import add_backend_arguments

    parser.add_argument("task", metavar="TASK.clare", help="the task file")
    parser.add_argument("--n", type=int, default=20,
                        help="generated paraphrases of the task to have (default: 20)")
    parser.add_argument("--state-n", type=int, default=None, metavar="N",
                        help="generated paraphrases per state to have (default: --n)")
    from clare.commands.options import add_out

    add_out(parser, "PATH", "the paraphrase file (default: TASK.paraphrases.toml beside it)",
            dest="output")
    parser.add_argument("--force", action="store_true",
                        help="add to a paraphrase file that clare did not write (its comments "
                             "are lost)")
    parser.add_argument("--max-rounds", type=int, default=3, metavar="N",
                        help="most answers asked for (default: 3)")
    parser.add_argument("--transcript", metavar="PATH",
                        help="transcript (default: TASK.paraphrases.transcript.jsonl)")
    parser.add_argument("--json", action="store_true", help="print the outcome as JSON")
    add_backend_arguments(parser)


def run(args: argparse.Namespace) -> int:
    from clare.commands.sentences import run_toml

    print("clare paraphrase is deprecated: use clare sentences TASK.clare --toml --llm N "
          "(the same route)", file=sys.stderr)
    return run_toml(args, args.n)
