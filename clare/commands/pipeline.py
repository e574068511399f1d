"""``clare pipeline TASK_FILES... -o RUN_DIR [--budget SECONDS]``: check and compile, distil,
verify, and write a report.

Stages (one function each, typed values between them) and what they leave in RUN_DIR:

1. **compile** (:func:`compile_stage`): every task file checked (diagnostics printed; an error
   stops the run, exit 1) and its automaton written to ``automata/NAME.json``;
2. **distill** (:func:`distill_stage`): ``clare.distill`` trains one tracker for the family into
   ``model/`` (its own checkpoint resumes an interrupted run; embeddings are cached by the
   encoder);
3. **verify** (:func:`verify_stage`): ``clare.verify`` checks the tracker against every
   automaton -> ``certificate.json``;
4. **report** (:func:`report_stage`): ``report.html`` (self-contained) and ``report.md``
   (+ ``report_files/``).

Stage caching: ``stages.json`` records each finished stage under a key derived from its inputs:
the automata's content hashes, the paraphrase files' hashes, the encoder, clare's version and the
stage's typed configs (for verify also the model's hash and the held-out sentences). A re-run
with the same key reuses the stage; ``--force`` redoes everything. The options and their defaults
are ``clare distill``'s and ``clare verify``'s (:mod:`clare.commands.options`). Exit 0 when every
check passes, 1 when a task file has errors or a counterexample is found, 2 on bad usage.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from clare.commands import options
from clare.errors import UsageError

if TYPE_CHECKING:  # the stages' types, imported lazily at run time (torch)
    from clare.automata.automaton import Automaton
    from clare.distill.dataset import DataConfig
    from clare.distill.paraphrases import ParaphraseSet
    from clare.distill.refine import RefineConfig
    from clare.distill.results import DistillMetrics
    from clare.distill.tracker import Tracker
    from clare.distill.train import TrainConfig
    from clare.verify.certificate import Bundle
    from clare.verify.report import StageRecord
    from clare.verify.settings import SuiteConfig

HELP = "check, compile, distil and verify, and write a report"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("tasks", nargs="+", metavar="TASK_FILE", help="task files of one family")
    options.add_out(parser, "RUN_DIR", "run directory", required=True)
    options.add_training(parser, lengths=False)
    options.add_verification(parser, lengths=False)
    options.add_starts(parser)
    options.add_stepping(parser)
    parser.add_argument("--force", action="store_true", help="redo every stage")


# -- typed values between the stages ---------------------------------------------------------


@dataclass(frozen=True)
class Settings:
    """What the stages run with (the command line, range-checked into typed configs)."""

    tasks: tuple[str, ...]
    out: Path
    encoder: str | None
    data: DataConfig
    train: TrainConfig
    refine: RefineConfig | None
    suite: SuiteConfig
    #: how sentence starts run and are checked (clare.distill.starts)
    starts: str
    #: how every step runs and is checked (clare.distill.stepping)
    stepping: str
    threads: int
    force: bool


@dataclass(frozen=True)
class Compiled:
    automata: tuple[Automaton, ...]
    hashes: tuple[str, ...]
    paraphrases: tuple[ParaphraseSet, ...]
    paraphrase_hashes: tuple[str | None, ...]


@dataclass(frozen=True)
class Distilled:
    tracker: Tracker
    metrics: DistillMetrics
    model_hash: str
    key: str


@dataclass(frozen=True)
class Verified:
    bundle: Bundle


class Record:
    """``stages.json``: each finished stage's key and seconds."""

    def __init__(self, path: Path, fresh: bool) -> None:
        self.path = path
        self.done: dict[str, Any] = {}
        if path.is_file() and not fresh:
            try:
                done = json.loads(path.read_text(encoding="utf-8"))
            except (ValueError, RecursionError):  # not JSON, not UTF-8: start afresh
                done = {}
            self.done = done if isinstance(done, dict) else {}

    def cached(self, stage: str, key: str) -> float | None:
        """The seconds a finished stage of this key took, or None."""
        entry = self.done.get(stage)
        if isinstance(entry, dict) and entry.get("key") == key:
            return float(entry.get("seconds", 0.0))
        return None

    def finish(self, stage: str, key: str, seconds: float, drop: tuple[str, ...] = ()) -> None:
        from clare.outputs import write_text

        self.done[stage] = {"key": key, "seconds": seconds}
        for d in drop:
            self.done.pop(d, None)
        write_text(self.path, json.dumps(self.done, indent=2) + "\n", what="pipeline record")


