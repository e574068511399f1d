"""NL initialisation and task identification on unseen phrasing, and the dynamics after it.

    python benchmarks/distill_engine.py MODEL_DIR TASK_FILES... [--fresh FILE.jsonl]
        [--heldout-n 100] [--seed 0] [--robots 20] [--threshold 0.6]
        [--refusal-set FILE.jsonl] [--refusals-only]

Two test sets per family: the sentence engine's held-out split (by lexicon and template, seed
``--seed``: the split the model's training sentences were cut from when it was trained with
``clare distill --sentences``) and a hand-written ``--fresh`` JSONL set. Per set it reports:

- task identification: each whole-task sentence, h0 = 0 (decoded task at the start step);
- start state: each sub-task sentence with the task's own ``TASK`` sentence (as the issue's
  measurement did), right when the start step decodes the sentence's state (and task);
- after a right start, ``--robots`` continuations of 3 and of 100 random steps per sentence
  (alphabet classes uniformly, half the steps dwelling; unread events fair coins), a robot
  follows when its decoded state equals the DFA's at every step; with the sentence's own
  hidden state and raw steps (``raw``), snapped starts (``Tracker.reset(snap=True)``: the
  decoded state's canonical start) and raw steps (``snap``), and snapped starts and steps
  (``snapsteps``, ``Tracker``'s default: clare.distill.stepping);
- refusals at ``--threshold`` on the set (false refusals) and on sentences that match no task or
  two tasks equally (wanted refusals): the short lists below, the engine's held-out refusal
  sentences, and each ``--refusal-set`` file (``--refusals-only``: only these).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from clare.distill import sentences as engine  # noqa: E402
from clare.distill.tracker import StartRefused, Tracker  # noqa: E402
from clare.distill.walks import Sampler  # noqa: E402
from clare.dsl import load_task  # noqa: E402

NO_TASK = [
    "Bake a chocolate cake for the party.", "Water the plants in the greenhouse.",
    "Write a short report about the weather.", "Play some relaxing music.",
    "Count the chairs in the meeting room.", "Team, sort the parcels by weight.",
    "Units, paint the fence white.", "All robots, dance to the song.",
    "Summarise yesterday's news.", "Translate this letter into French.",
]
TWO_TASKS = {
    "ctf": ["Find the flag and then either bring it home or defend it, your choice.",
            "Team, locate the flag; bring it back to base or guard it, whichever."],
    "four_flags": ["Find the red or the blue flag, take it to the switch, then go to the goal.",
                   "Fetch the green flag or the purple flag, carry it to the switch, then the "
                   "goal."],
}


def _dfa_follow(tracker: Tracker, automaton, ctx: torch.Tensor, h: torch.Tensor, q0: int,  # noqa: ANN001
                steps: int, rng: np.random.Generator, step_snap: bool = False) -> np.ndarray:
    """Per row: did the tracker decode the DFA's state at every one of ``steps`` steps?
    Each step: with probability 1/2 a class that loops on the current state (dwell), else a
    uniform class; a random minterm of it; unread events fair coins half the time."""
    s = Sampler(automaton, tracker.events)
    n, C = h.shape[0], automaton.alphabet.size
    q = np.full(n, q0)
    ok = np.ones(n, dtype=bool)
    to_fam = np.array([tracker.states.index(st.name) for st in automaton.states])
    minterm_of = [np.asarray(m) for m in s.minterms]
    nbits = len(s.read_pos)
    for _ in range(steps):
        c = rng.integers(C, size=n)
        dwell = rng.random(n) < 0.5
        for st in np.unique(q):
            loops = s.loops[st]
            rows = np.flatnonzero((q == st) & dwell)
            if len(loops) and len(rows):
                c[rows] = rng.choice(loops, size=len(rows))
        m = np.array([minterm_of[k][rng.integers(len(minterm_of[k]))] for k in c])
        ev = np.zeros((n, len(tracker.events)), dtype=bool)
        noisy = rng.random(n) >= 0.5
        free = np.flatnonzero(s.free)
        ev[np.ix_(noisy, free)] = rng.random((int(noisy.sum()), len(free))) < 0.5
        ev[:, s.read_pos] = ((m[:, None] >> np.arange(nbits)) & 1).astype(bool)
        q = s.table[q, c]
        h = tracker.advance(h, ev, ctx)
        if step_snap:
            h = tracker.snap_hidden(h, tracker.tasks.index(automaton.name))
        ok &= tracker.outputs(h).state.numpy() == to_fam[q]
    return ok


def measure(tracker: Tracker, automata, records, robots: int, threshold: float,  # noqa: ANN001
            seed: int) -> dict:
    by_name = {a.name: a for a in automata}
    rng = np.random.default_rng(seed)
    out: dict = {"task": {}, "state": {}, "follow": {}, "refused": 0, "sentences": 0}
    # task identification
    for task in by_name:
        texts = [r.text for r in records if r.task == task and r.state is None]
        if not texts:
            continue
        tracker.reset(texts, None, len(texts), snap=False)  # the decisions, not a start
        d = tracker.decisions
        out["task"][task] = [sum(x.task == task for x in d), len(d)]
        out["refused"] += sum(x.task_confidence < threshold for x in d)
        out["sentences"] += len(d)
        acc = [x for x in d if x.task_confidence >= threshold]
        out.setdefault("task_accepted", {})[task] = [sum(x.task == task for x in acc), len(acc)]
    # start state, then continuations
    groups: dict[tuple[str, str], list[str]] = defaultdict(list)
    for r in records:
        if r.state is not None:
            groups[(r.task, r.state)].append(r.text)
    for (task, state), texts in sorted(groups.items()):
        a = by_name[task]
        own = a.task
        tracker.reset(own, texts, len(texts), snap=False)
        d = tracker.decisions
        right = [x.state == state and x.task == task for x in d]
        out["state"][f"{task}.{state}"] = [sum(right), len(d)]
        out["refused"] += sum(min(x.task_confidence, x.state_confidence) < threshold for x in d)
        out["sentences"] += len(d)
        acc = [r for x, r in zip(d, right, strict=True)
               if min(x.task_confidence, x.state_confidence) >= threshold]
        out.setdefault("state_accepted", {})[f"{task}.{state}"] = [sum(acc), len(acc)]
        ok_texts = [t for t, r in zip(texts, right, strict=True) if r]
        if not ok_texts:
            continue
        q0 = [s.name for s in a.states].index(state)
        row = {}
        # raw start and steps; snapped start, raw steps; both snapped (Tracker's default)
        for mode, snap, step_snap in (("raw", False, False), ("snap", True, False),
                                      ("snapsteps", True, True)):
            rep = [t for t in ok_texts for _ in range(robots)]
            tracker.reset(own, rep, len(rep), snap=snap)
            ctx, h = tracker._ctx, tracker._h  # noqa: SLF001 - the batched low-level state
            for steps in (3, 100):
                ok = _dfa_follow(tracker, a, ctx, h.clone(), q0, steps, rng, step_snap)
                row[f"{mode}_{steps}"] = [int(ok.sum()), len(ok)]
        out["follow"][f"{task}.{state}"] = row
    return out


def refusal_sets(family: str, held: list, files: list[str]) -> dict[str, list[str]]:
    """The sentences a tracker should refuse, by set: the benchmark's own short lists, the
    engine's held-out off-topic and two-task sentences (cut by lexicon and template from the
    ones ``--refusals`` trains on), and each ``--refusal-set`` file's lines of this family
    (``{"family", "kind": "no_task" | "two_tasks", "text"}``)."""
    sets = {"no_task (benchmark list)": NO_TASK,
            "two_tasks (benchmark list)": TWO_TASKS.get(family, []),
            "no_task (engine held-out)": [r.text for r in held if r.task == engine.NONE],
            "two_tasks (engine held-out)": [r.text for r in held if "|" in r.task]}
    for f in files:
        rows = [json.loads(line) for line in Path(f).read_text().splitlines() if line.strip()]
        for kind in ("no_task", "two_tasks"):
            sets[f"{kind} ({Path(f).name})"] = [r["text"] for r in rows
                                                if r["family"] == family and r["kind"] == kind]
    return sets


def refusals(tracker: Tracker, sets: dict[str, list[str]], threshold: float) -> dict:
    """Per set, [refused, sentences] at ``threshold`` (a whole-task start, h0 = 0)."""
    res = {}
    for name, texts in sets.items():
        n = 0
        for t in texts:
            try:
                tracker.reset(t, None, 1, threshold=threshold)
            except StartRefused:
                n += 1
        res[name] = [n, len(texts)]
    return res


def pct(x: list[int]) -> str:
    return f"{x[0]}/{x[1]} ({100 * x[0] / max(x[1], 1):.2f}%)"


def report(name: str, m: dict) -> None:
    print(f"== {name}")
    for k, v in m["task"].items():
        print(f"  task id {k}: {pct(v)}")
    tot = [sum(v[0] for v in m["task"].values()), sum(v[1] for v in m["task"].values())]
    print(f"  task id overall: {pct(tot)}")
    for k, v in m["state"].items():
        f = m["follow"].get(k, {})
        cols = "  ".join(f"{c} {pct(f[c])}" for c in sorted(f))
        print(f"  start {k}: {pct(v)}   follow: {cols}")
    tot = [sum(v[0] for v in m["state"].values()), sum(v[1] for v in m["state"].values())]
    print(f"  start overall: {pct(tot)}")
    for c in ("raw_3", "raw_100", "snap_3", "snap_100", "snapsteps_3", "snapsteps_100"):
        s = [sum(f[c][0] for f in m["follow"].values() if c in f),
             sum(f[c][1] for f in m["follow"].values() if c in f)]
        print(f"  follow {c}: {pct(s)}")
    print(f"  refused at threshold: {m['refused']}/{m['sentences']}")
    for key in ("task_accepted", "state_accepted"):
        v = m.get(key, {})
        tot = [sum(x[0] for x in v.values()), sum(x[1] for x in v.values())]
        print(f"  {key.replace('_', ' ')} (right / not refused): {pct(tot)}; "
              + ", ".join(f"{k} {pct(x)}" for k, x in v.items()))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("model")
    ap.add_argument("tasks", nargs="+")
    ap.add_argument("--fresh", action="append", default=[])
    ap.add_argument("--family", default=None, help="ctf or four_flags (for the refusal set)")
    ap.add_argument("--heldout-n", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--robots", type=int, default=20)
    ap.add_argument("--threshold", type=float, default=0.6)
    ap.add_argument("--refusal-set", action="append", default=[], metavar="FILE",
                    help="JSONL of sentences to refuse (family, kind, text), e.g. "
                    "benchmarks/data/fresh_refusals.jsonl")
    ap.add_argument("--refusals-only", action="store_true",
                    help="measure only the wanted refusals")
    ap.add_argument("--json", default=None, help="write the figures to this file")
    args = ap.parse_args()
    torch.set_num_threads(1)
    tracker = Tracker.load(args.model)
    automata = [load_task(f) for f in args.tasks]
    family = args.family or ("four_flags" if len(automata) == 4 else "ctf")
    sets = {}
    held = engine.generate_family(automata, 0, args.heldout_n, seed=args.seed)
    sets["engine heldout (lexicon+template)"] = held
    for f in args.fresh:
        sets[f"fresh {Path(f).name}"] = [r for r in engine.load_jsonl(f)
                                         if r.task in {a.name for a in automata}]
    doc = {}
    for name, recs in ({} if args.refusals_only else sets).items():
        doc[name] = measure(tracker, automata, recs, args.robots, args.threshold, args.seed)
        report(name, doc[name])
    doc["refusals"] = refusals(tracker, refusal_sets(family, held, args.refusal_set),
                               args.threshold)
    print(f"== wanted refusals at {args.threshold}: " + ", ".join(
        f"{k} {pct(v)}" for k, v in doc["refusals"].items()))
    if args.json:
        Path(args.json).write_text(json.dumps(doc, indent=1))


if __name__ == "__main__":
    main()
