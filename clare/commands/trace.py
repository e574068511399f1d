"""``clare trace FILE [WORD ...] [--words FILE] [--json]``: the states a task's automaton visits.

A word is steps separated by ``;``; a step is the events true in it separated by ``,``, or ``-``
for a step in which no event holds (an empty step means the same); the empty string is the empty
word. A words file has one word per line. Output: per word, the state sequence, initial state
first; JSON: a list of state-name lists (one per word, in order).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from clare.automata.automaton import Automaton
from clare.automata.words import MAX_WORD_STEPS, parse_word
from clare.dsl.limits import add_limit_arguments, limits_from_args
from clare.errors import UsageError

HELP = "run words through a task's automaton and print the states"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", help="the task file (.clare)")
    parser.add_argument("words", nargs="*", metavar="WORD",
                        help='a word, e.g. "found_red;;found_switch,found_red" (";" between '
                        'steps, "," between events, "-" or nothing for no event)')
    parser.add_argument("--words", dest="words_file", metavar="FILE",
                        help="read words from FILE, one per line")
    parser.add_argument("--json", action="store_true", help="print a JSON list of state lists")
    parser.add_argument("--max-word-steps", type=int, default=MAX_WORD_STEPS, metavar="N",
                        help=f"longest word in steps (default {MAX_WORD_STEPS})")
    add_limit_arguments(parser)


def trace(a: Automaton, words: list[str], max_steps: int = MAX_WORD_STEPS) -> list[list[str]]:
    """The state-name sequence of each word (initial state first)."""
    return [a.names(a.run(parse_word(w, a.events, max_steps=max_steps))) for w in words]


def run(args: argparse.Namespace) -> int:
    from clare.dsl import load_task

    if args.max_word_steps < 1:
        raise UsageError("--max-word-steps must be at least 1")
    words = list(args.words)
    if args.words_file is not None:
        try:
            words += Path(args.words_file).read_text(encoding="utf-8").splitlines()
        except (OSError, UnicodeDecodeError) as err:
            raise UsageError(f"cannot read words file {args.words_file}: {err}") from None
    if not words:
        raise UsageError("no words given", hint='pass WORD arguments (e.g. "found_red;-") or '
                         "--words FILE; an empty word is \"\"")
    a = load_task(args.file, limits_from_args(args))
    sequences = trace(a, words, args.max_word_steps)
    if args.json:
        print(json.dumps(sequences))
    else:
        for word, states in zip(words, sequences, strict=True):
            print(f"{word if word else '(empty word)'}: {' -> '.join(states)}")
    return 0
