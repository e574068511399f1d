"""Thesis figure 4.10: the tracker's hidden state decoded into the ROI grid by the frozen D_phi.

    nice -n 10 .venv/bin/python benchmarks/distill_fig4_10.py RUN_DIR --aux-decoder DPHI \
        [--events 3] [--out docs/img/distill_fig4_10]

RUN_DIR holds trackers of the exploration-flavoured family (``examples/explore/tasks``), one per
sub-directory (``benchmarks/distill_ablation.py --save RUN_DIR``: ``none``, ``grounding``,
``grounding+aux``). For every task it starts the tracker from each *held-out* ``search``
sentence of the task's paraphrase file (h0 = E(sentence), the task context from a held-out task
sentence; no snapping), feeds ``--events`` null events (no event fires, so the automaton stays in
``search``), and decodes h with D_phi. Scored against the task's true label
(``examples/explore/make_tasks.py``) with D_phi's own metrics (:mod:`clare.decoder.metrics`:
centroid error of the top-m cells, top-m IoU, colour / count / confidence accuracy), beside
D_phi's reading of the sentence embedding itself (what the tracker starts from), D_phi's
training-mean / majority baseline, and the tracker's own state and task accuracy after the
events, per task and pooled over all (``all``). Writes
``OUT.png`` (per task: the true ROI, D_phi(E(sentence)), D_phi(h) after the events for each
tracker, each averaged over the task's held-out sentences) and ``OUT.json``.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
EXPLORE = ROOT / "examples/explore"


def labels() -> dict:
    """task name -> its label, from examples/explore/make_tasks.py (the one place they live)."""
    spec = importlib.util.spec_from_file_location("make_tasks", EXPLORE / "make_tasks.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)  # type: ignore[union-attr]
    return {k: lab for k, (_text, lab) in mod.LABELS.items()}


def probe(tracker, pathway, sentences: list[str], tasks: list[str], steps: int) -> dict:  # noqa: ANN001
    """D_phi's heads on h after ``steps`` null events, and the tracker's own decoding."""
    ctx = tracker.context(tasks)
    h = tracker.start(ctx, sentences)
    null = torch.zeros(len(sentences), len(tracker.events))
    for _ in range(steps):
        h = tracker.advance(h, null, ctx)
    out = tracker.outputs(h)
    with torch.no_grad():
        heads = pathway.split(pathway(h))
    return {"roi": torch.sigmoid(heads["roi"]).numpy(),
            **{k: heads[k].argmax(-1).numpy() for k in ("confidence", "colour", "count")},
            "state": out.state.numpy(), "task": out.task.numpy()}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("run", help="a directory of tracker directories")
    p.add_argument("--aux-decoder", metavar="DPHI", required=True)
    p.add_argument("--events", type=int, default=3, help="null events before decoding")
    p.add_argument("--out", default=str(ROOT / "docs/img/distill_fig4_10"))
    args = p.parse_args(argv)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from clare.decoder import pathway as pathway_mod
    from clare.decoder.data import Targets, targets
    from clare.decoder.metrics import score
    from clare.distill.paraphrases import find_file, load
    from clare.distill.tracker import Tracker
    from clare.dsl import load_task

    truth = labels()
    order = {"none": 0, "grounding": 1, "grounding+aux": 2}  # the ablation's, then by name
    dirs = sorted((d for d in Path(args.run).iterdir() if (d / "model.json").is_file()),
                  key=lambda d: (order.get(d.name, 3), d.name))
    if not dirs:
        p.error(f"{args.run}: no tracker directories (model.json) in it")
    trackers = {d.name: Tracker.load(d) for d in dirs}
    first = next(iter(trackers.values()))
    enc = first.encoder
    pathway = pathway_mod.load(args.aux_decoder, enc.id, enc.dim)
    names = list(first.tasks)
    rows: dict[str, dict] = {}
    grids: dict[str, dict[str, np.ndarray]] = {}
    pooled: dict[str, list] = {}  # decoded from -> [(roi, conf, colour, count, targets), ...]
    for name in names:
        task_file = EXPLORE / "tasks" / f"{name}.clare"
        sets = load(load_task(task_file), find_file(task_file))
        sents = list(sets.states_heldout["search"])
        task_sents = [sets.task_heldout[k % len(sets.task_heldout)] for k in range(len(sents))]
        t = targets([truth[name]] * len(sents))
        with torch.no_grad():
            g = pathway.split(pathway(torch.as_tensor(np.asarray(enc.encode(sents),
                                                                 dtype=np.float32))))
        g_roi = torch.sigmoid(g["roi"]).numpy()
        ref = score(g_roi, g["confidence"].argmax(-1).numpy(), g["colour"].argmax(-1).numpy(),
                    g["count"].argmax(-1).numpy(), t)
        rows[name] = {"n": len(sents), "D_phi(E(sentence))": ref.to_dict()}
        pooled.setdefault("D_phi(E(sentence))", []).append(
            (g_roi, *(g[k].argmax(-1).numpy() for k in ("confidence", "colour", "count")), t,
             None))
        grids[name] = {"truth": truth[name].grid.astype(float),
                       "D_phi(E(sentence))": g_roi.mean(0).reshape(10, 10)}
        search = list(first.family["states"]).index("search")
        for variant, tr in trackers.items():
            r = probe(tr, pathway, sents, task_sents, args.events)
            s = score(r["roi"], r["confidence"], r["colour"], r["count"], t)
            rows[name][variant] = {**s.to_dict(),
                                   "state_acc": float((r["state"] == search).mean()),
                                   "task_acc": float((r["task"] == names.index(name)).mean())}
            grids[name][variant] = r["roi"].mean(0).reshape(10, 10)
            pooled.setdefault(variant, []).append(
                (r["roi"], r["confidence"], r["colour"], r["count"], t,
                 (r["state"] == search, r["task"] == names.index(name))))
    from clare.decoder import io as decoder_io
    from clare.decoder.metrics import Baseline

    base = Baseline.from_dict(decoder_io.load(args.aux_decoder)[1]["baseline"])
    rows["all"] = {"n": sum(rows[n]["n"] for n in names),
                   "baseline": base.scores(targets([truth[n] for n in names
                                                    for _ in range(rows[n]["n"])])).to_dict()}
    for col, parts in pooled.items():
        cat = [np.concatenate([p[i] for p in parts]) for i in range(4)]
        truth_all = Targets(*(np.concatenate([getattr(p[4], f) for p in parts])
                              for f in ("roi", "confidence", "colour", "count")))
        rows["all"][col] = score(*cat[:1], cat[1], cat[2], cat[3], truth_all).to_dict()
        if parts[0][5] is not None:
            rows["all"][col]["state_acc"] = float(np.concatenate([p[5][0] for p in parts]).mean())
            rows["all"][col]["task_acc"] = float(np.concatenate([p[5][1] for p in parts]).mean())

    cols = ["truth", "D_phi(E(sentence))", *trackers]
    fig, axes = plt.subplots(len(names), len(cols), figsize=(2.3 * len(cols), 2.3 * len(names)),
                             squeeze=False)
    for i, name in enumerate(names):
        for j, col in enumerate(cols):
            ax = axes[i][j]
            ax.imshow(grids[name][col], cmap="viridis", vmin=0, vmax=1)
            ax.set_xticks([])
            ax.set_yticks([])
            if i == 0:
                ax.set_title(col if col in ("truth", "D_phi(E(sentence))")
                             else f"D_phi(h), {col}", fontsize=8)
            if j == 0:
                ax.set_ylabel(name, fontsize=8)
    fig.suptitle(f"D_phi on the tracker's hidden state after {args.events} null events "
                 f"(held-out sentences, mean grid)", fontsize=9)
    fig.tight_layout()
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out.with_suffix(".png"), dpi=110)
    meta = {"command": " ".join(["benchmarks/distill_fig4_10.py", *(argv or sys.argv[1:])]),
            "events": args.events, "decoder": pathway.describe(), "encoder": enc.id,
            "tasks": rows}
    out.with_suffix(".json").write_text(json.dumps(meta, indent=1, default=float))

    keys = ("centroid_median", "iou_mean", "colour_acc", "count_acc", "confidence_acc")
    print(f"{'task':<11} {'decoded from':<22} " + " ".join(f"{k:>15}" for k in keys)
          + f" {'state acc':>10} {'task acc':>9}")
    for name, r in rows.items():  # the four tasks, then "all": every sentence pooled
        for col in ("baseline", "D_phi(E(sentence))", *trackers):
            if col not in r:
                continue
            v = r[col]
            print(f"{name:<11} {col:<22} " + " ".join(f"{v[k]:>15.3f}" for k in keys)
                  + (f" {v['state_acc']:>10.2%} {v['task_acc']:>9.2%}" if "state_acc" in v
                     else ""))
    print(f"wrote {out.with_suffix('.png')} and {out.with_suffix('.json')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
