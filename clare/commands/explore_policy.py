"""The ``explore`` branches of ``clare train-policy`` and ``clare simulate`` (thesis 3.4, 3.5.2).

    clare train-policy explore [--side S] [--robots N] [--language on|off]
        [--encoder NAME | --decoder MODEL] [--window L] [--pool N] [--envs N] [--horizon STEPS]
        -o DIR
        (--budget S | --frames N | --iterations N) [--seed N] [--resume]
    clare simulate explore --policy DIR [--instruction TEXT] [--episodes N]
        [--heatmap OUT.png] [--robots N] [--horizon STEPS] [--decoder MODEL] [--json]

Training is issue 7's PPO (:func:`clare.policy.ppo.train`) on
:class:`~clare.policy.explore_env.ExploreEnv` with the map-head actor
(:class:`~clare.policy.network.MapHead`); simulation is
:func:`clare.policy.explore_sim.evaluate` and a coverage heat map. ``--decoder MODEL`` feeds the
policy a frozen D_phi's decoding of each sentence instead of its embedding
(:mod:`clare.policy.explore_env`); the decoder's path and digest go into ``policy.json``, so
``clare simulate explore --instruction`` decodes its text the same way. A policy whose decoder
has moved (another machine, a copied run) is simulated with ``--decoder NEW_PATH``: the weights
found there must be the ones recorded.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from clare.errors import UsageError

#: options of the automaton-driven scenarios that mean nothing to ``explore``
_TASK_TRAIN_OPTIONS = ("task", "tracker", "baseline", "workers", "address")
_TASK_SIMULATE_OPTIONS = ("task", "tracker", "dfa", "render", "skills", "drop_prob",
                          "comm_radius")


def add_train_arguments(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group("explore (thesis 3.4)")
    g.add_argument("--side", type=float, default=2.0, metavar="S",
                   help="explore: arena side, the map size (default 2.0)")
    g.add_argument("--language", choices=("on", "off"), default="on",
                   help="explore: off = the no-prompt baseline (no heading reward, g = 0)")
    g.add_argument("--encoder", default=None, metavar="NAME",
                   help="explore: sentence encoder (default all-MiniLM-L6-v2; hash-32 for "
                        "smoke runs)")
    g.add_argument("--window", type=int, default=3, metavar="L",
                   help="explore: local map window side (odd, default 3)")
    g.add_argument("--pool", type=int, default=256, metavar="N",
                   help="explore: sentence-label pairs the episodes draw from (default 256)")
    g.add_argument("--decoder", default=None, metavar="MODEL",
                   help="explore: a frozen D_phi (`clare decoder train -o MODEL`): the policy "
                        "reads its decoding of each sentence (the ROI grid as a third map "
                        "channel and in h) instead of the embedding; its encoder is D_phi's")


def _reject(args: argparse.Namespace, names: tuple[str, ...]) -> None:
    for name in names:
        if getattr(args, name, None):
            flag = "--" + name.replace("_", "-")
            raise UsageError(f"{flag} does not apply to the explore scenario",
                             hint="explore trains on generated sentences, not a task file")


def _positive(pairs) -> None:
    for flag, v in pairs:
        if v is not None and v <= 0:
            raise UsageError(f"{flag} must be > 0, got {v}")


def _same_environment(out: Path, env_cfg) -> None:
    """``--resume`` continues a run only on the environment it was trained on."""
    from dataclasses import asdict

    from clare.policy.checkpoint import read_meta

    stored = read_meta(out).get("env") or {}
    moved = env_cfg.decoder_digest is not None and \
        stored.get("decoder_digest") == env_cfg.decoder_digest  # the same D_phi, moved
    diff = [f"{k} {stored.get(k)!r} -> {v!r}" for k, v in asdict(env_cfg).items()
            if stored.get(k) != v and not (moved and k == "decoder")]
    if diff:
        raise UsageError(f"--resume: {out} was trained on another explore environment "
                         f"({', '.join(diff)})",
                         hint="resume with the options of the original run, or use a new -o")


def train(args: argparse.Namespace) -> int:
    """``clare train-policy explore``."""
    from clare.distill.encoders import DEFAULT_ENCODER
    from clare.errors import SimulationError
    from clare.policy.explore_env import ExploreEnvConfig, with_decoder
    from clare.policy.ppo import PPOConfig
    from clare.policy.ppo import train as ppo_train

    _reject(args, _TASK_TRAIN_OPTIONS)
    if args.budget is None and args.frames is None and args.iterations is None:
        raise UsageError("give --budget, --frames or --iterations")
    _positive((("--budget", args.budget), ("--frames", args.frames),
               ("--iterations", args.iterations), ("--envs", args.envs),
               ("--steps", args.steps), ("--horizon", args.horizon),
               ("--epochs", args.epochs), ("--minibatch", args.minibatch),
               ("--pool", args.pool), ("--window", args.window),
               ("--hidden", args.hidden)))
    if not 0.5 <= args.side <= 20:
        raise UsageError(f"--side must be in [0.5, 20], got {args.side}")
    if args.window % 2 == 0:
        raise UsageError(f"--window must be odd, got {args.window}")
    out = Path(args.output)
    if args.resume and not (out / "policy.json").is_file():
        raise UsageError(f"--resume: no checkpoint in {out}")
    if not args.resume and (out / "policy.json").is_file():
        raise UsageError(f"{out} already holds a policy", hint="use --resume or a new -o")
    decoder = getattr(args, "decoder", None)
    if decoder and args.encoder:
        raise UsageError("--encoder does not apply with --decoder",
                         hint="the decoder names its encoder (its metadata)")
    try:
        given = {"horizon": args.horizon} if args.horizon is not None else {}
        env_cfg = ExploreEnvConfig(robots=args.robots, n_envs=args.envs, side=args.side,
                                   window=args.window, language=args.language == "on",
                                   encoder=args.encoder or DEFAULT_ENCODER, pool=args.pool,
                                   **given)
        if decoder:
            env_cfg = with_decoder(env_cfg, decoder)
    except SimulationError as err:
        raise UsageError(err.message, hint=err.hint) from None
    if args.resume:
        _same_environment(out, env_cfg)
    ppo = PPOConfig(steps=args.steps, lr=args.lr, epochs=args.epochs, minibatch=args.minibatch,
                    iterations=args.iterations, frames=args.frames, budget_s=args.budget,
                    seed=args.seed, device=args.device)
    net = {"critic": args.critic}
    if args.hidden is not None:
        net["hidden"] = args.hidden
    result = ppo_train([], None, out, env_cfg, ppo, net_overrides=net,
                       resume=args.resume, progress=not args.quiet)
    last = result.curve[-1] if result.curve else {}
    print(f"trained {result.iterations} iterations, {result.frames} frames in "
          f"{result.wall_s:.0f} s ({result.frames_per_s:.0f} frames/s); last iteration: "
          f"mean reward {last.get('reward_mean', float('nan')):.3f}, "
          f"{last.get('segments', 0)} episodes ended, "
          f"{last.get('segment_success', float('nan')):.2f} of them found every target")
    print(f"  policy in {out}/policy.safetensors, curve in {out}/curve.png")
    return 0


def add_simulate_arguments(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group("explore (thesis 3.5.2)")
    g.add_argument("--heatmap", default="coverage.png", metavar="OUT.png",
                   help="explore: where to write the coverage heat map (default coverage.png)")
    g.add_argument("--decoder", default=None, metavar="MODEL",
                   help="explore: where the policy's D_phi is now, if it moved since training "
                        "(its weights must be the ones policy.json records)")


def simulate(args: argparse.Namespace) -> int:
    """``clare simulate explore``."""
    from clare.errors import SimulationError
    from clare.policy.explore_sim import evaluate, heatmap_path, write_heatmap
    from clare.policy.learned import LearnedPolicy

    _reject(args, _TASK_SIMULATE_OPTIONS)
    if not args.policy:
        raise UsageError("simulate explore needs --policy DIR (from `clare train-policy "
                         "explore`)")
    episodes = 100 if args.episodes is None else args.episodes
    _positive((("--episodes", episodes), ("--batch", args.batch), ("--horizon", args.horizon)))
    if args.robots is not None and not 1 <= args.robots <= 16:
        raise UsageError(f"--robots must be in 1..16, got {args.robots}")
    if args.instruction is not None and not args.instruction.strip():
        raise UsageError("--instruction is empty")
    try:
        heatmap = heatmap_path(args.heatmap)
    except SimulationError as err:  # before the episodes run: bad usage
        raise UsageError(err.message, hint=err.hint) from None
    policy = LearnedPolicy.load(args.policy)
    decoder = None
    if args.decoder:
        from clare.policy.explore_env import decoder_path

        if not (policy.meta.get("env") or {}).get("decoder"):
            raise UsageError("--decoder: this policy was trained without a decoder",
                             hint="drop --decoder")
        decoder = decoder_path(args.decoder)
    result = evaluate(policy, episodes, instruction=args.instruction, batch=args.batch,
                      seed=args.seed, robots=args.robots, horizon=args.horizon,
                      decoder=decoder)
    path = write_heatmap(result, heatmap)
    out = result.to_json()
    out["heatmap"] = str(path)
    if args.json:
        json.dump(out, sys.stdout, indent=2)
        print()
        return 0
    print(f"explore: {out['episodes']} episodes, "
          f"instruction={args.instruction or '(each label its own sentence)'}")
    print(f"  episode length     mean {out['length_mean']:.1f}, "
          f"median {out['length_median']:.0f} (horizon {out['horizon']})")
    print(f"  found every target {out['found_rate']:.3f}")
    print(f"  heat map           {path}")
    return 0
