"""``clare rollout MODEL_DIR --task "..." [--init "..."] --word "..." [--json]``.

Runs a distilled tracker on one word and prints the table of thesis figures 4.8/4.9: per step the
decoded outputs over [tasks | states], and the task and state they mean (with that state's
description). The initial step (after h0 = 0, or h0 = E(--init)) comes first. The word uses the
``clare trace`` spelling: steps separated by ``;``, events by ``,``, ``-`` (or nothing) for a step
with none; a word starting with ``-`` is passed as ``--word=-;spotted_enemy``.

The decoded task and start state are printed with their probabilities; below ``--threshold``
(default 0.6) the command refuses (exit 1) and names the two best candidates. ``--starts snap``
(the default, :mod:`clare.distill.starts`) goes on from the decoded state's canonical hidden state
(what ``clare verify`` checked), ``--starts raw`` from the sentence's own. ``--stepping snap``
(the default, :mod:`clare.distill.stepping`) snaps every step to the decoded state's canonical
hidden state, ``--stepping raw`` runs the network's own.

``--json`` prints ``{"task": name, "start": {...}, "steps": [{"state": name, "task": name,
"events": [...], "outputs": {label: probability}}]}`` (``task``: the task decoded at the
initial step; ``start``: the decoded task and state with their probabilities).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from clare.errors import UsageError

HELP = "print a distilled model's decoded outputs step by step"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("model", metavar="MODEL_DIR", help="a directory written by clare distill")
    parser.add_argument("--task", required=True, help="the task sentence")
    parser.add_argument("--init", default=None,
                        help="a sub-task sentence to start in (NL initialisation)")
    parser.add_argument("--word", required=True,
                        help='events per step, e.g. "found_flag,on_base;on_base" (a word that '
                        'starts with "-" needs --word=-;...)')
    parser.add_argument("--threshold", type=float, default=None, metavar="P",
                        help="refuse (exit 1) when the decoded task or start state has a "
                        "confidence below P, naming the two best candidates (default 0.6; "
                        "0 never refuses)")
    from clare.commands import options

    options.add_starts(parser)
    options.add_stepping(parser)
    # the flag of the release before snapping became the default
    parser.add_argument("--snap", dest="starts", action="store_const", const="snap",
                        help=argparse.SUPPRESS)
    parser.add_argument("--json", action="store_true", help="print JSON (see the module doc)")
    parser.add_argument("--cache-dir", metavar="DIR", default=None, help="embedding cache")


def rollout(tracker, task: str, init: str | None, word: list,  # noqa: ANN001
            threshold: float | None = None, snap: bool | None = None,
            step_snap: bool | None = None) -> dict:
    """The rollout as the JSON document (module docstring)."""
    vectors = [tracker.vector(step) for step in word]
    steps = []
    state, probs, _ = tracker.reset(task, init, threshold=threshold or None, snap=snap,
                                    step_snap=step_snap)
    outs = [(state, probs, [])]
    for step, v in zip(word, vectors, strict=True):
        state, probs, _ = tracker.step(v[None])
        outs.append((state, probs, sorted(step)))
    nt = len(tracker.tasks)
    for state, probs, events in outs:
        p = probs[0]
        steps.append({
            "state": tracker.states[int(state[0])],
            "task": tracker.tasks[int(p[:nt].argmax())],
            "events": events,
            "outputs": {label: round(float(x), 6) for label, x in zip(tracker.labels, p,
                                                                      strict=True)},
        })
    return {"task": steps[0]["task"], "start": tracker.decisions[0].to_dict(), "steps": steps}


def run(args: argparse.Namespace) -> int:
    import torch

    from clare.automata.words import parse_word
    from clare.distill.tracker import Tracker
    from clare.dsl.diagnostics import did_you_mean

    if not Path(args.model).is_dir():
        raise UsageError(f"no such model directory: {args.model}")
    if not args.task.strip():
        raise UsageError("--task is empty", hint="give the task sentence, e.g. --task "
                         "\"Find the flag and defend it.\"")
    if args.init is not None and not args.init.strip():
        raise UsageError("--init is empty", hint="leave it out to start in the initial state")
    word = parse_word(args.word)  # before the model is loaded: bad words fail fast
    torch.set_num_threads(1)
    tracker = Tracker.load(args.model, cache_dir=args.cache_dir)
    for step in word:
        for e in step:
            if e not in tracker.events:
                hint = did_you_mean(e, tracker.events) or "the events are " + ", ".join(
                    tracker.events)
                raise UsageError(f"unknown event {e!r} in --word", hint=hint)
    from clare.distill.tracker import THRESHOLD

    if args.threshold is not None and not 0.0 <= args.threshold <= 1.0:
        raise UsageError(f"--threshold must be in [0, 1], got {args.threshold}")
    threshold = THRESHOLD if args.threshold is None else args.threshold
    doc = rollout(tracker, args.task, args.init, word, threshold, args.starts == "snap",
                  args.stepping == "snap")
    if args.json:
        print(json.dumps(doc, indent=1))
        return 0
    print(f"task: {args.task!r}")
    if args.init is not None:
        print(f"init: {args.init!r}")
    d = doc["start"]
    print(f"decoded: task {d['task']} (p={d['task_p']:.3f}; next {d['task_second'][0]} "
          f"p={d['task_second'][1]:.3f}), start state {d['state']} (p={d['state_p']:.3f}; next "
          f"{d['state_second'][0]} p={d['state_second'][1]:.3f})"
          + ("; snapped to the verified start" if d["snapped"] else ""))
    print(f"events: ({', '.join(tracker.events)})")
    print(f"outputs: ({', '.join(tracker.labels)})")
    width = max(12, *(len(",".join(s["events"])) for s in doc["steps"]))
    for t, s in enumerate(doc["steps"]):
        ev = "(start)" if t == 0 else (",".join(s["events"]) or "-")
        vec = "[" + ", ".join(f"{x:.3f}" for x in s["outputs"].values()) + "]"
        desc = tracker.description(s["task"], s["state"])
        print(f"t={t:<2} {ev:<{width}} {vec}  {s['task']} / {s['state']}: {desc}")
    return 0
