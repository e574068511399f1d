"""``clare train-policy``: train the learned multi-task policy with MAPPO (thesis 4.3, 4.7).

    clare train-policy explore [--side S] [--language on|off] ... -o DIR --budget S

    clare train-policy SCENARIO --task T... --tracker MODEL_DIR -o DIR
        [--budget S] [--frames N] [--iterations N] [--device cpu|cuda] [--seed N]
        [--envs N] [--critic mappo|ippo] [--hidden N] [--grip sign|bernoulli]
        [--baseline vanilla|shaped] [--resume]
        [--workers N [--address ADDR]]

Sub-task segments of every (task, sub-task) pair, TorchRL ClipPPOLoss + GAE
(:mod:`clare.policy.ppo`); a progress bar (frames, reward, sub-task success, frames/s, ETA);
checkpoints (``policy.safetensors`` + ``policy.json``), ``curve.csv`` and ``curve.png`` in DIR.
``--workers N`` collects in N Ray workers (TorchRL's ``RayCollector``,
:mod:`clare.policy.ray_collect`) on a local Ray, or on the cluster at ``--address``.
``explore`` (thesis 3.4) trains the exploration policy on generated sentences instead, with no
task file and no tracker (:mod:`clare.commands.explore_policy`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from clare.errors import UsageError

HELP = "train the learned sub-task policy with MAPPO (TorchRL)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from clare.policy.network import GRIPS
    from clare.policy.scenarios import NAMES

    parser.add_argument("scenario", metavar="SCENARIO",
                        help=f"one of: {', '.join(NAMES)}, explore")
    parser.add_argument("--task", nargs="+", metavar="TASK_FILE",
                        help="the .clare task files to train on (all their sub-tasks; "
                             "required but for explore)")
    parser.add_argument("--tracker", metavar="MODEL_DIR",
                        help="the distilled tracker whose hidden state conditions the policy "
                             "(required but for explore)")
    from clare.commands.options import add_out

    add_out(parser, "DIR", "the policy directory to write", required=True, dest="output")
    parser.add_argument("--budget", type=float, default=None, metavar="S",
                        help="wall-clock seconds of training (checked between iterations)")
    parser.add_argument("--frames", type=int, default=None, metavar="N",
                        help="stop after N frames (env steps x worlds; deterministic)")
    parser.add_argument("--iterations", type=int, default=None, metavar="N")
    parser.add_argument("--device", choices=("cpu", "cuda"), default="cpu")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--robots", type=int, default=3, metavar="N")
    parser.add_argument("--envs", type=int, default=64, metavar="N",
                        help="parallel worlds per task (default 64)")
    parser.add_argument("--steps", type=int, default=32, metavar="N",
                        help="steps per world per iteration (default 32)")
    parser.add_argument("--horizon", type=int, default=None, metavar="STEPS",
                        help="segment horizon (default 100; a baseline's episodes: the "
                             "scenario's horizon; explore: the episode horizon, default 200)")
    parser.add_argument("--epochs", type=int, default=10, metavar="N",
                        help="PPO epochs per iteration (default 10)")
    parser.add_argument("--minibatch", type=int, default=128, metavar="N",
                        help="(world, step) samples per minibatch (default 128: 78 Adam "
                             "steps per 1,000 frames at 10 epochs; docs/policy.md)")
    parser.add_argument("--critic", choices=("mappo", "ippo"), default="mappo")
    parser.add_argument("--hidden", type=int, default=None, metavar="N",
                        help="the actor's width (encoder, GATv2 and head; default 128): a "
                             "smaller actor is a faster step on the robot (docs/export.md)")
    parser.add_argument("--grip", choices=GRIPS, default=None,
                        help="the grip's distribution (default sign: a third TanhNormal "
                             "dimension thresholded at 0; bernoulli: the release as its own "
                             "Bernoulli decision; docs/policy.md)")
    parser.add_argument("--lr", type=float, default=3e-4)
    parser.add_argument("--baseline", choices=("vanilla", "shaped"), default=None,
                        help="train a single-stage baseline of thesis figure 4.14 instead: "
                             "whole-task episodes, the task sentence's embedding in place of "
                             "h; vanilla: rewarded only at the goals; shaped: the sub-task "
                             "rewards of the robots' progress")
    parser.add_argument("--workers", type=int, default=None, metavar="N",
                        help="collect in N Ray workers (TorchRL RayCollector), each with its "
                        "share of the worlds and its own seeds; PPO stays here (default: "
                        "collect in this process; docs/policy.md)")
    from clare.commands.options import add_address

    add_address(parser)
    parser.add_argument("--resume", action="store_true",
                        help="continue the run checkpointed in DIR")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    from clare.commands.explore_policy import add_train_arguments

    add_train_arguments(parser)


def run(args: argparse.Namespace) -> int:
    from clare.commands.simulate import _load_task
    from clare.policy.ppo import PPOConfig, train
    from clare.policy.rl_env import EnvConfig
    from clare.policy.scenarios import scenario_class
    from clare.policy.tracking import load_tracker

    if args.scenario == "explore":
        from clare.commands import explore_policy

        return explore_policy.train(args)
    scenario_class(args.scenario)
    if args.decoder:
        raise UsageError("--decoder applies to the explore scenario only")
    for flag, value in (("--task", args.task), ("--tracker", args.tracker)):
        if not value:
            raise UsageError(f"{flag} is required for scenario {args.scenario!r}")
    args.horizon_given = args.horizon is not None
    if args.horizon is None:
        args.horizon = 100
    if args.budget is None and args.frames is None and args.iterations is None:
        raise UsageError("give --budget, --frames or --iterations")
    for flag, v in (("--budget", args.budget), ("--frames", args.frames),
                    ("--iterations", args.iterations), ("--envs", args.envs),
                    ("--steps", args.steps), ("--horizon", args.horizon),
                    ("--epochs", args.epochs), ("--minibatch", args.minibatch),
                    ("--hidden", args.hidden)):
        if v is not None and v <= 0:
            raise UsageError(f"{flag} must be > 0, got {v}")
    from clare.policy.network import NetConfig

    if args.hidden is not None and args.hidden % NetConfig.heads:
        raise UsageError(f"--hidden {args.hidden} does not split over the "
                         f"{NetConfig.heads} attention heads",
                         hint=f"give a multiple of {NetConfig.heads}")
    if args.workers is not None:
        if args.workers < 1:
            raise UsageError(f"--workers must be >= 1, got {args.workers}")
        if args.envs % args.workers:
            raise UsageError(f"--envs {args.envs} does not split over {args.workers} workers",
                             hint="give --envs a multiple of --workers (worlds per task)")
        if args.device != "cpu":
            raise UsageError("--workers collects on CPU workers", hint="use --device cpu")
        from clare.policy.ray_collect import require_ray

        require_ray()  # the install hint before anything is loaded or written
    elif args.address:
        raise UsageError("--address needs --workers N (the collectors to run there)")
    out = Path(args.output)
    if args.resume and not (out / "policy.json").is_file():
        raise UsageError(f"--resume: no checkpoint in {out}")
    if not args.resume and (out / "policy.json").is_file():
        raise UsageError(f"{out} already holds a policy", hint="use --resume or a new -o")
    automata = [_load_task(t) for t in args.task]
    tracker = load_tracker(args.tracker)
    from clare.policy.rewards import RewardConfig

    reward = None
    if args.baseline:
        from clare.policy.scenarios import scenario_class as _cls

        horizon = args.horizon if args.horizon_given else _cls(args.scenario).HORIZON
        env_cfg = EnvConfig(args.scenario, robots=args.robots, n_envs=args.envs,
                            horizon=horizon, mode="full", conditioning="sentence")
        reward = RewardConfig(sparse=args.baseline == "vanilla")
    else:
        env_cfg = EnvConfig(args.scenario, robots=args.robots, n_envs=args.envs,
                            horizon=args.horizon)
    ppo = PPOConfig(steps=args.steps, lr=args.lr, epochs=args.epochs, minibatch=args.minibatch,
                    iterations=args.iterations,
                    frames=args.frames, budget_s=args.budget, seed=args.seed,
                    device=args.device, workers=args.workers, address=args.address)
    net = {"critic": args.critic}
    if args.hidden is not None:
        net["hidden"] = args.hidden
    if args.grip is not None:
        net["grip"] = args.grip
    result = train(automata, tracker, out, env_cfg, ppo, net_overrides=net, reward=reward,
                   resume=args.resume, progress=not args.quiet, tracker_dir=args.tracker)
    last = result.curve[-1] if result.curve else {}
    session = "" if result.session_frames == result.frames else \
        f" ({result.session_frames} in this run)"
    print(f"trained {result.iterations} iterations, {result.frames} frames{session} in "
          f"{result.wall_s:.0f} s ({result.frames_per_s:.0f} frames/s); last sub-task "
          f"success {last.get('segment_success', float('nan')):.3f}")
    print(f"  policy in {out}/policy.safetensors, curve in {out}/curve.png")
    if result.best is not None:
        b = result.best
        print(f"  best: iteration {b['iteration']} ({b['frames']} frames), {b['success']:.3f} "
              f"of the segments of its last {b['window']} iterations succeeded, in "
              f"{out}/best")
    return 0
