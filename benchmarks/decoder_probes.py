"""Thesis figure 3.5: D_phi's predicted grids for hand-written, out-of-training prompts.

    nice -n 10 .venv/bin/python benchmarks/decoder_probes.py runs/dphi \
        [--out docs/img/decoder_fig3_5]

The prompts below were written by hand for this figure (none comes from the generator's
templates); they vary one thing at a time: location (north-east vs south-west corner, centre,
bottom edge), size (huge vs tiny area on the top right), colour and confidence. Writes
``OUT.png`` (one panel per prompt: the predicted cell probabilities, shaded in the predicted
colour, titled with the categorical heads) and ``OUT.json``.
"""

from __future__ import annotations

import argparse
import json
import textwrap

PROMPTS: tuple[str, ...] = (
    "Explore the north-east corner for three blue targets.",
    "Explore the south-west corner for three blue targets.",
    "There are two red objects somewhere in the middle of the room.",
    "Check along the bottom edge for four red markers, I am moderately confident.",
    "Huge area on the top right: look for one green target, I am pretty sure.",
    "Tiny area on the top right: look for one green target, I am pretty sure.",
    "Five yellow targets near the left wall, but I am really not sure.",
    "Five purple targets near the left wall, and I am absolutely certain.",
)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model")
    ap.add_argument("--out", default="docs/img/decoder_fig3_5")
    args = ap.parse_args(argv)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from clare.decoder import io
    from clare.decoder.predict import predict_one
    from clare.distill.encoders import get_encoder
    from clare.explore.render import grid_image

    model, meta = io.load(args.model)
    enc = get_encoder(meta["encoder"])
    emb = enc.encode(list(PROMPTS))
    preds = [predict_one(model, e) for e in emb]
    fig, axes = plt.subplots(2, 4, figsize=(16, 9))
    for ax, text, p in zip(axes.flat, PROMPTS, preds, strict=True):
        ax.imshow(np.asarray(grid_image(p.grid, p.colour, cell=24, probabilities=True)))
        ax.set_axis_off()
        ax.set_title("\n".join(textwrap.wrap(text, 38)) + f"\n-> {p.colour}, {p.count}, "
                     f"{p.confidence}", fontsize=9)
    fig.suptitle(f"Fig. 3.5: D_phi {meta['hidden']} ({meta['encoder']}) on out-of-training "
                 "prompts (N up)")
    fig.tight_layout()
    fig.savefig(f"{args.out}.png", dpi=100)
    with open(f"{args.out}.json", "w") as f:
        json.dump([{"prompt": t, **p.to_dict()} for t, p in zip(PROMPTS, preds, strict=True)],
                  f, indent=1)
    for t, p in zip(PROMPTS, preds, strict=True):
        r, c = np.unravel_index(np.argsort(-p.roi)[:5], (10, 10))
        print(f"{t}\n  -> {p.colour} ({p.colour_p:.0%}), {p.count} ({p.count_p:.0%}), "
              f"{p.confidence} ({p.confidence_p:.0%}); top cells centred at row "
              f"{r.mean():.1f}, col {c.mean():.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
