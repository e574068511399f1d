"""NL initialisation, sentence by sentence: where does h0 = E(w) start the tracker? (thesis 4.5)

    python benchmarks/distill_nl_init.py MODEL_DIR TASK_FILES... [--sentences FILE] [--json OUT]

For every held-out sub-task sentence w of the task files' paraphrase sets (or, with
``--sentences``, of a TOML file of ``[<task stem>.<state>] sentences = [...]``), the tracker is
reset with the task's own sentence and ``init_text=w``, and the state decoded after the start step
is compared with the sentence's state. It prints every miss and the score, and with
``--task-texts heldout`` repeats this under each held-out *task* paraphrase too (the figure then
counts (task sentence, sub-task sentence) pairs). ``benchmarks/distill_measure.py`` reports the
same start-step accuracy averaged over walks; this script names the sentences.
"""

from __future__ import annotations

import argparse
import json
import sys
import tomllib
from pathlib import Path
from typing import Any


def sentence_sets(heldout: dict[str, Any],
                  sentences: str | None) -> dict[str, dict[str, list[str]]]:
    """{task stem: {state: [sentences]}}: the paraphrase sets' held-out lists (``heldout``:
    {stem: ParaphraseSet}), or the file ``sentences``."""
    if sentences is None:
        return {stem: {s: list(v) for s, v in ps.states_heldout.items()}
                for stem, ps in heldout.items()}
    data = tomllib.loads(Path(sentences).read_text())
    return {stem: {s: list(v["sentences"]) for s, v in states.items()}
            for stem, states in data.items()}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("model")
    p.add_argument("tasks", nargs="+")
    p.add_argument("--sentences", default=None, metavar="FILE")
    p.add_argument("--task-texts", choices=("own", "heldout"), default="own")
    p.add_argument("--json", default=None)
    args = p.parse_args(argv)

    import torch

    from clare.distill.paraphrases import find_file, load
    from clare.distill.tracker import Tracker
    from clare.dsl import load_task

    torch.set_num_threads(1)
    tracker = Tracker.load(args.model)
    automata = {Path(f).stem: load_task(f) for f in args.tasks}
    psets = {stem: load(a, find_file(f))
             for (stem, a), f in zip(automata.items(), args.tasks, strict=True)}
    sets = sentence_sets(psets, args.sentences)
    rows = []
    for stem, a in automata.items():
        texts = [a.task]
        if args.task_texts == "heldout":
            texts += list(psets[stem].task_heldout)
        for state, sents in sets.get(stem, {}).items():
            for w in sents:
                st, _, _ = tracker.reset(texts, init_text=[w] * len(texts))
                got = [tracker.states[int(i)] for i in st]
                rows.append({"task": a.name, "state": state, "sentence": w,
                             "right": sum(g == state for g in got), "of": len(got),
                             "got": sorted({g for g in got if g != state})})
    right = sum(r["right"] for r in rows)
    total = sum(r["of"] for r in rows)
    for r in rows:
        if r["right"] < r["of"]:
            print(f"miss {r['task']}/{r['state']}: {r['sentence']!r} -> {', '.join(r['got'])} "
                  f"({r['of'] - r['right']} of {r['of']} task sentences)")
    n_sent = len(rows)
    n_ok = sum(r["right"] == r["of"] for r in rows)
    print(f"NL initialisation: {right}/{total} = {right / max(total, 1):.2%} "
          f"({n_ok} of {n_sent} sentences right under every task sentence)")
    if args.json:
        Path(args.json).write_text(json.dumps({"right": right, "total": total, "rows": rows},
                                              indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
