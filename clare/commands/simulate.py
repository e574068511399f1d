"""``clare simulate``: run a multi-robot scenario with the task's automaton in the loop.

    clare simulate explore --policy DIR [--instruction TEXT] [--episodes N] [--heatmap OUT.png]

    clare simulate SCENARIO --task TASK_FILE [--tracker MODEL_DIR | --dfa]
        [--team-events on|off] [--robots N] --episodes N [--render out.gif] [--json]
        [--policy POLICY_DIR] [--skills oracle|learned]

Every robot tracks the task with the exact DFA (default, ``--dfa``) or the distilled tracker
(``--tracker MODEL_DIR``) and runs the scripted skill of its current sub-task, or, with
``--policy``, the learned policy conditioned on its tracker state; the metrics of thesis
figure 4.14 (full-task success and each stage's milestone) are printed (or written as JSON).
``explore`` runs a trained exploration policy instead and writes a coverage heat map
(:mod:`clare.commands.explore_policy`).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from clare.errors import SimulationError, UsageError

HELP = "run a multi-robot scenario with automata in the loop"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from clare.policy.scenarios import NAMES

    parser.add_argument("scenario", metavar="SCENARIO",
                        help=f"one of: {', '.join(NAMES)}, explore")
    parser.add_argument("--task", metavar="TASK_FILE",
                        help="a .clare task file (required but for explore)")
    layer = parser.add_mutually_exclusive_group()
    layer.add_argument("--tracker", metavar="MODEL_DIR",
                       help="track the task with a distilled model instead of the DFA")
    layer.add_argument("--dfa", action="store_true", help="track the task with its DFA (default)")
    parser.add_argument("--team-events", choices=("on", "off"), default="on",
                        help="aggregate events over the proximity graph (default: on)")
    parser.add_argument("--robots", type=int, default=None, metavar="N",
                        help="robots (default 3; explore: as trained)")
    parser.add_argument("--episodes", type=int, default=None, metavar="N",
                        help="episodes (required but for explore: default 100)")
    parser.add_argument("--horizon", type=int, default=None, metavar="STEPS",
                        help="fixed episode horizon (default: the scenario's)")
    parser.add_argument("--batch", type=int, default=500, metavar="ENVS",
                        help="parallel environments per batch (default 500)")
    parser.add_argument("--comm-radius", type=float, default=None, metavar="R",
                        help="proximity-graph radius for team events (default: the scenario's)")
    parser.add_argument("--drop-prob", type=float, default=None, metavar="P",
                        help="chance per step that a carried flag is lost")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--instruction", metavar="TEXT",
                        help="the sentence given to the tracker (default: the task's TASK); "
                             "explore: the operator's prompt every robot reads")
    parser.add_argument("--render", metavar="OUT", help="write the first episode as .gif/.mp4")
    parser.add_argument("--json", action="store_true", help="print the metrics as JSON")
    parser.add_argument("--policy", metavar="POLICY_DIR",
                        help="run a learned policy (from `clare train-policy`) instead of the "
                             "scripted oracle skills")
    parser.add_argument("--skills", choices=("oracle", "learned"), default=None,
                        help="oracle: scripted skills (the default without --policy); "
                             "learned: the --policy")
    from clare.commands.explore_policy import add_simulate_arguments

    add_simulate_arguments(parser)


def _load_task(path: str):
    p = Path(path)
    if not p.is_file():
        raise UsageError(f"no task file {path!r}")
    try:
        from clare.dsl import load_task  # type: ignore[attr-defined]
    except ImportError as err:
        raise SimulationError("the task compiler (clare.dsl.load_task) is not available") from err
    return load_task(p)


def run(args: argparse.Namespace) -> int:
    from clare.policy.render import render_frames
    from clare.policy.runner import SimConfig, simulate
    from clare.policy.scenarios import scenario_class
    from clare.policy.tracking import load_tracker

    if args.scenario == "explore":
        from clare.commands import explore_policy

        return explore_policy.simulate(args)
    cls = scenario_class(args.scenario)
    if not args.task:
        raise UsageError(f"--task is required for scenario {args.scenario!r}")
    if args.episodes is None:
        raise UsageError(f"--episodes is required for scenario {args.scenario!r}")
    if args.robots is None:
        args.robots = 3
    if not 1 <= args.robots <= 16:
        raise UsageError(f"--robots must be in 1..16, got {args.robots}")
    if args.episodes < 1:
        raise UsageError(f"--episodes must be >= 1, got {args.episodes}")
    for flag, value in (("--batch", args.batch), ("--horizon", args.horizon)):
        if value is not None and value < 1:
            raise UsageError(f"{flag} must be >= 1, got {value}")
    if args.comm_radius is not None and args.comm_radius < 0:
        raise UsageError(f"--comm-radius must be >= 0, got {args.comm_radius}")
    if args.render and Path(args.render).suffix.lower() not in (".gif", ".mp4"):
        raise UsageError(f"cannot render to {args.render!r}", hint="use a .gif or .mp4 name")
    if args.drop_prob is not None and not 0.0 <= args.drop_prob <= 1.0:
        raise UsageError(f"--drop-prob must be in [0, 1], got {args.drop_prob}")
    automaton = _load_task(args.task)
    tracker = load_tracker(args.tracker) if args.tracker else None
    options = {} if args.drop_prob is None else {"drop_prob": args.drop_prob}
    config = SimConfig(
        scenario=args.scenario, robots=args.robots, episodes=args.episodes,
        horizon=args.horizon, batch=args.batch, team_events=args.team_events == "on",
        comm_radius=args.comm_radius, seed=args.seed, options=options,
        instruction=args.instruction,
    )
    if args.instruction and tracker is None:
        raise UsageError("--instruction needs --tracker (the DFA reads no sentence)")
    skills = args.skills or ("learned" if args.policy else "oracle")
    controller = None
    if skills == "learned":
        if not args.policy:
            raise UsageError("--skills learned needs --policy POLICY_DIR")
        from clare.policy.learned import LearnedPolicy, LearnedSkills

        policy = LearnedPolicy.load(args.policy)

        def controller(sc, automaton, layer):
            return LearnedSkills(policy, sc, automaton, layer)
    elif args.policy:
        raise UsageError("--policy with --skills oracle: choose one")
    result = simulate(automaton, config, tracker=tracker, render=bool(args.render),
                      controller=controller)
    result.extra["skills"] = skills
    out = result.to_json()
    if args.render:
        path = render_frames(result.frames, cls.SEMIDIMS, args.render,
                             title=f"{args.scenario}: {automaton.name}")
        out["render"] = str(path)
    if args.json:
        json.dump(out, sys.stdout, indent=2)
        print()
        return 0
    print(f"{args.scenario} / {automaton.name}: {out['episodes']} episodes, "
          f"{args.robots} robots, layer={out['layer']}, skills={out['skills']}, "
          f"team events={args.team_events}")
    print(f"  full-task success  {out['success_rate']:.3f} "
          f"({out['successes']}/{out['episodes']}; {out['truncated']} truncated)")
    for k, v in out["milestones"].items():
        print(f"  {k:<18} {v:.3f}")
    print(f"  episode length     median {out['length_median']:.0f}, "
          f"mean {out['length_mean']:.1f}")
    for k, v in out["counters"].items():
        print(f"  {k:<18} mean {v['mean']:.2f}, median {v['median']:.1f}")
    print(f"  {out['env_steps']} env-steps in {out['elapsed_s']:.1f} s "
          f"({out['env_steps_per_s']:.0f}/s)")
    if "render" in out:
        print(f"  rendered {out['render']}")
    return 0
