"""``clare sentences TASK_FILES... -o OUT.jsonl``: the sentence-label data engine (thesis 3.2).

Per label (each task, each of its sub-tasks) it writes ``--n`` training and ``--heldout-n``
held-out sentences from the seeded offline generator (:mod:`clare.distill.sentences`; held out
by lexicon and template, never by sentence), and with ``--llm N`` up to N more per label through
an LLM backend (``--backend openai|replay``; :mod:`clare.distill.sentences_llm`), which go to
training. One JSON object a line: ``text``, ``task``, ``state`` (null for the task), ``split``,
``generator``, ``seed``, ``template``. ``clare distill --sentences-from OUT.jsonl`` trains on it.
Exit 0 when every label got its sentences, 1 when some came up short (what was made is written).

``--toml`` (one task file) is the route that ``clare paraphrase`` was: ``--llm N`` sentences of
the task (``--state-n`` per state) through the backend into the ``train`` lists of the task's
TOML paraphrase file (``-o``, default ``TASK.paraphrases.toml`` beside it), never into a
``heldout`` list; re-running adds to the file, deduplicated (:mod:`clare.dsl.llm.paraphrasing`).
One command makes sentences; ``clare paraphrase`` remains as a deprecated alias of this route
(the tests and docs/translate.md of the LLM front end call it).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from clare.errors import UsageError

HELP = "generate training and held-out sentences per sub-task (offline or via an LLM)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from clare.dsl.llm.cli_support import add_backend_arguments

    parser.add_argument("tasks", nargs="*", metavar="TASK_FILE", help="task files (.clare)")
    from clare.commands.options import add_out

    add_out(parser, "OUT.jsonl", "the JSONL to write (required), or with --toml the paraphrase "
            "file (default TASK.paraphrases.toml)", dest="output")
    parser.add_argument("--n", type=int, default=1000,
                        help="offline training sentences per label (default 1000)")
    parser.add_argument("--heldout-n", type=int, default=100, metavar="N",
                        help="offline held-out sentences per label (default 100)")
    parser.add_argument("--heldout-fraction", type=float, default=0.3, metavar="F",
                        help="share of every lexicon and template list held out (default 0.3)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument("--llm", type=int, default=0, metavar="N",
                        help="also ask the backend for N training sentences per label "
                        "(default 0: offline only)")
    parser.add_argument("--per-request", type=int, default=10, metavar="K",
                        help="sentences asked for per LLM request (default 10)")
    parser.add_argument("--max-requests", type=int, default=4, metavar="N",
                        help="most LLM requests per label (default 4)")
    parser.add_argument("--transcript", metavar="PATH",
                        help="LLM transcript (default OUT.transcript.jsonl)")
    parser.add_argument("--json", action="store_true", help="print a summary as JSON")
    parser.add_argument("--toml", action="store_true",
                        help="one task file: add --llm N LLM sentences to its TOML paraphrase "
                        "file's train lists (what clare paraphrase did)")
    parser.add_argument("--state-n", type=int, default=None, metavar="N",
                        help="with --toml: sentences per state to have (default: --llm)")
    parser.add_argument("--max-rounds", type=int, default=3, metavar="N",
                        help="with --toml: most answers asked for (default 3)")
    parser.add_argument("--force", action="store_true",
                        help="with --toml: add to a paraphrase file clare did not write")
    parser.add_argument("--explore", type=int, default=0, metavar="N",
                        help="exploration labels instead of task files (thesis 3.2): N training "
                        "pairs, --heldout-n held-out pairs, --llm N more via the LLM "
                        "(clare.explore)")
    parser.add_argument("--val-n", type=int, default=0, metavar="M",
                        help="with --explore: M validation pairs (split 'val') from a cut of the "
                        "training lists, held out from training by template and lexicon (to "
                        "choose settings on; default 0)")
    add_backend_arguments(parser)


def run_toml(args: argparse.Namespace, n: int) -> int:
    """The TOML route (module docstring): ``n`` task sentences, ``args.state_n`` per state."""
    from clare.dsl import TaskError, check_file
    from clare.dsl.llm import paraphrasing as para
    from clare.dsl.llm import transcript as tr
    from clare.dsl.llm.cli_support import make_backend
    from clare.outputs import check_writable

    if n < 0 or (args.state_n is not None and args.state_n < 0):
        raise UsageError("the sentence counts cannot be negative")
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
        res = para.paraphrase(result.automaton, text, task_path.name, backend, n=n,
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


def run(args: argparse.Namespace) -> int:
    from clare.distill import sentences as engine
    from clare.dsl import load_task

    if args.explore:
        if not args.output:
            raise UsageError("-o OUT.jsonl is required")
        from clare.explore.sentences_cli import run as run_explore

        return run_explore(args)
    if not args.tasks:
        raise UsageError("give task files, or --explore N for exploration labels")
    if args.toml:
        if len(args.tasks) != 1:
            raise UsageError("--toml takes one task file", hint="run it once per task file")
        if args.llm < 1:
            raise UsageError("--toml needs --llm N (N >= 1): the sentences to have")
        args.task = args.tasks[0]
        return run_toml(args, args.llm)
    if not args.output:
        raise UsageError("-o OUT.jsonl is required", hint="or --toml for a paraphrase file")
    for f in args.tasks:
        if not Path(f).is_file():
            raise UsageError(f"no such task file: {f}")
    if min(args.n, args.heldout_n, args.llm) < 0:
        raise UsageError("--n, --heldout-n and --llm cannot be negative")
    if not 0.0 < args.heldout_fraction < 1.0:
        raise UsageError("--heldout-fraction must be in (0, 1)")
    from clare import progress as clare_progress

    automata = [load_task(f) for f in args.tasks]
    records = engine.generate_family(automata, args.n, args.heldout_n, seed=args.seed,
                                     heldout=args.heldout_fraction,
                                     progress=clare_progress.enabled())
    short: dict[str, int] = {}
    for lab in engine.labels(automata):
        got = [r for r in records if r.task == lab.task and r.state == lab.state]
        for split, want in (("train", args.n), ("heldout", args.heldout_n)):
            k = sum(r.split == split for r in got)
            if k < want:
                short[f"{lab.key} ({split})"] = want - k
    llm = None
    if args.llm:
        from clare.distill import sentences_llm
        from clare.dsl.llm import transcript as tr
        from clare.dsl.llm.cli_support import make_backend

        out = Path(args.output)
        path = Path(args.transcript) if args.transcript else \
            out.with_name(out.name.removesuffix(".jsonl") + ".transcript.jsonl")
        backend, secrets = make_backend(args)
        with tr.Transcript(path, secrets) as log:
            llm = sentences_llm.generate(
                engine.labels(automata), backend, args.llm, seed=args.seed,
                per_request=args.per_request, max_requests=args.max_requests,
                cut=engine.make_split(args.seed, args.heldout_fraction), transcript=log)
        records += llm.sentences
        short.update({f"{k} (llm)": v for k, v in llm.short.items()})
    n = engine.dump_jsonl(records, args.output)
    summary = {"ok": not short, "output": args.output, "sentences": n,
               "train": sum(r.split == "train" for r in records),
               "heldout": sum(r.split == "heldout" for r in records),
               "llm": 0 if llm is None else len(llm.sentences),
               "llm_dropped": None if llm is None else llm.dropped, "short": short}
    if args.json:
        print(json.dumps(summary, indent=1))
    else:
        print(f"wrote {args.output}: {n} sentences ({summary['train']} train, "
              f"{summary['heldout']} held out, {summary['llm']} via the LLM)")
        for k, v in short.items():
            print(f"short: {k}: {v} fewer than asked", file=sys.stderr)
    return 0 if not short else 1
