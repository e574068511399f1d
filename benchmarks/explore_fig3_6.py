"""A probe of thesis figure 3.6: episode length of the exploration policy with and without language.

For each map side, trains two exploration policies with the same PPO, network, seed and frame
budget (32 worlds x 32 steps an iteration, 4 epochs, minibatch 256, horizon 200, 3 robots,
the CLI's defaults otherwise): one reading the label's sentence
(``language=True``: heading reward of eq. 3.5 and g = E(c)), one without (``language=False``:
no heading term, g = 0), then evaluates each on the same number of episodes (deterministic
actions, the policy's own pool of generated train-lexicon sentences and their labels), and an
untrained policy (language on) as the reference of "no learning". Prints a table and the ratio
off/on of the mean episode length, writes every number to ``--json``::

    nice -n 15 python benchmarks/explore_fig3_6.py --sides 1.0 2.0 --frames 60000 \\
        --episodes 500 --seeds 0 1 2 --out /tmp/fig3_6 --json /tmp/fig3_6/results.json

Each language policy is also evaluated on the same episodes (same seed, same labels, same
spawns) with every label phrased by the held-out templates and lexicon instead (``split=
"heldout"``, :func:`clare.explore.describe.rephrase`): unseen phrasing, nothing else changed.
The summary quotes medians: without / with language per side and seed, and held-out / training
phrasing.

With ``--decoder MODEL`` both policies read a frozen D_phi's decoding of the sentence instead
(:mod:`clare.policy.explore_env`; zeros without language), so the pair differs only in the
prompt and the heading reward.

A probe, not the figure: few seeds, a frame budget far below a converged run, the encoder
all-MiniLM-L6-v2 (not GTE-Large).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np


def run(side: float, language: bool, frames: int, args, out: Path, seed: int) -> dict:
    from clare.distill.encoders import DEFAULT_ENCODER
    from clare.policy.explore_env import ExploreEnvConfig, with_decoder
    from clare.policy.explore_sim import evaluate
    from clare.policy.learned import LearnedPolicy
    from clare.policy.ppo import PPOConfig, train

    name = f"side{side:g}_{'lang' if language else 'nolang'}" + \
        ("" if frames else "_untrained") + ("_dphi" if args.decoder else "") + f"_s{seed}"
    d = out / name
    cfg = ExploreEnvConfig(robots=args.robots, n_envs=args.envs, horizon=args.horizon,
                           side=side, language=language, encoder=args.encoder or DEFAULT_ENCODER)
    if args.decoder:
        cfg = with_decoder(cfg, args.decoder)
    ppo = PPOConfig(steps=args.steps, epochs=args.epochs, minibatch=args.minibatch,
                    frames=frames or None, iterations=None if frames else 0, seed=seed)
    t0 = time.perf_counter()
    r = train([], None, d, cfg, ppo, progress=False)
    train_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    policy = LearnedPolicy.load(d)
    ev = evaluate(policy, args.episodes, batch=args.batch, seed=seed + 7)
    eval_s = time.perf_counter() - t0
    row = {"side": side, "language": language, "seed": seed, "name": name, "frames": r.frames,
           "train_s": round(train_s, 1), "frames_per_s": round(r.frames_per_s, 1),
           "episodes": int(len(ev.lengths)), "length_mean": round(ev.mean_length, 2),
           "length_median": float(np.median(ev.lengths)),
           "found_rate": round(float(ev.found.mean()), 4), "eval_s": round(eval_s, 1),
           "heldout_length_median": None, "heldout_found_rate": None,
           "last_reward": r.curve[-1]["reward_mean"] if r.curve else None}
    if language:  # the same episodes, the labels phrased by the held-out lexicon
        held = evaluate(policy, args.episodes, batch=args.batch, seed=seed + 7, split="heldout")
        row.update(heldout_length_median=float(np.median(held.lengths)),
                   heldout_found_rate=round(float(held.found.mean()), 4))
    print(json.dumps(row), flush=True)
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sides", type=float, nargs="+", default=[1.0, 2.0])
    ap.add_argument("--frames", type=int, default=60000)
    ap.add_argument("--episodes", type=int, default=500)
    ap.add_argument("--robots", type=int, default=3)
    ap.add_argument("--envs", type=int, default=32)
    ap.add_argument("--steps", type=int, default=32)
    ap.add_argument("--epochs", type=int, default=4)
    ap.add_argument("--minibatch", type=int, default=256)
    ap.add_argument("--horizon", type=int, default=200)
    ap.add_argument("--batch", type=int, default=250)
    ap.add_argument("--encoder", default=None)
    ap.add_argument("--decoder", default=None, metavar="MODEL",
                    help="feed every policy a frozen D_phi's decoding of its sentence instead "
                         "of the embedding (zeros without language); --encoder is then D_phi's")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--out", default="/tmp/explore_fig3_6")
    ap.add_argument("--json", default=None)
    ap.add_argument("--no-untrained", action="store_true",
                    help="skip the untrained reference policy")
    args = ap.parse_args()
    if args.decoder and args.encoder:
        ap.error("--encoder does not apply with --decoder (D_phi names its encoder)")
    out = Path(args.out)
    rows: list[dict] = []
    for side in args.sides:
        for seed in args.seeds:
            runs = [(True, args.frames), (False, args.frames)]
            if not args.no_untrained and seed == args.seeds[0]:
                runs.insert(0, (True, 0))
            for language, frames in runs:
                rows.append(run(side, language, frames, args, out, seed))
                if args.json:  # after every run: a cut run keeps what it measured
                    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
                    Path(args.json).write_text(json.dumps({"args": vars(args), "rows": rows},
                                                          indent=1))
    print(f"\n{'side':>5} {'policy':<26} {'frames':>7} {'fps':>6} {'episodes':>8} "
          f"{'median':>6} {'mean':>6} {'found':>6} {'held-out median':>15}")
    for r in rows:
        held = "-" if r["heldout_length_median"] is None else f"{r['heldout_length_median']:g}"
        print(f"{r['side']:>5g} {r['name']:<26} {r['frames']:>7} {r['frames_per_s']:>6.0f} "
              f"{r['episodes']:>8} {r['length_median']:>6g} {r['length_mean']:>6.1f} "
              f"{r['found_rate']:>6.3f} {held:>15}")
    print(f"\n{'side':>5} {'seed':>4} {'median with':>11} {'without':>7} {'without/with':>12} "
          f"{'held-out':>8} {'held-out/train':>14}")
    for side in args.sides:
        for seed in args.seeds:
            on = next(r for r in rows if r["side"] == side and r["seed"] == seed
                      and r["language"] and r["frames"])
            off = next(r for r in rows if r["side"] == side and r["seed"] == seed
                       and not r["language"])
            a, b, h = on["length_median"], off["length_median"], on["heldout_length_median"]
            print(f"{side:>5g} {seed:>4} {a:>11g} {b:>7g} {b / a:>12.3f} {h:>8g} "
                  f"{h / a:>14.3f}")


if __name__ == "__main__":
    main()
