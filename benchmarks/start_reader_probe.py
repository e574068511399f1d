"""Would a reader that picks the words read sub-task and task sentences better? (issue 12)

    OMP_NUM_THREADS=2 python benchmarks/start_reader_probe.py TASK_FILES... \
        [--engine 400] [--heldout-n 100] [--fresh FILE.jsonl] [--seeds 2] [--lexicon tight,wide]

The tracker reads one MiniLM vector per sentence, and on the engine's held-out split it does
about as well as a linear read-out of that vector (``encoder_separability.py``). This probe
keeps each sentence as a *set* of unit vectors instead: every word, every clause and the whole
sentence, each encoded alone by the default encoder, with a flag for its kind (the units of
:func:`clare.distill.encoders.words` / ``clauses``). An attention pool (a score ``tanh(W v) . q``,
a softmax over the units) feeds a small MLP to the labels: the tasks of the family, and per
task its sub-tasks. Cross-entropy, Adam 1e-3, weight decay 1e-4, batch 128, 60 epochs, no
early stopping (there is no validation cut). Beside it, per seed, the logistic read-out of the
sentence's own vector (``encoder_separability.logreg_predict``).

Fitted on the engine's training sentences (``--engine`` per label), scored on its held-out
split (by lexicon and template) and on each ``--fresh`` file (hand-written). A probe of the
architecture, not a tracker: it has no hidden state to step.

``--lexicon A,B`` first says how the encoder itself places the held-out entries of two of the
engine's lexicons (e.g. ``tight,wide``): each entry alone and in two templates, against the
mean of each list's training entries (nearest mean by dot product of unit vectors).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch
from torch import nn

sys.path.insert(0, str(Path(__file__).resolve().parent))

from encoder_separability import logreg_predict  # noqa: E402

from clare.distill import sentences as engine  # noqa: E402
from clare.distill.encoders import clauses, get_encoder, words  # noqa: E402
from clare.dsl import load_task  # noqa: E402

KINDS = {"words": words, "clauses": clauses, "sentence": lambda t: [t]}


class Units:
    """Each distinct unit encoded once; sentences as padded unit sets with kind flags."""

    def __init__(self, encoder) -> None:  # noqa: ANN001
        self.enc = encoder
        self.cache: dict[str, np.ndarray] = {}

    def vectors(self, units: list[str]) -> np.ndarray:
        todo = [u for u in dict.fromkeys(units) if u not in self.cache]
        if todo:
            for u, v in zip(todo, np.asarray(self.enc.encode(todo), np.float32), strict=True):
                self.cache[u] = v
        return np.stack([self.cache[u] for u in units])

    def sets(self, texts: list[str]) -> tuple[torch.Tensor, torch.Tensor]:
        per = [[(u, k) for k, split in enumerate(KINDS.values()) for u in split(t)]
               for t in texts]
        self.vectors([u for us in per for u, _ in us])
        width, d = max(len(us) for us in per), self.enc.dim
        x = np.zeros((len(texts), width, d + len(KINDS)), np.float32)
        m = np.zeros((len(texts), width), bool)
        for i, us in enumerate(per):
            for j, (u, k) in enumerate(us):
                x[i, j, :d], x[i, j, d + k], m[i, j] = self.cache[u], 1.0, True
        return torch.as_tensor(x), torch.as_tensor(m)


class Reader(nn.Module):
    """Attention over a sentence's units, then an MLP to the classes."""

    def __init__(self, dim: int, classes: int, hidden: int = 64) -> None:
        super().__init__()
        self.score = nn.Sequential(nn.Linear(dim, hidden), nn.Tanh(), nn.Linear(hidden, 1))
        self.out = nn.Sequential(nn.Linear(dim, hidden), nn.ReLU(), nn.Dropout(0.3),
                                 nn.Linear(hidden, classes))

    def forward(self, x: torch.Tensor, m: torch.Tensor) -> torch.Tensor:
        s = self.score(x).squeeze(-1).masked_fill(~m, -1e9)
        return self.out((torch.softmax(s, -1).unsqueeze(-1) * x).sum(1))


