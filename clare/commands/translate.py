"""``clare translate "INSTRUCTION" --env ENV.toml -o TASK.clare``: an LLM writes the task file.

The repair loop of :mod:`clare.dsl.llm.repair`: the answer is extracted, parsed, compiled and
checked against the environment and the ``--expect`` checks; problems go back to the model, at most
``--max-attempts`` times. The task file is written only when every check passes; every exchange is
in the transcript beside it (``TASK.transcript.jsonl``). Exit 0 written, 1 attempts ran out or the
backend failed, 2 bad usage (including: no endpoint configured).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from clare.dsl.llm.backends import Backend
    from clare.dsl.llm.environment import Environment
    from clare.dsl.llm.repair import Translation

HELP = "write a task file from an instruction with an LLM"

#: Longest instruction accepted (characters).
MAX_INSTRUCTION_CHARS = 4000


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from clare.dsl.llm.cli_support import add_backend_arguments

    parser.add_argument("instruction", help="the task, in natural language")
    parser.add_argument("--env", required=True, metavar="ENV.toml",
                        help="the environment (objects, events, capabilities, constraints); "
                             "bundled ones are in examples/envs/")
    from clare.commands.options import add_out

    add_out(parser, "TASK.clare", "where to write the task file", required=True, dest="output")
    parser.add_argument("--max-attempts", type=int, default=3, metavar="N",
                        help="most answers asked for, repairs included (default: 3)")
    parser.add_argument("--expect", action="append", default=[], metavar="'WORD -> STATE'",
                        help="a word the automaton must take to STATE ([accept]/[reject] for "
                             "any accepting/non-accepting state); word syntax as clare trace: "
                             "steps by ';', events by ',', '-' empty (repeatable)")
    parser.add_argument("--paraphrases", type=int, default=0, metavar="N",
                        help="also ask for N task paraphrases and N per state (default: 0)")
    parser.add_argument("--example", action="append", default=None, metavar="FILE",
                        help="few-shot example task file (repeatable; default: up to two from "
                             "examples/tasks/ that share no event with the environment)")
    parser.add_argument("--no-examples", action="store_true", help="no few-shot examples")
    parser.add_argument("--strict", action="store_true",
                        help="warnings count as problems too (sent back, block writing)")
    parser.add_argument("--transcript", metavar="PATH",
                        help="transcript file (default: TASK.transcript.jsonl beside -o)")
    parser.add_argument("--force", action="store_true", help="overwrite an existing -o file")
    parser.add_argument("--json", action="store_true", help="print the outcome as JSON")
    add_backend_arguments(parser)


def _header(translation: Translation, backend: Backend, args: argparse.Namespace,
            env: Environment) -> str:
    """The comment the written task file starts with: who wrote it, checked against what."""
    last = translation.last
    assert last is not None
    model = last.model
    lines = [
        f"# Written by `clare translate` (backend {backend.name}"
        + (f", model {model}" if model else "")
        + f"; attempt {last.number} of at most {args.max_attempts}).",
        f"# Checked against environment {env.name} ({args.env})"
        + (" and the expectations:" if args.expect else "."),
    ]
    lines += [f"#   {x}" for x in args.expect]
    return "\n".join(lines) + "\n"


def run(args: argparse.Namespace) -> int:
    from clare.dsl.llm import transcript as tr
    from clare.dsl.llm.cli_support import make_backend
    from clare.dsl.llm.environment import load_environment
    from clare.dsl.llm.expectations import parse_expectations
    from clare.dsl.llm.prompt import load_examples
    from clare.dsl.llm.repair import translate
    from clare.dsl.llm.semantic import code_name
    from clare.errors import UsageError
    from clare.outputs import check_writable, write_text

    instruction = " ".join(args.instruction.split())
    if not instruction:
        raise UsageError("the instruction is empty")
    if len(instruction) > MAX_INSTRUCTION_CHARS:
        raise UsageError(f"the instruction has {len(instruction)} characters; at most "
                         f"{MAX_INSTRUCTION_CHARS}")
    if args.max_attempts < 1:
        raise UsageError("--max-attempts must be at least 1")
    if args.paraphrases < 0:
        raise UsageError("--paraphrases cannot be negative")
    output = Path(args.output)
    if output.exists() and not output.is_dir() and not args.force:
        raise UsageError(f"{output} exists", hint="pass --force to overwrite it")
    # every output is checked before the model is asked (and paid for)
    check_writable(output, what="task file")
    transcript_path = Path(args.transcript) if args.transcript else tr.default_path(output)
    check_writable(transcript_path, what="transcript")
    env = load_environment(args.env)
    expectations = parse_expectations(args.expect, env.event_names)
    examples = None
    if args.no_examples:
        examples = ()
    elif args.example:
        try:
            examples = load_examples(args.example)
        except OSError as err:
            raise UsageError(f"cannot read example {err.filename}: {err.strerror}") from None
    backend, secrets = make_backend(args)
    with tr.Transcript(transcript_path, secrets) as log:
        result = translate(
            instruction, env, backend, max_attempts=args.max_attempts, expectations=expectations,
            task_paraphrases=args.paraphrases, state_paraphrases=args.paraphrases,
            examples=examples, transcript=log, strict=args.strict,
            session={"output": str(output)})
        if result.ok:
            assert result.text is not None
            write_text(output, _header(result, backend, args, env) + result.text.rstrip()
                       + "\n", what="task file")
    last = result.last
    if args.json:
        print(json.dumps({
            "ok": result.ok, "output": str(output) if result.ok else None,
            "transcript": str(transcript_path), "attempts": len(result.attempts),
            "diagnostics": [d.to_json() | {"name": code_name(d.code)}
                            for d in result.diagnostics]}, indent=2))
    for d in result.diagnostics:
        if d.severity == "error" or (d.severity == "warning" and not args.json):
            print(d.format(), file=sys.stderr)
    if result.ok:
        if not args.json:
            a = result.automaton
            n = a.num_states if a is not None else 0
            print(f"wrote {output}: {n} states, accepted at attempt {last.number} of "
                  f"{args.max_attempts}; transcript {transcript_path}")
        return 0
    print(f"clare translate: no task file written: {len(result.attempts)} attempt(s) failed "
          f"the checks; the last diagnostics are above and every answer is in "
          f"{transcript_path}", file=sys.stderr)
    return 1
