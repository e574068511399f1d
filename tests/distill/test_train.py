from __future__ import annotations

import copy

import numpy as np
import pytest
import torch

from clare.distill import dataset as ds_mod
from clare.distill.encoders import HashingEncoder
from clare.distill.paraphrases import find_file, load
from clare.distill.train import (
    TrainConfig,
    Trainer,
    evaluate_split,
    load_checkpoint,
)
from clare.distill.walks import WalkConfig
from clare.errors import DistillError

from .conftest import TASKS


def tiny_data(walks: int = 120) -> ds_mod.DataConfig:
    return ds_mod.DataConfig(walks=WalkConfig(walks=walks, max_length=8), val_walks=40)


def tiny_train(**kw) -> TrainConfig:
    base = dict(batch_size=32, decoder_hidden=32, eval_every=20, max_steps=40, lr=5e-3)
    base.update(kw)
    return TrainConfig(**base)


@pytest.fixture(scope="module")
def ctf_data(ctf):
    sets = [load(a, find_file(TASKS / f"{a.name}.clare")) for a in ctf]
    return ds_mod.build(ctf, HashingEncoder(32), tiny_data(), seed=0, paraphrases=sets)


def test_dataset_records_follow_table_4_1(ctf_data, ctf):
    rec = ctf_data.record("train", 0)
    a = ctf[rec.alpha]
    assert rec.W in ctf_data.paraphrases[rec.alpha].task_train
    assert rec.y.shape == (32,) and rec.G.shape == (len(rec.Q), 32)
    assert len(rec.w) == len(rec.Q) == len(rec.E) + 1
    assert list(rec.Q) == a.names(a.run(list(rec.E[:, : len(a.events)]),
                                        start=rec.Q[0]))
    for q, w in zip(rec.Q, rec.w, strict=True):
        assert w in ctf_data.paraphrases[rec.alpha].states_train[q]
    assert set(ctf_data.splits) == {"train", "val", "val_para", "val_init"}
    held = ctf_data.splits["val_para"].task_text
    for j, k in zip(ctf_data.splits["val_para"].walks.task, held, strict=True):
        assert ctf_data.texts[k] in ctf_data.paraphrases[j].task_heldout


def test_training_lowers_the_loss(ctf_data):
    trainer = Trainer(ctf_data, tiny_train(max_steps=100))
    before = trainer.evaluate_all()["val"]["loss"]
    trainer.fit(progress=False)
    after = trainer.evaluate_all()["val"]["loss"]
    assert after < 0.5 * before, (before, after)


def test_training_learns_to_read_the_events():
    """hit_the_switch: the sub-task changes when, and only when, the switch is pressed, so no
    event-blind model (one that learnt the prior over time steps) tracks it. Scored on the val
    walks and on the same walks with every event false (labels unchanged): a model that reads
    the events is right on the first and wrong on the second; an event-blind one scores the
    same on both."""
    from .conftest import task

    a = task("hit_the_switch")
    data = ds_mod.build([a], HashingEncoder(32), tiny_data(walks=100), seed=0,
                        paraphrases=[load(a, find_file(TASKS / "hit_the_switch.clare"))])
    trainer = Trainer(data, tiny_train(max_steps=100))
    trainer.fit(progress=False)
    seen = trainer.evaluate("val")["state_acc"]
    blind = copy.copy(trainer.evals["val"])
    blind.events = torch.zeros_like(blind.events)
    trainer.evals["val_no_events"] = blind
    unseen = trainer.evaluate("val_no_events")["state_acc"]
    assert seen >= 0.95 and unseen <= seen - 0.2, (seen, unseen)


def fitted_weights(data, **kw) -> dict[str, torch.Tensor]:
    """The weights after a 20-step tiny run with the given TrainConfig overrides."""
    t = Trainer(data, tiny_train(max_steps=20, **kw))
    t.fit(progress=False)
    return t.net.state_dict()


def test_same_seed_gives_the_same_model(ctf_data):
    a, b, c = (fitted_weights(ctf_data, seed=s) for s in (3, 3, 4))
    for k in a:
        assert torch.equal(a[k], b[k]), k
    assert any(not torch.equal(a[k], c[k]) for k in a)


def test_resumed_run_equals_uninterrupted_run(ctf_data, tmp_path):
    whole = Trainer(ctf_data, tiny_train(max_steps=40))
    whole.fit(tmp_path / "whole", progress=False)
    first = Trainer(ctf_data, tiny_train(max_steps=20))
    first.fit(tmp_path / "parts", progress=False)
    second = Trainer(ctf_data, tiny_train(max_steps=40))
    assert load_checkpoint(second, tmp_path / "parts")
    assert second.run.step == 20
    second.fit(tmp_path / "parts", progress=False)
    assert second.run.step == 40
    for k, v in whole.net.state_dict().items():
        assert torch.equal(v, second.net.state_dict()[k]), k
    assert [h["step"] for h in second.run.history] == [20, 40]


