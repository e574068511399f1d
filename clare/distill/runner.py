"""``distill``: automata in, a model directory out (the library side of ``clare distill``).

Builds the dataset (:mod:`.dataset`), trains (:mod:`.train`, resuming from ``OUT/checkpoint`` when
it holds the same run), writes ``OUT/model.safetensors`` + ``OUT/model.json``
(:mod:`.checkpoint`) and returns the loaded :class:`~clare.distill.tracker.Tracker`.
"""

from __future__ import annotations

import shutil
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import torch
from torch import nn

import clare
from clare.automata.automaton import Automaton
from clare.distill import dataset as ds_mod
from clare.distill.checkpoint import describe_family, save_model
from clare.distill.encoders import Encoder, get_encoder
from clare.distill.paraphrases import ParaphraseSet
from clare.distill.refine import RefineConfig
from clare.distill.refine import refine as refine_loop
from clare.distill.tracker import Tracker
from clare.distill.train import (
    Run,
    TrainConfig,
    Trainer,
    aux_description,
    determinism,
    load_checkpoint,
)
from clare.threads import torch_threads


@dataclass
class DistillResult:
    tracker: Tracker
    metrics: dict[str, Any]
    run: Run
    resumed: bool
    dataset: ds_mod.Dataset


def model_meta(trainer: Trainer, enc: Encoder, train: TrainConfig,
               sources: Sequence[str | None] | None = None) -> dict[str, Any]:
    """The metadata a model directory needs to load as a :class:`Tracker` (versions, encoder,
    family, automata, configs, data, seed, auxiliary pathway), for :func:`save_model`."""
    dataset = trainer.ds
    srcs = list(sources) if sources is not None else [None] * len(dataset.automata)
    return {
        "clare_version": clare.__version__,
        "torch_version": torch.__version__,
        "encoder": {"id": enc.id, "dim": enc.dim},
        "family": {"events": list(dataset.info.events), "states": list(dataset.info.states),
                   "tasks": list(dataset.info.tasks)},
        "automata": describe_family(list(dataset.automata), srcs),
        "model": trainer.model_config.to_dict(),
        "train": train.to_dict(),
        "data": dataset.summary(),
        "seed": train.seed,
        "aux": aux_description(trainer.aux),
    }


def distill(
    automata: Sequence[Automaton],
    out_dir: str | Path,
    *,
    encoder: str | Encoder | None = None,
    data: ds_mod.DataConfig | None = None,
    train: TrainConfig | None = None,
    paraphrases: Sequence[ParaphraseSet] | None = None,
    sources: Sequence[str | None] | None = None,
    aux: nn.Module | None = None,
    restart: bool = False,
    refine: RefineConfig | None = None,
    progress: bool | None = None,
    cache_dir: str | Path | None = None,
    on_eval: Callable[[dict], None] | None = None,
    log: Callable[[str], None] | None = None,
    rejects: Sequence[tuple[str, tuple[str, ...]]] = (),
) -> DistillResult:
    """Distil ``automata`` (one family) into a tracker saved in ``out_dir``.

    With ``refine`` (rounds > 0), the first fit stops after ``refine.fit_patience`` perfect
    evaluations (at most ``train.patience``) or at ``refine.fit_budget`` of ``train.budget``
    (said in the log), and counterexample-guided refinement (:mod:`.refine`) the rest; its
    rounds are recorded in the metadata under ``refine``. ``rejects``: sentences to refuse
    (:func:`.dataset.build`)."""
    out = Path(out_dir)
    train = train or TrainConfig()
    data = data or ds_mod.DataConfig()
    say = log or (lambda _msg: None)
    enc = encoder if isinstance(encoder, Encoder) else get_encoder(encoder, cache_dir=cache_dir)
    t0 = time.perf_counter()
    with torch_threads(train.threads):
        dataset = ds_mod.build(automata, enc, data, seed=train.seed, paraphrases=paraphrases,
                               rejects=rejects)
    t_data = time.perf_counter() - t0
    sizes = {k: len(v) for k, v in dataset.splits.items()}
    say(f"dataset: {sizes} walks, {len(dataset.texts)} sentences ({enc.id}, d={enc.dim}) "
        f"in {t_data:.1f}s")
    for c in dataset.coverage:
        say(f"coverage {c.name}: state x class {c.classes_covered}/{c.classes_total}, "
            f"state x successor {c.successors_covered}/{c.successors_total}")
    refining = refine is not None and refine.rounds > 0
    t_train = time.perf_counter()
    first = train
    if refining:  # converge sooner: refinement does the rest
        first = replace(train, patience=min(train.patience, refine.fit_patience))
        if train.budget is not None:
            first = replace(first, budget=refine.fit_budget * train.budget)
        say(f"first fit before refinement: patience {first.patience} (not {train.patience}), "
            f"budget {first.budget if first.budget is None else round(first.budget, 1)} s")
    trainer = Trainer(dataset, first, aux=aux)
    ckpt = out / "checkpoint"
    if restart and ckpt.exists():
        shutil.rmtree(ckpt)
    resumed = load_checkpoint(trainer, ckpt)
    if resumed:
        say(f"resuming from {ckpt} at step {trainer.run.step}")
    run = trainer.fit(ckpt, progress=progress, on_eval=on_eval)
    meta = model_meta(trainer, enc, train, sources)
    refined = None
    if refining:
        deadline = None if train.budget is None else t_train + train.budget
        with determinism(train.threads):
            refined = refine_loop(trainer, lambda net: Tracker(net, dict(meta), enc), refine,
                                  deadline, seed=train.seed, log=say)
        run = trainer.run
    with determinism(train.threads):
        final = trainer.evaluate_all()
    say(f"stopped ({run.stopped}) after {run.step} steps, {run.seconds:.1f}s; "
        f"best step {run.best_step}")
    metrics = {
        "final": final,
        "steps": run.step,
        "best_step": run.best_step,
        "train_seconds": round(run.seconds, 3),
        "steps_per_second": round(run.step / run.seconds, 2) if run.seconds > 0 else None,
        "dataset_seconds": round(t_data, 3),
        "stopped": run.stopped,
    }
    meta.update({"metrics": metrics, "history": run.history, "refine": refined})
    save_model(out, trainer.net.state_dict(), meta)
    tracker = Tracker(trainer.net, meta, enc)
    return DistillResult(tracker, metrics, run, resumed, dataset)
