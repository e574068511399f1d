"""``clare paraphrase TASK.clare --n 20``: more task and state paraphrases through an LLM.

They go to the ``train`` lists of a paraphrase file in the distiller's format, by default
``TASK.paraphrases.toml`` beside the task file (or ``-o``), never into the task file and never into
``heldout`` lists: the paraphrases people wrote are what held-out sets are drawn from (see
:mod:`clare.dsl.llm.paraphrasing`). Re-running adds to the file, deduplicated. Exit 0 when every
list reached its count, 1 when the backend failed or the rounds ran out first (what was gathered is
still saved), 2 on bad usage.

The sentence engine, ``clare sentences`` (offline generator and the same LLM backends, JSONL with
labels, held out by lexicon and template), is the way to make training sentences in bulk; this
command stays for the hand-curated TOML paraphrase files.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

HELP = "add task and state paraphrases through an LLM"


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
    from clare.dsl import TaskError, check_file
    from clare.dsl.llm import paraphrasing as para
    from clare.dsl.llm import transcript as tr
    from clare.dsl.llm.cli_support import make_backend
    from clare.errors import UsageError
    from clare.outputs import check_writable

    if args.n < 0 or (args.state_n is not None and args.state_n < 0):
        raise UsageError("--n and --state-n cannot be negative")
    if args.max_rounds < 1:
        raise UsageError("--max-rounds must be at least 1")
    task_path = Path(args.task)
    result = check_file(task_path)
    if result.automaton is None:
        raise TaskError(result.diagnostics)
    text = task_path.read_text(encoding="utf-8")
    out = Path(args.output) if args.output else para.default_path(task_path)
    check_writable(out, what="paraphrase file")
    existing = para.Paraphrases.load(out) if out.exists() else None
    if existing is not None and not existing.written_by_clare and not args.force:
        raise UsageError(f"{out} was not written by clare paraphrase",
                         hint="pass --force to add to it (its comments are lost), or -o NEW")
    avoid: list[str] = []
    conventional = para.conventional_path(task_path)
    if conventional.is_file() and conventional.resolve() != out.resolve():
        other = para.Paraphrases.load(conventional)
        avoid = [*other.task_train, *other.task_heldout]
        for xs in (*other.states_train.values(), *other.states_heldout.values()):
            avoid += xs
    transcript_path = Path(args.transcript) if args.transcript else \
        out.with_name(out.name.removesuffix(".toml") + ".transcript.jsonl")
    # every output is checked before the model is asked (and paid for)
    check_writable(transcript_path, what="transcript")
    backend, secrets = make_backend(args)
    with tr.Transcript(transcript_path, secrets) as log:
        res = para.paraphrase(result.automaton, text, task_path.name, backend, n=args.n,
                              n_state=args.state_n, existing=existing, avoid=avoid,
                              max_rounds=args.max_rounds, transcript=log)
    model = backend.describe().get("model", "")
    res.paraphrases.save(out, [
        f"for {task_path.name} ({para.file_sha256(text)}).",
        "Generated sentences go to `train` lists only; `heldout` lists are written by people.",
        f"Last run: backend {backend.name}" + (f", model {model}" if model else "")
        + f"; transcript {transcript_path.name}.",
    ])
    p = res.paraphrases
    if args.json:
        print(json.dumps({"ok": res.complete, "output": str(out),
                          "transcript": str(transcript_path), "added_task": res.added_task,
                          "added_states": res.added_states, "total_task": len(p.task_train),
                          "total_states": {s: len(v) for s, v in p.states_train.items()},
                          "diagnostics": [d.to_json() for d in res.diagnostics]}, indent=2))
    else:
        per_state = ", ".join(f"{s} +{k}" for s, k in res.added_states.items())
        print(f"wrote {out}: task +{res.added_task} (now {len(p.task_train)}), {per_state}; "
              f"transcript {transcript_path}")
    for d in res.diagnostics:
        print(d.format(), file=sys.stderr)
    return 0 if res.complete else 1
