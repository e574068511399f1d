"""A minimal robot loop on an exported bundle: read events, step the tracker, publish an action.

Runs with numpy and onnxruntime only (no torch)::

    clare export runs/ctf-model -o runs/ctf-bundle
    printf 'found_flag\\n\\nspotted_enemy\\n' | \\
        python examples/robot/robot_loop.py runs/ctf-bundle --task flag_defend

Each input line is one control tick: the names of the events that are true, separated by commas
(an empty line: none). Each output line is the JSON message a robot would publish: the decoded
sub-task, its description and the action (None until a bundle carries a policy; a robot's
controller maps the sub-task to its skill). ``--rate HZ`` paces the loop like a control loop.
The ROS 2 node in docs/export.md is this loop with a subscriber and a publisher.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

from clare.runtime import Bundle, BundleError


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("bundle")
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--task", help="a task name of the bundle")
    group.add_argument("--instruction", help="a task sentence (cached in the bundle)")
    parser.add_argument("--init", help="start in this sub-task (a state name or sentence)")
    parser.add_argument("--rate", type=float, default=0.0, help="ticks per second (0: as fast "
                        "as input comes)")
    args = parser.parse_args(argv)

    try:
        bundle = Bundle.load(args.bundle)
        bundle.reset(args.instruction, task=args.task, init=args.init)
    except BundleError as err:
        print(f"robot_loop: error: {err}", file=sys.stderr)
        return 1
    period = 1.0 / args.rate if args.rate > 0 else 0.0
    for line in sys.stdin:                                  # 1. read this tick's events
        tick = time.perf_counter()
        events = {e.strip() for e in line.split(",") if e.strip()}
        try:
            state, description, action = bundle.step(events)    # 2. step the tracker
        except BundleError as err:  # an unknown event name: say so, keep the loop alive
            print(f"robot_loop: {err}", file=sys.stderr)
            continue
        print(json.dumps({"state": state, "description": description,   # 3. publish
                          "action": action}), flush=True)
        if period:
            time.sleep(max(0.0, period - (time.perf_counter() - tick)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