@pytest.mark.parametrize("drops", [0, 2])
def test_a_plateau_restores_the_best_weights_and_lowers_the_step_before_it_stops(ctf_data,
                                                                                 drops):
    trainer = Trainer(ctf_data, tiny_train(max_steps=200, eval_every=5, patience=1,
                                           lr_drops=drops, lr_factor=0.5))
    best = {k: v.clone() for k, v in trainer.net.state_dict().items()}
    trainer.best_state, trainer.run.best_loss, trainer.run.best_step = best, 0.0, 0  # unbeatable
    trainer.fit(progress=False)
    run = trainer.run
    assert run.stopped == "no_improvement" and run.lr_drops == drops
    assert run.step == 5 * (drops + 1)  # one evaluation per plateau (patience 1)
    assert trainer.opt.param_groups[0]["lr"] == pytest.approx(5e-3 * 0.5 ** drops)
    assert [h.get("lr") for h in run.history] == [5e-3 * 0.5 ** (i + 1) for i in range(drops)
                                                  ] + [None]
    for k, v in trainer.net.state_dict().items():
        assert torch.equal(v, best[k]), k


def test_checkpoint_of_another_run_is_refused(ctf_data, tmp_path):
    Trainer(ctf_data, tiny_train(max_steps=20)).fit(tmp_path, progress=False)
    other = Trainer(ctf_data, tiny_train(max_steps=20, grounding=0.5))
    with pytest.raises(DistillError, match="other automata or settings"):
        load_checkpoint(other, tmp_path)


def test_auxiliary_pathway_uses_a_frozen_module(ctf_data):
    torch.manual_seed(0)
    frozen = torch.nn.Sequential(torch.nn.Linear(32, 6), torch.nn.Tanh(), torch.nn.Linear(6, 4))
    before = {k: v.clone() for k, v in frozen.state_dict().items()}
    with_aux = Trainer(ctf_data, tiny_train(max_steps=20, aux_weight=1.0), aux=frozen)
    with_aux.fit(progress=False)
    for k, v in frozen.state_dict().items():
        assert torch.equal(v, before[k]), k  # never updated
    plain = Trainer(ctf_data, tiny_train(max_steps=20))
    plain.fit(progress=False)
    assert any(not torch.equal(v, plain.net.state_dict()[k])
               for k, v in with_aux.net.state_dict().items())
    # the auxiliary loss pulls M(h) towards M(g): its value on held-out walks is finite
    assert np.isfinite(with_aux.run.history[-1]["train_loss"])


def test_init_batch_draws_every_sub_task_with_its_own_sentences(ctf_data):
    t = Trainer(ctf_data, tiny_train(init_weight=1.0, batch_size=512))
    y, w, task, state = t._init_batch()
    info = ctf_data.info
    seen = set()
    for j, q, row, wrow in zip(task.tolist(), state.tolist(), y, w, strict=True):
        a = ctf_data.automata[j]
        name = info.states[q]
        seen.add((j, name))
        pool = ctf_data.paraphrases[j].states_train[name]
        texts = {ctf_data.texts[k] for k in ctf_data.state_train[j][a.state_index(name)]}
        assert set(pool) == texts
        assert any(torch.equal(wrow, torch.as_tensor(ctf_data.embeddings[k]))
                   for k in ctf_data.state_train[j][a.state_index(name)])
        assert any(torch.equal(row, torch.as_tensor(ctf_data.embeddings[k]))
                   for k in ctf_data.task_train[j])
    assert seen == {(j, s.name) for j, a in enumerate(ctf_data.automata) for s in a.states}


def test_init_loss_raises_nl_init_accuracy_on_training_sentences(ctf_data):
    def start_acc(init_weight: float) -> float:
        # decay off: at this tiny scale (32-d, 60 steps) the default decay of 3 would dominate
        t = Trainer(ctf_data, tiny_train(max_steps=60, init_weight=init_weight, weight_decay=0.0))
        t.fit(progress=False)
        y, w, task, state = t._init_batch()
        with torch.no_grad():
            logits = t.net.decode(t.net.start(w, t.net.context(y)))
        return float((logits[:, t.n_tasks:].argmax(-1) == state).float().mean())

    assert start_acc(2.0) > start_acc(0.0)


