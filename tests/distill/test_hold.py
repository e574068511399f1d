"""Dwell walks and sentence starts (clare.distill.hold), and the bug they pin: a tracker trained
on walks of at most 64 steps, grounded every 4 steps on average, drifted under an event held
for hundreds of steps (flag_return after 1,062 steps of on_base), and unseen sentences started
it where the dynamics had never been trained (flag_defend's defend_tight)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import torch

from clare.distill import dataset as ds_mod
from clare.distill.encoders import HashingEncoder
from clare.distill.hold import HoldConfig, dwell_walks, with_engine
from clare.distill.paraphrases import ParaphraseSet
from clare.distill.paraphrases import load as load_paraphrases
from clare.distill.sentences import near_key
from clare.distill.train import TrainConfig, Trainer
from clare.distill.walks import WalkConfig

from .conftest import task


def test_dwell_walks_are_labelled_by_the_dfa_and_hold_their_events():
    a = task("flag_return")
    cfg = HoldConfig(walks=20, length=120, run_mean=40.0, sentence_start=0.5)
    w = dwell_walks([a], a.events, cfg, np.random.default_rng(0))
    assert len(w) == 20 and set(w.lengths.tolist()) == {120}
    for k in range(len(w)):
        assert list(w.states[k]) == a.run(list(w.events[k]), start=int(w.states[k, 0]))
    read = [a.events.index(e) for e in a.alphabet.read]
    same = (w.events[:, 1:, read] == w.events[:, :-1, read]).all(-1).mean()
    assert same > 0.9  # runs of mean 40: about 39 of 40 steps repeat the read events
    assert w.random_start.any() and (~w.random_start).any()
    assert (w.states[w.random_start, 0] != a.initial).all()


def test_dwell_walks_are_deterministic_per_seed():
    a = task("flag_defend")
    cfg = HoldConfig(walks=6, length=50)
    x = dwell_walks([a], a.events, cfg, np.random.default_rng(3))
    y = dwell_walks([a], a.events, cfg, np.random.default_rng(3))
    assert np.array_equal(x.events, y.events) and np.array_equal(x.states, y.states)
    assert dwell_walks([a], a.events, HoldConfig(walks=0), np.random.default_rng(3)) is None


def test_engine_sentences_never_repeat_a_heldout_sentence():
    a = task("flag_defend")
    p = load_paraphrases(a)
    engine = with_engine(a, p, 50, seed=0)
    assert len(engine.states_train["defend_tight"]) > len(p.states_train["defend_tight"]) + 30
    assert engine.states_heldout == p.states_heldout
    # a held-out list that *is* an engine sentence: it must be dropped from training
    first_new = engine.states_train["defend_tight"][len(p.states_train["defend_tight"])]
    held = dict(p.states_heldout, defend_tight=(first_new.upper(),))
    q = ParaphraseSet(p.task_train, p.task_heldout, p.states_train, held)
    again = with_engine(a, q, 50, seed=0)
    keys = {near_key(t) for t in again.states_train["defend_tight"]}
    assert near_key(first_new) not in keys


def test_dwell_walks_are_batched_apart_and_never_grounded():
    a = task("flag_return")
    cfg = ds_mod.DataConfig(walks=WalkConfig(walks=40, max_length=8, long_length=20),
                            val_walks=8, hold=HoldConfig(walks=10, length=60),
                            engine_sentences=0)
    ds = ds_mod.build([a], HashingEncoder(16), cfg, seed=0)
    assert int(ds.splits["train"].walks.lengths.max()) == 60
    trainer = Trainer(ds, TrainConfig(batch_size=16, decoder_hidden=16, grounding=1.0))
    assert len(trainer.hold) == 10 and trainer.hold_batch == 16 * 8 // 60
    trainer.p_hold = 1.0  # draw a dwell batch
    _, _, events, ground, _, _, _ = trainer._batch()
    assert events.shape[1] == 60 and not bool(ground.any())
    trainer.p_hold = 0.0
    _, _, events, ground, _, _, _ = trainer._batch()
    assert events.shape[1] <= 20 and bool(ground.any())  # the others are grounded as before
    assert torch.isfinite(torch.tensor(trainer.train_step()))


def test_engine_sentences_are_rewrites_of_every_training_sentence_not_only_the_description():
    """Rewrites of the description alone are one sentence shape in many words; every hand-written
    training sentence of the label seeds some of the added ones (its words outside the engine's
    slots survive the rewrite)."""
    import re

    from clare.distill.paraphrases import find_file
    from clare.distill.sentences import slots

    from .conftest import TASKS

    a = task("flag_defend")
    p = load_paraphrases(a, find_file(TASKS / "flag_defend.clare"))
    hand = p.states_train["defend_tight"]
    assert len(hand) > 10  # the bundled paraphrase file's training list
    added = with_engine(a, p, 10 * len(hand), seed=0).states_train["defend_tight"][len(hand):]
    added_words = [near_key(t) for t in added]
    seeded = 0
    for h in hand:
        kept = near_key(re.sub(r"\{\d+\}", " ", slots(h)[0]))
        seeded += bool(kept) and any(kept <= words for words in added_words)
    assert seeded >= 0.8 * len(hand), (seeded, len(hand))


def test_engine_sentences_bring_sentences_to_refuse_off_topic_and_two_tasks():
    """With engine sentences and ``engine_refusals`` (``--refusals``) the paraphrase-file route
    (``clare pipeline``) trains refusals as ``clare distill --sentences`` does: off-topic orders
    (task targets 0) and orders naming two tasks equally (1/2 each)."""
    ctf = [task("flag_return"), task("flag_defend")]
    cfg = ds_mod.DataConfig(walks=WalkConfig(walks=20, max_length=6), val_walks=4,
                            engine_sentences=40, engine_refusals=True)
    ds = ds_mod.build(ctf, HashingEncoder(16), cfg, seed=0)
    targets = {tuple(t) for t in ds.reject_targets.tolist()}
    assert len(ds.rejects) == 2 * (40 // 4)
    assert targets == {(0.0, 0.0), (0.5, 0.5)}
    for off in (replace(cfg, engine_refusals=False), replace(cfg, engine_sentences=0)):
        assert len(ds_mod.build(ctf, HashingEncoder(16), off, seed=0).rejects) == 0
    assert "engine_refusals" not in replace(cfg, engine_refusals=False).to_dict()
