"""``clare sentences TASK_FILES... -o OUT.jsonl``: the sentence-label data engine (thesis 3.2).

Per label (each task, each of its sub-tasks) it writes ``--n`` training and ``--heldout-n``
held-out sentences from the seeded offline generator (:mod:`clare.distill.sentences`; held out
by lexicon and template, never by sentence), and with ``--llm N`` up to N more per label through
an LLM backend (``--backend openai|replay``; :mod:`clare.distill.sentences_llm`), which go to
training. One JSON object a line: ``text``, ``task``, ``state`` (null for the task), ``split``,
``generator``, ``seed``, ``template``. ``clare distill --sentences-from OUT.jsonl`` trains on it.
Exit 0 when every label got its sentences, 1 when some came up short (what was made is written).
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
    parser.add_argument("-o", "--output", required=True, metavar="OUT.jsonl")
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
    parser.add_argument("--explore", type=int, default=0, metavar="N",
                        help="exploration labels instead of task files (thesis 3.2): N training "
                        "pairs, --heldout-n held-out pairs, --llm N more via the LLM "
                        "(clare.explore)")
    add_backend_arguments(parser)


def run(args: argparse.Namespace) -> int:
    from clare.distill import sentences as engine
    from clare.dsl import load_task

    if args.explore:
        from clare.explore.sentences_cli import run as run_explore

        return run_explore(args)
    if not args.tasks:
        raise UsageError("give task files, or --explore N for exploration labels")
    for f in args.tasks:
        if not Path(f).is_file():
            raise UsageError(f"no such task file: {f}")
    if min(args.n, args.heldout_n, args.llm) < 0:
        raise UsageError("--n, --heldout-n and --llm cannot be negative")
    if not 0.0 < args.heldout_fraction < 1.0:
        raise UsageError("--heldout-fraction must be in (0, 1)")
    automata = [load_task(f) for f in args.tasks]
    records = engine.generate_family(automata, args.n, args.heldout_n, seed=args.seed,
                                     heldout=args.heldout_fraction,
                                     progress=sys.stderr.isatty())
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