def test_decoder_decay_leaves_the_gru_weights_alone(ctf_data):
    t = Trainer(ctf_data, tiny_train(weight_decay=3.0, start_cell=False))
    decay = {id(p): g["weight_decay"] for g in t.opt.param_groups for p in g["params"]}
    for name, p in t.net.named_parameters():
        assert decay[id(p)] == (3.0 if name.startswith("decoder.") else 0.0), name
    own = Trainer(ctf_data, tiny_train(weight_decay=3.0, start_cell=True))
    decay = {id(p): g["weight_decay"] for g in own.opt.param_groups for p in g["params"]}
    for name, p in own.net.named_parameters():  # the start cell is part of the read-out
        assert decay[id(p)] == (3.0 if name.startswith(("decoder.", "w_s.")) else 0.0), name
    assert type(Trainer(ctf_data, tiny_train(weight_decay=0.0)).opt) is torch.optim.Adam


def test_refusal_loss_drives_task_outputs_down_on_off_topic_and_halves_ambiguous(ctf):
    """The engine's rejects: an off-topic task sentence is trained to task outputs 0, an
    ambiguous one to 1/2 on each of the two tasks it names (the start step only)."""
    from clare.distill import sentences as engine
    from clare.distill.paraphrases import from_sentences

    recs = engine.generate_family(ctf, 30, 0, seed=0)
    rejects = [(r.text, () if r.task == engine.NONE else tuple(r.task.split("|")))
               for r in recs if r.task == engine.NONE or "|" in r.task]
    assert {len(t) for _, t in rejects} == {0, 2}
    sets = [from_sentences(a, recs, keep_own=False) for a in ctf]
    data = ds_mod.build(ctf, HashingEncoder(32), tiny_data(), seed=0, paraphrases=sets,
                        rejects=rejects)
    assert len(data.rejects) == len(rejects)
    assert sorted(data.reject_targets.sum(1).tolist()) == sorted(
        [0.0 if not t else 1.0 for _, t in rejects])

    def task_probs(weight: float) -> torch.Tensor:
        t = Trainer(data, tiny_train(max_steps=150, reject_weight=weight))
        t.fit(progress=False)
        y = torch.as_tensor(data.embeddings[data.rejects])
        with torch.no_grad():
            logits = t.net.decode(t.net.start(torch.zeros_like(y), t.net.context(y)))
        return torch.sigmoid(logits[:, : len(ctf)])

    none = torch.as_tensor(data.reject_targets.sum(1) == 0)
    on, off = task_probs(1.0), task_probs(0.0)
    # (a tiny model on the hashing encoder: the effect is clear, not complete)
    assert on[none].max(1).values.mean() < off[none].max(1).values.mean() - 0.15
    assert (on[~none] - 0.5).abs().mean() < (off[~none] - 0.5).abs().mean()


def test_slimmed_train_config_keeps_the_fingerprint_of_earlier_checkpoints():
    """Issue 15 removed TrainConfig's lost ablation switches (loss, clip, embed_noise,
    sentence_mix, decay) and the fixed stop_loss: a checkpoint written before (fingerprint
    recorded from 418aaef's TrainConfig()) must still resume."""
    before = {"seed": 0, "batch_size": 128, "lr": 0.003, "eval_every": 100, "grounding": 0.25,
              "decoder_hidden": 256, "loss": "bce", "clip": 1.0, "threads": 1,
              "aux_weight": 0.0, "aux_loss": "bce", "embed_noise": 0.0, "sentence_mix": 0.0,
              "weight_decay": 3.0, "init_weight": 2.0, "decay": "decoder", "start_cell": True}
    assert TrainConfig().fingerprint() == before
    # 16 then, and the plateau's lr_drops and lr_factor since (how a plateau is met is not part
    # of the fingerprint: a run from before resumes)
    assert len(TrainConfig.__dataclass_fields__) == 18
    for gone in ("loss", "embed_noise", "sentence_mix", "decay", "clip", "stop_loss"):
        with pytest.raises(TypeError):
            TrainConfig(**{gone: 0})


def test_evaluation_does_not_depend_on_how_the_walks_are_chunked(ctf_data):
    """Walks run longest first in chunks of like lengths: every walk and step counted once,
    the figures those of one padded batch (loss to float round-off)."""
    t = Trainer(ctf_data, tiny_train(max_steps=20))
    t.fit(progress=False)
    split = t.evals["val"]
    whole = evaluate_split(t.net, t.emb, split, t.n_tasks, "bce", chunk=10**6)
    small = evaluate_split(t.net, t.emb, split, t.n_tasks, "bce", chunk=3)
    assert whole["steps"] == int(split.lengths.sum()) + split.n  # each step and each start
    assert small.pop("loss") == pytest.approx(whole.pop("loss"), rel=1e-5)
    assert small == whole
