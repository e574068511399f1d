"""Thesis figure 4.11: validation curves with and without latent grounding and the D_phi pathway.

    nice -n 10 .venv/bin/python benchmarks/distill_ablation.py --aux-decoder DPHI \
        [--steps 400] [--eval-every 20] [--encoder NAME] [--save DIR] \
        [--out docs/img/distill_ablation] [TASK_FILES...]

Trains a family (default: the exploration-flavoured one of ``examples/explore/tasks``, whose four
``search`` states differ only in the label their sentence names) three times from the same seed
and data, side by side:

- (i)   ``none``: no grounding (p = 0) and no NL-initialised walks, no auxiliary decoder;
- (ii)  ``grounding``: p = 0.25 and a quarter of the walks started from E(sub-task sentence);
- (iii) ``grounding+aux``: (ii) plus the frozen semantic decoder D_phi (``--aux-decoder``, a
  ``clare decoder train`` model on the tracker's encoder) as the auxiliary pathway, lambda = 1
  (:mod:`clare.decoder.pathway`).

All three train as the thesis does (shared start step, no NL-initialisation loss, no decay:
``THESIS``), so that grounding alone is compared; clare's defaults train NL initialisation
directly and would blur the figure. ``--encoder`` defaults to the decoder's.

Every ``--eval-every`` steps it records, on held-out walks: the validation loss (the
state-classification BCE only, as in the thesis), per-step state accuracy, the NL-init
start-state accuracy from held-out sub-task sentences, and the pathway loss (how far D_phi's
reading of h_t is from its reading of the true sub-task sentence g_t, measured for every variant,
trained on only by (iii)). Writes ``OUT.png`` (the curves) and ``OUT.json`` (the numbers), prints
a table with the ratios to (i); ``--save DIR`` also writes each variant's tracker to
``DIR/<variant>`` (the input of ``benchmarks/distill_fig4_10.py``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_TASKS = sorted((ROOT / "examples/explore/tasks").glob("explore_*.clare"))


#: the thesis's training (4.6.1): the figure compares grounding alone, so clare's start cell,
#: NL-initialisation loss and decoder decay (which train NL initialisation directly) stay off
THESIS = dict(start_cell=False, init_weight=0.0, weight_decay=0.0)


def val_losses(trainer, split: str, pathway) -> tuple[float, float]:  # noqa: ANN001
    """(validation BCE over the state block only (thesis: "only the first term"), the pathway
    loss of D_phi(h_t) against D_phi(g_t), g_t the walk's sub-task sentence at step t)."""
    import torch.nn.functional as F

    from clare.distill.train import _targets

    data = trainer.evals[split]
    net, emb, nt = trainer.net, trainer.emb, trainer.n_tasks
    with torch.no_grad():
        T = int(data.lengths.max())
        pos = torch.arange(T + 1)
        states = torch.where(pos[None] <= data.lengths[:, None], data.states[:, : T + 1], -1)
        init = data.init_text
        h0 = torch.where((init >= 0)[:, None], emb[init.clamp(min=0)], torch.zeros(1, emb.shape[1]))
        hidden, logits = net.unroll(emb[data.task_text], h0, data.events[:, :T])
        u = _targets(nt, logits.shape[-1], data.task, states)
        valid = states >= 0
        per = F.binary_cross_entropy_with_logits(logits[..., nt:], u[..., nt:],
                                                 reduction="none").sum(-1)
        g = emb[data.state_text[:, : T + 1].clamp(min=0)]
        aux = pathway.loss(pathway(hidden[valid]), pathway(g[valid]))
        return float(per[valid].mean()), float(aux)


def report(meta: dict, out: Path) -> None:
    """Plot the curves to OUT.png and print the table (also used by ``--replot``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    results = meta["variants"]
    fig, (ax1, ax2, ax3) = plt.subplots(1, 3, figsize=(15, 3.8))
    for name, r in results.items():
        steps = [c["step"] for c in r["curve"]]
        ax1.semilogy(steps, [max(c["val_state_loss"], 1e-6) for c in r["curve"]], label=name)
        ax2.plot(steps, [c["nl_init_start_acc"] for c in r["curve"]], label=name)
        ax3.semilogy(steps, [max(c["val_aux_loss"], 1e-6) for c in r["curve"]], label=name)
    for ax, what in ((ax1, "validation state BCE (held-out walks)"),
                     (ax2, "NL-init start accuracy (held-out sentences)"),
                     (ax3, "D_phi(h) against D_phi(g), held-out walks")):
        ax.set_xlabel("training step")
        ax.set_ylabel(what)
        ax.legend()
    fig.suptitle(f"Grounding ablation (thesis fig. 4.11), {', '.join(meta['tasks'])}, "
                 f"{meta['encoder']}")
    fig.tight_layout()
    fig.savefig(out.with_suffix(".png"), dpi=120)

    def first_perfect(curve: list[dict]) -> str:
        return next((str(c["step"]) for c in curve if c["val_state_acc"] == 1.0), "never")

    base = min(c["val_state_loss"] for c in results["none"]["curve"])
    print(f"{'variant':>14} {'best val state loss':>20} {'ratio to none':>14} "
          f"{'first 100% step':>16} {'final state acc':>16} {'best NL-init':>13} "
          f"{'final NL-init':>14} {'final pathway loss':>19} {'s/step':>7}")
    for name, r in results.items():
        curve = r["curve"]
        best = min(c["val_state_loss"] for c in curve)
        print(f"{name:>14} {best:>20.6f} {best / base:>14.3f} {first_perfect(curve):>16} "
              f"{curve[-1]['val_state_acc']:>16.4%} "
              f"{max(c['nl_init_start_acc'] for c in curve):>13.4%} "
              f"{curve[-1]['nl_init_start_acc']:>14.4%} {curve[-1]['val_aux_loss']:>19.3f} "
              f"{1 / r['steps_per_second']:>7.2f}")
    print(f"wrote {out.with_suffix('.png')} and {out.with_suffix('.json')}")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("tasks", nargs="*", default=[str(t) for t in DEFAULT_TASKS])
    p.add_argument("--steps", type=int, default=400)
    p.add_argument("--eval-every", type=int, default=20)
    p.add_argument("--aux-decoder", metavar="DPHI", default=None,
                   help="D_phi for variant (iii) (clare decoder train; needed unless --replot)")
    p.add_argument("--encoder", default=None, help="default: the decoder's encoder")
    p.add_argument("--save", metavar="DIR", default=None,
                   help="write each variant's tracker to DIR/<variant>")
    p.add_argument("--walks", type=int, default=1000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=str(ROOT / "docs/img/distill_ablation"))
    p.add_argument("--replot", metavar="JSON", default=None,
                   help="no training: redraw the plot and table from a JSON this script wrote")
    args = p.parse_args(argv)
    if args.replot:
        report(json.loads(Path(args.replot).read_text()), Path(args.replot).with_suffix(""))
        return 0

    if not args.aux_decoder:
        p.error("--aux-decoder DPHI is needed (train one: clare decoder train PAIRS -o DPHI "
                "--encoder ENCODER)")
    from clare.decoder import io as decoder_io
    from clare.decoder import pathway as pathway_mod
    from clare.distill import dataset as ds_mod
    from clare.distill.checkpoint import save_model
    from clare.distill.encoders import get_encoder
    from clare.distill.paraphrases import find_file, load
    from clare.distill.runner import model_meta
    from clare.distill.train import TrainConfig, Trainer
    from clare.distill.walks import WalkConfig
    from clare.dsl import load_task

    automata = [load_task(f) for f in args.tasks]
    sets = [load(a, find_file(f)) for a, f in zip(automata, args.tasks, strict=True)]
    enc = get_encoder(args.encoder or decoder_io.load(args.aux_decoder)[1]["encoder"])
    dphi = pathway_mod.load(args.aux_decoder, enc.id, enc.dim)
    variants = {
        "none": dict(grounding=0.0, random_start=0.0, aux=False),
        "grounding": dict(grounding=0.25, random_start=0.25, aux=False),
        "grounding+aux": dict(grounding=0.25, random_start=0.25, aux=True),
    }
    results = {}
    for name, v in variants.items():
        cfg = ds_mod.DataConfig(walks=WalkConfig(walks=args.walks, random_start=v["random_start"]))
        ds = ds_mod.build(automata, enc, cfg, seed=args.seed, paraphrases=sets)
        aux = dphi if v["aux"] else None
        tc = TrainConfig(seed=args.seed, max_steps=args.steps, eval_every=args.eval_every,
                         patience=10**9, grounding=v["grounding"],
                         aux_weight=1.0 if aux is not None else 0.0, **THESIS)
        trainer = Trainer(ds, tc, aux=aux)
        curve = []

        def record(entry: dict, trainer=trainer, curve=curve, name=name) -> None:
            state, aux_loss = val_losses(trainer, "val", dphi)
            curve.append({
                "step": entry["step"], "seconds": entry["seconds"],
                "val_state_loss": state, "val_aux_loss": aux_loss,
                "val_state_acc": entry["val"]["state_acc"],
                "nl_init_start_acc": entry["val_init"]["start_state_acc"],
                "heldout_task_acc": entry.get("val_para", {}).get("task_acc"),
            })
            print(f"{name:>14} step {entry['step']:>5}: val state loss "
                  f"{curve[-1]['val_state_loss']:.5f} acc {entry['val']['state_acc']:.4%} "
                  f"nl-init {entry['val_init']['start_state_acc']:.4%} pathway {aux_loss:.3f}",
                  file=sys.stderr, flush=True)

        t0 = time.perf_counter()
        trainer.fit(progress=False, on_eval=record)
        results[name] = {"curve": curve, "seconds": time.perf_counter() - t0,
                         "steps_per_second": trainer.run.step / trainer.run.seconds}
        if args.save:  # fit() leaves the kept model in the net: the best held-out walks
            save_model(Path(args.save) / name, trainer.net.state_dict(),
                       model_meta(trainer, enc, tc, [str(t) for t in args.tasks]))

    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    meta = {"command": " ".join(["benchmarks/distill_ablation.py", *(argv or sys.argv[1:])]),
            "encoder": enc.id, "decoder": dphi.describe(),
            "tasks": [Path(t).name for t in args.tasks],
            "steps": args.steps, "seed": args.seed, "variants": results}
    out.with_suffix(".json").write_text(json.dumps(meta, indent=1, default=float))
    report(meta, out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