def stage_key(stage: str, **inputs: Any) -> str:
    """sha256 of a stage's name, clare's version and its inputs (configs as dicts, hashes)."""
    from clare import __version__

    doc = {"stage": stage, "clare": __version__, **inputs}
    return hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()


# -- the stages -------------------------------------------------------------------------------


def compile_stage(s: Settings) -> Compiled | None:
    """Check, compile and write every task file; None when any has errors (printed)."""
    from clare.automata.canonical import content_hash
    from clare.automata.io_json import dump
    from clare.distill.paraphrases import find_file
    from clare.distill.paraphrases import load as load_paraphrases
    from clare.dsl import check_file

    automata, failed = [], False
    for path in s.tasks:
        result = check_file(path)
        for d in result.diagnostics:
            if d.severity != "info":
                print(d.format())
        if result.automaton is None:
            failed = True
        else:
            automata.append(result.automaton)
    if failed:
        return None
    names = [a.name for a in automata]
    if len(set(names)) != len(names):
        raise UsageError(f"two task files have the same name: {names}")
    (s.out / "automata").mkdir(exist_ok=True)
    for a in automata:
        dump(a, s.out / "automata" / f"{a.name}.json")
    # the same paraphrase sets `clare distill` uses (<tasks>/../paraphrases/<stem>.toml)
    sources = [find_file(path) for path in s.tasks]
    return Compiled(
        automata=tuple(automata), hashes=tuple(content_hash(a) for a in automata),
        paraphrases=tuple(load_paraphrases(a, src)
                          for a, src in zip(automata, sources, strict=True)),
        paraphrase_hashes=tuple(hashlib.sha256(src.read_bytes()).hexdigest() if src else None
                                for src in sources),
    )


def distill_stage(s: Settings, c: Compiled, record: Record) -> tuple[Distilled, StageRecord]:
    """Train the family's tracker into ``model/`` (or reuse a finished one of the same key)."""
    from clare.distill.results import DistillMetrics
    from clare.distill.tracker import Tracker
    from clare.verify.certificate import model_hash
    from clare.verify.report import StageRecord

    model_dir = s.out / "model"
    key = stage_key("distill", automata=c.hashes, encoder=s.encoder,
                    paraphrases=c.paraphrase_hashes, data=s.data.to_dict(),
                    train=s.train.to_dict(), refine=s.refine and s.refine.to_dict())
    seconds = record.cached("distill", key)
    if seconds is not None and (model_dir / "model.json").is_file():
        tracker, status = Tracker.load(model_dir), "cached"
    else:
        from clare.distill.runner import distill

        print(f"distill: training for at most {s.train.budget:g} s ...")
        t0 = time.perf_counter()
        tracker = distill(c.automata, model_dir, encoder=s.encoder, paraphrases=c.paraphrases,
                          data=s.data, train=s.train, refine=s.refine, sources=list(s.tasks),
                          log=lambda m: print(f"  {m}"),
                          # a finished model of other settings is replaced; an interrupted
                          # run of these settings resumes from its checkpoint
                          restart="distill" in record.done).tracker
        seconds, status = time.perf_counter() - t0, "done"
        record.finish("distill", key, seconds, drop=("verify",))
    print(f"distill: {status}")
    # model.json (the model's metadata) is the file boundary: read once, into typed metrics
    metrics = DistillMetrics.from_meta(tracker.meta)
    return (Distilled(tracker, metrics, model_hash(model_dir), key),
            StageRecord("distill", status, seconds, metrics.describe()))


def verify_stage(s: Settings, c: Compiled, d: Distilled,
                 record: Record) -> tuple[Verified, StageRecord]:
    """Check the tracker against every automaton -> ``certificate.json`` (or reuse it)."""
    from clare.automata.io_json import dump
    from clare.threads import torch_threads
    from clare.verify import certificate
    from clare.verify.report import StageRecord
    from clare.verify.verify_model import verify_tracker

    # NL initialisation is checked on the held-out sentences of every state (never trained on)
    heldout = {a.name: {name: list(texts) for name, texts in p.states_heldout.items() if texts}
               for a, p in zip(c.automata, c.paraphrases, strict=True)}
    heldout = {k: v for k, v in heldout.items() if v}
    key = stage_key("verify", distill=d.key, model=d.model_hash, suite=s.suite.to_dict(),
                    heldout=heldout, starts=s.starts, stepping=s.stepping)
    cert_path = s.out / "certificate.json"
    seconds = record.cached("verify", key)
    if seconds is not None and cert_path.is_file():
        bundle, status = certificate.load(cert_path), "cached"
    else:
        print("verify: checking ...")
        t0 = time.perf_counter()
        with torch_threads(s.threads):
            bundle, extracted = verify_tracker(d.tracker, s.out / "model", s.suite,
                                               sentences_by_task=heldout or None,
                                               model=d.model_hash, starts=s.starts,
                                               stepping=s.stepping)
        certificate.write(bundle, cert_path)
        for name, x in extracted.items():
            (s.out / "extracted").mkdir(exist_ok=True)
            dump(x.automaton, s.out / "extracted" / f"{name}.json")
        seconds, status = time.perf_counter() - t0, "done"
        record.finish("verify", key, seconds)
    return Verified(bundle), StageRecord(
        "verify", status, seconds, "passed" if bundle.passed else "counterexample found")


