"""``clare pipeline TASK_FILES... -o RUN_DIR [--budget SECONDS]``: check and compile, distil,
verify, and write a report.

Stages and what they leave in RUN_DIR:

1. **compile**: every task file checked (diagnostics printed; an error stops the run, exit 1) and
   its automaton written to ``automata/NAME.json``;
2. **distill**: ``clare.distill`` trains one tracker for the family into ``model/`` (its own
   checkpoint resumes an interrupted run; embeddings are cached by the encoder);
3. **verify**: ``clare.verify`` checks the tracker against every automaton -> ``certificate.json``;
4. **report**: ``report.html`` (self-contained) and ``report.md`` (+ ``report_files/``).

Stage caching: ``stages.json`` records each finished stage under a key (the automata's content
hashes, the encoder, the seed and the stage's parameters; for verify also the model's hash). A
re-run with the same key reuses the stage; ``--force`` redoes everything. Exit 0 when every
check passes, 1 when a task file has errors or a counterexample is found, 2 on bad usage.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import time
from pathlib import Path
from typing import Any

from clare.errors import UsageError

HELP = "check, compile, distil and verify, and write a report"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("tasks", nargs="+", metavar="TASK_FILE", help="task files of one family")
    parser.add_argument("-o", "--out", required=True, metavar="RUN_DIR", help="run directory")
    parser.add_argument("--budget", type=float, default=300.0,
                        help="training wall-clock budget in seconds (default 300)")
    parser.add_argument("--max-steps", type=int, default=20000,
                        help="most training steps (default 20000)")
    parser.add_argument("--walks", type=int, default=1000,
                        help="training walks per automaton (default 1000)")
    parser.add_argument("--refine-rounds", type=int, default=4,
                        help="counterexample-guided refinement rounds (default 4; 0: off)")
    parser.add_argument("--seed", type=int, default=0, help="seed of every stage (default 0)")
    parser.add_argument("--encoder", default=None,
                        help="sentence encoder (default all-MiniLM-L6-v2, offline)")
    parser.add_argument("--depth", type=int, default=6, help="exhaustive depth (default 6)")
    parser.add_argument("--epsilon", type=float, default=1e-4,
                        help="statistical epsilon (default 1e-4)")
    parser.add_argument("--delta", type=float, default=1e-3, help="statistical delta (1e-3)")
    parser.add_argument("--robustness-steps", type=int, default=10_000,
                        help="long-run length (default 10000; 0 skips)")
    parser.add_argument("--extract", action="store_true", help="also run L* extraction")
    parser.add_argument("--threads", type=int, default=1,
                        help="torch threads of the verify stage (default 1, as `clare verify`)")
    parser.add_argument("--force", action="store_true", help="redo every stage")


def _key(*parts: Any) -> str:
    return hashlib.sha256(json.dumps(parts, sort_keys=True, default=str).encode()).hexdigest()


def _refine_details(meta: dict[str, Any]) -> str:
    """One line on the counterexample-guided refinement rounds recorded in the model."""
    ref = meta.get("refine")
    if not ref:
        return ""
    counts = " -> ".join(str(r["failing_words"]) for r in ref["rounds"])
    return (f"; refinement: failing words per round {counts}, {ref['added_walks']} walks added"
            f" ({'none left' if ref['passed'] else 'some left'})")


def run(args: argparse.Namespace) -> int:
    from clare.automata.canonical import content_hash
    from clare.automata.io_json import dump
    from clare.dsl import check_file

    if args.budget <= 0 or args.max_steps < 1 or args.walks < 1 or args.threads < 1:
        raise UsageError("--budget must be > 0, --max-steps, --walks and --threads >= 1")
    from clare.outputs import check_writable, write_text

    out = Path(args.out)
    stages_path = out / "stages.json"
    if out.exists() and not out.is_dir():
        raise UsageError(f"{out} is a file, not a folder", hint="give --out a folder")
    check_writable(stages_path, what="pipeline record")
    out.mkdir(parents=True, exist_ok=True)
    done: dict[str, Any] = {}
    if stages_path.is_file() and not args.force:
        try:
            done = json.loads(stages_path.read_text(encoding="utf-8"))
        except (ValueError, RecursionError):  # not JSON, not UTF-8: start afresh
            done = {}
        if not isinstance(done, dict):
            done = {}
    log: list[dict[str, Any]] = []

    def save() -> None:
        write_text(stages_path, json.dumps(done, indent=2) + "\n", what="pipeline record")

    # 1. compile ---------------------------------------------------------------------------
    t0 = time.perf_counter()
    automata, failed = [], False
    for path in args.tasks:
        if not Path(path).is_file():
            raise UsageError(f"{path}: no such task file")
        result = check_file(path)
        for d in result.diagnostics:
            if d.severity != "info":
                print(d.format())
        if result.automaton is None:
            failed = True
        else:
            automata.append(result.automaton)
    if failed:
        print("clare pipeline: task files have errors; nothing was trained")
        return 1
    names = [a.name for a in automata]
    if len(set(names)) != len(names):
        raise UsageError(f"two task files have the same name: {names}")
    (out / "automata").mkdir(exist_ok=True)
    for a in automata:
        dump(a, out / "automata" / f"{a.name}.json")
    hashes = [content_hash(a) for a in automata]
    log.append({"stage": "compile", "status": "done", "seconds": time.perf_counter() - t0,
                "details": ", ".join(f"{a.name} ({a.num_states} states)" for a in automata)})
    print(f"compile: {len(automata)} automata")

    # 2. distill ---------------------------------------------------------------------------
    from clare.distill.tracker import Tracker

    model_dir = out / "model"
    # the same paraphrase sets `clare distill` uses (<tasks>/../paraphrases/<stem>.toml)
    from clare.distill.paraphrases import find_file
    from clare.distill.paraphrases import load as load_paraphrases

    sources = [find_file(path) for path in args.tasks]
    paraphrases = [load_paraphrases(a, src) for a, src in zip(automata, sources, strict=True)]
    sources_digest = [hashlib.sha256(src.read_bytes()).hexdigest() if src else None
                      for src in sources]
    from clare.distill.dataset import DataConfig
    from clare.distill.hold import RECIPE
    from clare.distill.refine import RefineConfig
    from clare.distill.train import TrainConfig
    from clare.distill.walks import WalkConfig

    # issue 12: dwell walks and engine sentences (clare.distill.hold.RECIPE)
    data = DataConfig(walks=WalkConfig(walks=args.walks), **RECIPE)
    train = TrainConfig(seed=args.seed, budget=args.budget, max_steps=args.max_steps)
    refine = RefineConfig(rounds=args.refine_rounds) if args.refine_rounds > 0 else None
    # the key holds the configs themselves, so a change of clare's defaults retrains too
    distill_key = _key("distill", hashes, args.encoder, sources_digest, "walks/2",
                       data.to_dict(), train.to_dict(), refine and refine.to_dict())
    t0 = time.perf_counter()
    if done.get("distill", {}).get("key") == distill_key and (model_dir / "model.json").is_file():
        tracker = Tracker.load(model_dir)
        status = "cached"
    else:
        from clare.distill.runner import distill

        print(f"distill: training for at most {args.budget:g} s ...")
        result = distill(automata, model_dir, encoder=args.encoder, paraphrases=paraphrases,
                         data=data, train=train, refine=refine, sources=list(args.tasks),
                         log=lambda m: print(f"  {m}"),
                         # a finished model of other settings is replaced; an interrupted
                         # run of these settings resumes from its checkpoint
                         restart="distill" in done)
        tracker = result.tracker
        status = "done"
        done["distill"] = {"key": distill_key, "seconds": time.perf_counter() - t0}
        done.pop("verify", None)
        save()
    final = tracker.meta.get("metrics", {}).get("final", {}).get("val", {})
    log.append({"stage": "distill", "status": status,
                "seconds": done["distill"]["seconds"] if status == "cached"
                else time.perf_counter() - t0,
                "details": f"{tracker.meta.get('metrics', {}).get('steps')} steps, val state "
                f"accuracy {final.get('state_acc', float('nan')):.4f}, walk accuracy "
                f"{final.get('walk_acc', float('nan')):.4f}{_refine_details(tracker.meta)}"})
    print(f"distill: {status}")

    # 3. verify ----------------------------------------------------------------------------
    from clare.threads import torch_threads
    from clare.verify import certificate
    from clare.verify.suite import SuiteConfig
    from clare.verify.verify_model import verify_tracker

    config = SuiteConfig(depth=args.depth or None, epsilon=args.epsilon or None,
                         delta=args.delta, extract=args.extract,
                         robustness_steps=args.robustness_steps or None, seed=args.seed)
    # NL initialisation is checked on the held-out sentences of every state (never trained on)
    heldout = {a.name: {name: list(texts) for name, texts in p.states_heldout.items() if texts}
               for a, p in zip(automata, paraphrases, strict=True)}
    heldout = {k: v for k, v in heldout.items() if v}
    verify_key = _key("verify", distill_key, certificate.model_hash(model_dir),
                      config.__dict__, heldout)
    cert_path = out / "certificate.json"
    t0 = time.perf_counter()
    if done.get("verify", {}).get("key") == verify_key and cert_path.is_file():
        bundle = certificate.read(cert_path)
        status = "cached"
    else:
        print("verify: checking ...")
        with torch_threads(args.threads):
            bundle, extracted = verify_tracker(tracker, model_dir, config,
                                               sentences_by_task=heldout or None)
        certificate.write(bundle, cert_path)
        for name, x in extracted.items():
            (out / "extracted").mkdir(exist_ok=True)
            dump(x.automaton, out / "extracted" / f"{name}.json")
        status = "done"
        done["verify"] = {"key": verify_key, "seconds": time.perf_counter() - t0}
        save()
    log.append({"stage": "verify", "status": status,
                "seconds": done["verify"]["seconds"] if status == "cached"
                else time.perf_counter() - t0,
                "details": "passed" if bundle["passed"] else "counterexample found"})
    print(certificate.summary(bundle))

    # 4. report ----------------------------------------------------------------------------
    import numpy as np

    from clare.verify import report
    from clare.verify.pair import Pair
    from clare.verify.rollout import rollout
    from clare.verify.tracker import TrackerSUL
    from clare.verify.walks import WalkSampler

    t0 = time.perf_counter()
    rollouts: dict[str, list] = {}
    for a in automata:
        pair = Pair(a, TrackerSUL(tracker, a))
        words, lengths = WalkSampler(pair, noise=0.0).sample(
            1, 12, np.random.default_rng(args.seed), a.initial, min_length=12)
        rows = [("A coverage walk from the initial state", rollout(pair, words, None,
                                                                    lengths).table(0))]
        for cert in bundle["certificates"]:
            if cert["automaton"]["name"] != a.name:
                continue
            for c in cert["checks"]:
                if c.get("counterexample"):
                    from clare.verify.counterexample import Counterexample

                    cex = Counterexample.from_dict(c["counterexample"])
                    r = rollout(pair, [list(cex.word)], cex.start)
                    rows.append((f"Counterexample of the {c['method']} check", r.table(0)))
        rollouts[a.name] = rows
    log.append({"stage": "report", "status": "done", "seconds": time.perf_counter() - t0})
    html_path, md_path = report.write(
        out, automata, bundle, rollouts, tracker.meta.get("history", []), log,
        title="clare pipeline: " + ", ".join(names),
    )
    print(f"report: {html_path} and {md_path}")
    return 0 if bundle["passed"] else 1
