"""Counterexample-guided refinement (clare.distill.refine) and the bug it pins: trackers that were
100% on held-out walks still failed the verifier's words (long runs of one event vector, many
events at once), because the training walks never showed them."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch

from clare.distill import dataset as ds_mod
from clare.distill.encoders import HashingEncoder
from clare.distill.refine import RefineConfig, failure_walks, find_failures, refine, stretch
from clare.distill.tracker import Tracker
from clare.distill.train import TrainConfig, Trainer
from clare.distill.walks import WalkConfig

from .conftest import task


def _meta(ds, trainer):
    from clare.distill.checkpoint import describe_family

    return {"family": {"events": list(ds.info.events), "states": list(ds.info.states),
                       "tasks": list(ds.info.tasks)},
            "automata": describe_family(list(ds.automata), [None] * len(ds.automata)),
            "train": trainer.config.to_dict(), "model": trainer.model_config.to_dict()}


@pytest.fixture(scope="module")
def blue_trainer():
    """four_flags_blue (the task whose certificate failed), under-trained on the *old* walk
    distribution: short walks, no runs, no long words, no verifier-style moves."""
    old = WalkConfig(walks=150, max_length=10, runs=0.0, long=0.0, spread=0.0)
    ds = ds_mod.build([task("four_flags_blue")], HashingEncoder(32),
                      ds_mod.DataConfig(walks=old, val_walks=30), seed=0, paraphrases=None)
    trainer = Trainer(ds, TrainConfig(batch_size=32, decoder_hidden=32, eval_every=50,
                                      max_steps=150, lr=5e-3))
    trainer.fit(progress=False)
    return ds, trainer


def test_stretch_repeats_every_step_as_a_run():
    words = np.zeros((2, 3, 2), dtype=bool)
    words[:, 0, 0] = words[:, 2, 1] = True
    out, lengths = stretch(words, np.array([3, 2]), np.random.default_rng(0), 4.0, 40)
    for k, n in enumerate([3, 2]):
        w = out[k, : lengths[k]]
        kept = [tuple(v) for i, v in enumerate(w) if i == 0 or not np.array_equal(v, w[i - 1])]
        assert kept == [tuple(v) for v in words[k, :n]][: len(kept)]
    assert lengths.max() > 3


def test_failure_walks_are_labelled_by_the_dfa(blue_trainer):
    ds, trainer = blue_trainer
    tracker = Tracker(copy.deepcopy(trainer.net), _meta(ds, trainer), HashingEncoder(32))
    cfg = RefineConfig(words=100, max_length=12, copies=3, snap_steps=False)
    failures = find_failures(tracker, cfg, np.random.default_rng(1))
    assert failures, "an under-trained tracker should fail some verifier words"
    split = failure_walks(ds, failures, cfg, np.random.default_rng(2))
    a = ds.automata[0]
    w = split.walks
    for k in range(len(w)):
        n = int(w.lengths[k])
        assert list(w.states[k, : n + 1]) == a.run(list(w.events[k, :n]),
                                                   start=int(w.states[k, 0]))
    short = sum(not f.dwell for f in failures)
    dwell = len(failures) - short
    assert len(w) == (cfg.copies * min(short, cfg.max_words)
                      + cfg.dwell_copies * min(dwell, cfg.max_dwell_words))


def test_refinement_removes_the_counterexamples_of_drift_on_long_runs(blue_trainer):
    """The bug: held-out walks perfect, the verifier's words (runs of one vector, many events at
    once, up to 2x the training length) failing. Refinement finds such words, trains on them,
    and checks again: the count must fall, and every round is recorded."""
    ds, trainer = blue_trainer
    trainer = copy.deepcopy(trainer)
    # the short-run bug of the old distribution only: no dwell words, no sentence starts
    cfg = RefineConfig(rounds=3, words=150, max_length=16, steps=150, copies=6, dwell_words=0,
                       sentence_starts=0, snap_steps=False)
    record = refine(trainer, lambda net: Tracker(net, _meta(ds, trainer), HashingEncoder(32)),
                    cfg, deadline=None, seed=0)
    rounds = record["rounds"]
    assert rounds[0]["failing_words"] > 0
    assert rounds[-1]["failing_words"] < rounds[0]["failing_words"] / 4, rounds
    assert record["added_walks"] == sum(r.get("added_walks", 0) for r in rounds) > 0
    assert trainer.run.step > 150
    assert len(trainer.train.lengths) == len(ds.splits["train"]) + record["added_walks"]


def _force_a_bad_round(trainer, lr_drops):
    """A copy of ``trainer`` whose refinement rounds take absurd steps, so that the first round
    makes the held-out walks worse."""
    from dataclasses import replace

    trainer = copy.deepcopy(trainer)
    trainer.config = replace(trainer.config, lr_drops=lr_drops)
    trainer.run.lr_drops = 0
    for group in trainer.opt.param_groups:
        group["lr"] = 5.0
    return trainer


@pytest.mark.parametrize("lr_drops", [0, 1])
def test_a_round_that_worsens_held_out_walks_is_reverted_then_retried_with_a_smaller_step(
        blue_trainer, lr_drops):
    ds, trainer = blue_trainer
    trainer = _force_a_bad_round(trainer, lr_drops)
    before = {k: v.clone() for k, v in trainer.net.state_dict().items()}
    cfg = RefineConfig(rounds=2, words=60, max_length=12, steps=50, copies=2, dwell_words=0,
                       sentence_starts=0, snap_steps=False)
    record = refine(trainer, lambda net: Tracker(net, _meta(ds, trainer), HashingEncoder(32)),
                    cfg, deadline=None, seed=0)
    first = record["rounds"][0]
    assert "reverted" in first, first
    if lr_drops == 0:  # spent: the loop stops on the round's starting weights
        assert len(record["rounds"]) == 1 and "lr" not in first["reverted"]
        after = trainer.net.state_dict()
        assert all(torch.equal(before[k], after[k]) for k in before)
    else:  # one drop left: the next round goes on with half the step
        assert first["reverted"]["lr"] == 2.5 and len(record["rounds"]) > 1
        assert trainer.run.lr_drops == 1


def test_the_snapped_check_fails_exactly_where_closure_does_and_refinement_fixes_it(
        blue_trainer):
    """With snapped steps (the default) the refinement's check is closure's: a failure for
    every (canonical start, event vector) the snapped tracker gets wrong, each a one-step word
    that replays wrong through Tracker.reset/step. Trained on, they go; every round recorded."""
    from clare.verify import closure
    from clare.verify.pair import Pair
    from clare.verify.tracker import TrackerSUL

    # blue_trainer's tracker, whose raw words fail above, passes snapped: train less
    ds, _ = blue_trainer
    trainer = Trainer(ds, TrainConfig(batch_size=32, decoder_hidden=32, eval_every=10,
                                      max_steps=40, lr=5e-3))
    trainer.fit(progress=False)
    tracker = Tracker(copy.deepcopy(trainer.net), _meta(ds, trainer), HashingEncoder(32))
    cfg = RefineConfig(rounds=4, steps=150, copies=6, sentence_starts=0)
    assert cfg.snap_steps
    failures = find_failures(tracker, cfg, np.random.default_rng(1))
    a = ds.automata[0]
    verdict = closure.check(Pair(a, TrackerSUL(tracker, a, step_snap=True)))
    assert bool(failures) == (not verdict.passed)
    assert failures, "the under-trained tracker gets some snapped transitions wrong"
    # brute force, one robot at a time: every state's canonical start, every event vector
    expected = set()
    for q, st in enumerate(a.states):
        init = None if q == a.initial else st.description
        for v in closure.event_vectors(len(a.events)):
            got = [tracker.reset(a.task, init, snap=False, step_snap=True)[0][0],
                   tracker.step(v[None])[0][0]]
            spec = a.run([v], start=q)
            wrong = [tracker.states[int(g)] != a.states[w].name for g, w in
                     zip(got, spec, strict=True)]
            if any(wrong):
                expected.add((st.name, tuple(v)))
    assert {(a.states[a.initial].name if f.start is None else f.start.state, tuple(f.word[0]))
            for f in failures} == expected
    assert all(len(f.word) == 1 for f in failures)
    record = refine(trainer, lambda net: Tracker(net, _meta(ds, trainer), HashingEncoder(32)),
                    cfg, deadline=None, seed=0)
    counts = [r["failing_words"] for r in record["rounds"]]
    assert counts[0] > 0 and counts[-1] < counts[0], counts