def rollouts(c: Compiled, d: Distilled, v: Verified, seed: int,
             starts: str, stepping: str) -> dict[str, list]:
    """The report's rollout tables per automaton: a coverage walk from the initial state, and
    every counterexample of the certificate replayed on the tracker."""
    import numpy as np

    from clare.verify.pair import Pair
    from clare.verify.rollout import rollout
    from clare.verify.tracker import TrackerSUL
    from clare.verify.walks import WalkSampler

    certs = {cert.automaton.name: cert for cert in v.bundle.certificates}
    tables: dict[str, list] = {}
    for a in c.automata:
        pair = Pair(a, TrackerSUL(d.tracker, a, snap=starts == "snap",
                                  step_snap=stepping == "snap"))
        words, lengths = WalkSampler(pair, noise=0.0).sample(
            1, 12, np.random.default_rng(seed), a.initial, min_length=12)
        rows = [("A coverage walk from the initial state",
                 rollout(pair, words, None, lengths).table(0))]
        cert = certs.get(a.name)
        for check in cert.checks if cert is not None else ():
            cex = check.counterexample
            if cex is not None:
                rows.append((f"Counterexample of the {check.method} check",
                             rollout(pair, [list(cex.word)], cex.start).table(0)))
        tables[a.name] = rows
    return tables


def report_stage(s: Settings, c: Compiled, d: Distilled, v: Verified,
                 stages: list[StageRecord]) -> tuple[Path, Path]:
    """``report.html`` and ``report.md``."""
    from clare.verify import report

    t0 = time.perf_counter()
    tables = rollouts(c, d, v, s.train.seed, s.starts, s.stepping)
    stages.append(report.StageRecord("report", "done", time.perf_counter() - t0))
    return report.write(s.out, c.automata, v.bundle, tables, d.metrics.history, stages,
                        title="clare pipeline: " + ", ".join(a.name for a in c.automata))


# -- the command ------------------------------------------------------------------------------


def settings(args: argparse.Namespace) -> Settings:
    """The command line as :class:`Settings` (bad values: :class:`UsageError`)."""
    from clare.outputs import check_writable

    data, train, refine = options.training_configs(args)
    suite = options.suite_config(args)
    for path in args.tasks:
        if not Path(path).is_file():
            raise UsageError(f"{path}: no such task file")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise UsageError(f"{out} is a file, not a folder", hint="give --out a folder")
    check_writable(out / "stages.json", what="pipeline record")
    return Settings(tuple(args.tasks), out, args.encoder, data, train, refine, suite,
                    args.starts, args.stepping, args.threads, args.force)


def run(args: argparse.Namespace) -> int:
    from clare.verify import certificate
    from clare.verify.report import StageRecord

    s = settings(args)
    s.out.mkdir(parents=True, exist_ok=True)
    record = Record(s.out / "stages.json", fresh=s.force)

    t0 = time.perf_counter()
    compiled = compile_stage(s)
    if compiled is None:
        print("clare pipeline: task files have errors; nothing was trained")
        return 1
    stages = [StageRecord("compile", "done", time.perf_counter() - t0, ", ".join(
        f"{a.name} ({a.num_states} states)" for a in compiled.automata))]
    print(f"compile: {len(compiled.automata)} automata")
    distilled, done = distill_stage(s, compiled, record)
    stages.append(done)
    verified, done = verify_stage(s, compiled, distilled, record)
    stages.append(done)
    print(certificate.summary(verified.bundle))
    html_path, md_path = report_stage(s, compiled, distilled, verified, stages)
    print(f"report: {html_path} and {md_path}")
    return 0 if verified.bundle.passed else 1
