"""``clare sentences --explore N -o OUT.jsonl``: exploration labels in the sentence engine.

N training and ``--heldout-n`` held-out (test) pairs from the offline generator
(:mod:`clare.explore.describe`, held out by template and lexicon), with ``--val-n M`` also M
validation pairs (split ``val``) from a validation cut of the training lists (the training
pairs then use the rest of those lists only), and with ``--llm K`` K more
training pairs through the LLM route (:mod:`clare.explore.prompt`; ``--backend openai|replay``),
whose label images go to ``OUT.images/``. Exit 0, or 1 when fewer pairs than asked were made
(what was made is written), 2 on bad usage.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from clare.errors import UsageError


def run(args: argparse.Namespace) -> int:
    from clare.explore import describe

    if args.tasks:
        raise UsageError("--explore makes exploration labels; give no task files with it")
    if min(args.explore, args.heldout_n, args.llm) < 0:
        raise UsageError("--explore, --heldout-n and --llm cannot be negative")
    if not 0.0 < args.heldout_fraction < 1.0:
        raise UsageError("--heldout-fraction must be in (0, 1)")
    out = Path(args.output)
    if not out.parent.is_dir():
        raise UsageError(f"no such directory: {out.parent}")
    val_n = getattr(args, "val_n", 0)
    if val_n < 0:
        raise UsageError("--val-n cannot be negative")
    records = describe.generate_dataset(args.explore, args.heldout_n, args.seed,
                                        args.heldout_fraction, n_val=val_n)
    short = {}
    for split, want in (("train", args.explore), ("val", val_n), ("heldout", args.heldout_n)):
        got = sum(r.split == split for r in records)
        if got < want:
            short[split] = want - got
    llm = None
    if args.llm:
        from clare.dsl.llm import transcript as tr
        from clare.dsl.llm.cli_support import make_backend
        from clare.explore import prompt
        from clare.explore.labels import sample_labels
        from clare.explore.render import render_label

        labels = sample_labels(args.llm, seed=10_000 + args.seed)
        images = out.with_name(out.name.removesuffix(".jsonl") + ".images")
        for i, lab in enumerate(labels):
            render_label(lab, images / f"{i:05d}.png")
        path = Path(args.transcript) if args.transcript else \
            out.with_name(out.name.removesuffix(".jsonl") + ".transcript.jsonl")
        backend, secrets = make_backend(args)
        with tr.Transcript(path, secrets) as log:
            llm = prompt.generate(labels, backend, seed=args.seed, transcript=log)
        records += llm.sentences
        if len(llm.sentences) < args.llm:
            short["llm"] = args.llm - len(llm.sentences)
    n = describe.write_jsonl(records, out)
    summary = {"ok": not short, "output": str(out), "sentences": n,
               "train": sum(r.split == "train" for r in records),
               "val": sum(r.split == "val" for r in records),
               "heldout": sum(r.split == "heldout" for r in records),
               "llm": 0 if llm is None else len(llm.sentences),
               "llm_dropped": None if llm is None else llm.dropped, "short": short}
    if args.json:
        print(json.dumps(summary, indent=1))
    else:
        print(f"wrote {out}: {n} exploration pairs ({summary['train']} train, "
              f"{summary['val']} validation, {summary['heldout']} held out, "
              f"{summary['llm']} via the LLM)")
        for k, v in short.items():
            print(f"short: {k}: {v} fewer than asked", file=sys.stderr)
    return 0 if not short else 1