def fit(x: torch.Tensor, m: torch.Tensor, y: np.ndarray, seed: int,
        epochs: int = 60) -> tuple[Reader, np.ndarray]:
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    classes, yi = np.unique(y, return_inverse=True)
    yt = torch.as_tensor(yi)
    model = Reader(x.shape[-1], len(classes))
    opt = torch.optim.Adam(model.parameters(), 1e-3, weight_decay=1e-4)
    for _ in range(epochs):
        model.train()
        order = rng.permutation(len(yt))
        for s in range(0, len(order), 128):
            i = torch.as_tensor(order[s:s + 128])
            opt.zero_grad()
            nn.functional.cross_entropy(model(x[i], m[i]), yt[i]).backward()
            opt.step()
    return model.eval(), classes


def score(name: str, units: Units, train: list[tuple[str, str]],
          tests: dict[str, list[tuple[str, str]]], seeds: int) -> None:
    x, m = units.sets([t for _, t in train])
    y = np.array([label for label, _ in train])
    own = units.vectors([t for _, t in train])
    for seed in range(seeds):
        model, classes = fit(x, m, y, seed)
        for test_name, test in tests.items():
            if not test:
                continue
            truth = np.array([label for label, _ in test])
            with torch.no_grad():
                got = classes[model(*units.sets([t for _, t in test])).argmax(-1).numpy()]
            lin = logreg_predict(own, y, units.vectors([t for _, t in test]), seed)
            per = ", ".join(f"{c} {np.mean(got[truth == c] == c):.0%}/"
                            f"{np.mean(lin[truth == c] == c):.0%}" for c in np.unique(truth))
            print(f"{name}, seed {seed}, {test_name}: reader {np.mean(got == truth):.1%}, "
                  f"logistic {np.mean(lin == truth):.1%} (per label reader/logistic: {per})")


def lexicon_means(units: Units, a: str, b: str) -> None:
    cut = engine.make_split(0)
    for template in ("{}", "a {} formation", "Defend the flag in a {} formation."):
        def enc(entries, template=template):  # noqa: ANN001, ANN202
            return units.vectors([template.format(e) for e in entries])

        means = {c: enc(cut.train[c]).mean(0) for c in (a, b)}
        right, rows = 0, []
        for c in (a, b):
            other = b if c == a else a
            for e, v in zip(cut.heldout[c], enc(cut.heldout[c]), strict=True):
                ok = v @ means[c] > v @ means[other]
                right += ok
                rows.append(f"{e} ({c}) {'ok' if ok else 'nearer ' + other}")
        print(f"lexicon {a}/{b}, template {template!r}: {right}/{len(rows)} held-out entries "
              f"nearer their own list's mean: " + "; ".join(rows))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("tasks", nargs="+")
    ap.add_argument("--engine", type=int, default=400, metavar="N")
    ap.add_argument("--heldout-n", type=int, default=100, metavar="N")
    ap.add_argument("--fresh", action="append", default=[], metavar="FILE")
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--lexicon", default=None, metavar="A,B")
    args = ap.parse_args()
    automata = [load_task(f) for f in args.tasks]
    units = Units(get_encoder(None))
    if args.lexicon:
        lexicon_means(units, *args.lexicon.split(","))
    if args.seeds < 1:  # --seeds 0: the lexicon check alone
        return 0
    recs = engine.generate_family(automata, args.engine, args.heldout_n, rejects=False)
    train = [r for r in recs if r.split == "train"]
    tests = {"engine held-out": [r for r in recs if r.split == "heldout"]}
    names = {a.name for a in automata}
    for f in args.fresh:
        tests[f"fresh {Path(f).name}"] = [r for r in engine.load_jsonl(f) if r.task in names]

    def whole(rs):  # noqa: ANN001, ANN202
        return [(r.task, r.text) for r in rs if r.state is None]

    score("tasks", units, whole(train), {k: whole(v) for k, v in tests.items()}, args.seeds)
    for a in automata:
        def states(rs, a=a):  # noqa: ANN001, ANN202
            return [(r.state, r.text) for r in rs if r.task == a.name and r.state is not None]

        score(f"{a.name} states", units, states(train),
              {k: states(v) for k, v in tests.items()}, args.seeds)
    return 0


if __name__ == "__main__":
    sys.exit(main())
