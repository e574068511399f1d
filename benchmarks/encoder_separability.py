"""What the sentence encoder alone can separate: a ceiling for the tracker's held-out figures.

    python benchmarks/encoder_separability.py TASK_FILES... [--encoder NAME] [--seeds 5]

Fits two classifiers on the *training* sentences of the task files' paraphrase sets, on the
embeddings alone (no GRU, no walks), and scores them on the *held-out* sentences:

- tasks: which task a held-out task paraphrase names (over the family);
- states: which sub-task a held-out sub-task sentence names (within its task).

The classifiers are the nearest class centroid (cosine) and a logistic regression (Adam, full
batch, 500 steps, several seeds). A held-out sentence that both misread lies on the wrong side of
the linear boundaries the training sentences support: the borderline cases of the tracker's
task-paraphrase and NL-initialisation figures (``distill_measure.py``, ``distill_nl_init.py``),
which a nonlinear read-out (the tracker's start step and decoder) may or may not get right, and
which move those figures from seed to seed. Compare encoders with ``--encoder``; the misses are
named.

``--engine N`` scores the sentence engine's data instead (``clare sentences``; issue 12): fit on N
training sentences per label, score on the engine's held-out split (by lexicon and template,
``--heldout-n`` per label) and on each ``--fresh FILE.jsonl`` (hand-written); ``--quiet`` prints
no misses.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np


def centroid_predict(x: np.ndarray, y: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Nearest class centroid by cosine (embeddings are unit vectors)."""
    classes = np.unique(y)
    c = np.stack([x[y == k].mean(0) for k in classes])
    c /= np.linalg.norm(c, axis=1, keepdims=True)
    return classes[(q @ c.T).argmax(1)]


def logreg_predict(x: np.ndarray, y: np.ndarray, q: np.ndarray, seed: int) -> np.ndarray:
    import torch
    import torch.nn.functional as F

    classes, yi = np.unique(y, return_inverse=True)
    torch.manual_seed(seed)
    lin = torch.nn.Linear(x.shape[1], len(classes))
    opt = torch.optim.Adam(lin.parameters(), lr=1e-2)
    xt, yt = torch.as_tensor(x), torch.as_tensor(yi)
    for _ in range(500):
        loss = F.cross_entropy(lin(xt), yt)
        opt.zero_grad()
        loss.backward()
        opt.step()
    with torch.no_grad():
        return classes[lin(torch.as_tensor(q)).argmax(1).numpy()]


def score(name: str, train: list[tuple[str, str]], held: list[tuple[str, str]], encode,
          seeds: int, quiet: bool = False) -> dict:  # noqa: ANN001
    """Fit on (label, sentence) ``train``, score on ``held``; print the misses."""
    x = encode([s for _, s in train])
    y = np.array([label for label, _ in train])
    q = encode([s for _, s in held])
    truth = np.array([label for label, _ in held])
    cen = centroid_predict(x, y, q)
    logs = [logreg_predict(x, y, q, s) for s in range(seeds)]
    for i, (label, sentence) in enumerate(held):
        wrong = int(cen[i] != label) + sum(int(p[i] != label) for p in logs)
        if wrong and not quiet:
            votes = [cen[i], *(p[i] for p in logs)]
            got = sorted({v for v in votes if v != label})
            print(f"  miss {name}: {sentence!r} ({label}) -> {', '.join(got)} "
                  f"(centroid {'wrong' if cen[i] != label else 'right'}, "
                  f"logistic wrong in {wrong - int(cen[i] != label)} of {seeds})")
    out = {"held_out": len(held), "centroid": int((cen == truth).sum()),
           "logistic": [int((p == truth).sum()) for p in logs]}
    print(f"{name}: centroid {out['centroid']}/{len(held)}, logistic "
          f"{'/'.join(str(v) for v in out['logistic'])} of {len(held)}")
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("tasks", nargs="+")
    p.add_argument("--encoder", default=None)
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--engine", type=int, default=0, metavar="N")
    p.add_argument("--heldout-n", type=int, default=100, metavar="N")
    p.add_argument("--fresh", action="append", default=[], metavar="FILE")
    p.add_argument("--quiet", action="store_true")
    args = p.parse_args(argv)

    from clare.distill.encoders import get_encoder
    from clare.distill.paraphrases import find_file, load
    from clare.dsl import load_task

    enc = get_encoder(args.encoder)

    def encode(texts: list[str]) -> np.ndarray:
        return np.asarray(enc.encode(texts), dtype=np.float32)

    print(f"encoder: {enc.id} ({enc.dim}-d)")
    if args.engine:
        return engine_scores(args, [load_task(f) for f in args.tasks], encode)
    sets = {Path(f).stem: load(load_task(f), find_file(f)) for f in args.tasks}
    score("tasks", [(stem, s) for stem, ps in sets.items() for s in ps.task_train],
          [(stem, s) for stem, ps in sets.items() for s in ps.task_heldout], encode, args.seeds)
    for stem, ps in sets.items():
        score(f"{stem} states",
              [(q, s) for q, sents in ps.states_train.items() for s in sents],
              [(q, s) for q, sents in ps.states_heldout.items() for s in sents],
              encode, args.seeds)
    return 0


def engine_scores(args: argparse.Namespace, automata: list, encode) -> int:  # noqa: ANN001
    from clare.distill import sentences as engine

    recs = engine.generate_family(automata, args.engine, args.heldout_n, rejects=False)
    sets = {"engine held-out": [r for r in recs if r.split == "heldout"]}
    for f in args.fresh:
        names = {a.name for a in automata}
        sets[f"fresh {Path(f).name}"] = [r for r in engine.load_jsonl(f) if r.task in names]
    train = [r for r in recs if r.split == "train"]
    for name, held in sets.items():
        print(f"== {name} (trained on {args.engine} engine sentences per label)")
        score("tasks", [(r.task, r.text) for r in train if r.state is None],
              [(r.task, r.text) for r in held if r.state is None], encode, args.seeds,
              args.quiet)
        for a in automata:  # states within a task, as the tracker reads them given the task
            score(f"{a.name} states", [(r.state, r.text) for r in train if r.task == a.name
                                       and r.state is not None],
                  [(r.state, r.text) for r in held if r.task == a.name and r.state is not None],
                  encode, args.seeds, args.quiet)
    return 0


if __name__ == "__main__":
    sys.exit(main())
