"""D_phi as the tracker's frozen auxiliary pathway (clare.decoder.pathway, thesis 4.2)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from clare.cli import main
from clare.decoder import io, pathway
from clare.decoder.model import DPhi
from clare.distill import dataset as ds_mod
from clare.distill.encoders import HashingEncoder, get_encoder
from clare.distill.paraphrases import find_file, load
from clare.distill.train import TrainConfig, Trainer
from clare.distill.walks import WalkConfig
from clare.dsl import load_task
from clare.errors import DistillError

ROOT = Path(__file__).resolve().parents[2]
EXPLORE = sorted((ROOT / "examples/explore/tasks").glob("explore_*.clare"))


def dphi(dim: int, seed: int = 0) -> DPhi:
    torch.manual_seed(seed)
    return DPhi(dim, (16,))


def test_the_pathway_loss_is_zero_on_its_own_reading_and_positive_elsewhere():
    pw = pathway.DecoderPathway(dphi(12))
    x, y = torch.randn(5, 12), torch.randn(5, 12)
    assert float(pw.loss(pw(x), pw(x))) == pytest.approx(0.0, abs=1e-5)
    assert float(pw.loss(pw(y), pw(x))) > 0.01
    assert pw(x).shape == (5, 100 + 3 + 5 + 5)


def test_the_pathway_stays_frozen_and_in_eval_mode():
    pw = pathway.DecoderPathway(DPhi(12, (16,), dropout=0.5))
    pw.train()
    x = torch.randn(4, 12, requires_grad=True)
    assert torch.equal(pw(x), pw(x))  # no dropout: the module is never put in training mode
    pw.loss(pw(x), pw(torch.randn(4, 12))).backward()
    assert x.grad is not None and all(p.grad is None for p in pw.parameters())


def _save(tmp_path: Path, dim: int, encoder_id: str) -> Path:
    path = tmp_path / "dphi"
    io.save(dphi(dim), path, {"encoder": encoder_id})
    return path


def test_a_decoder_of_another_encoder_is_refused_with_the_encoder_to_train_on(tmp_path):
    path = _save(tmp_path, 32, "hash-32")
    assert pathway.load(path, "hash-32", 32).describe()["sha256"]
    with pytest.raises(DistillError, match="reads hash-32 embeddings") as err:
        pathway.load(path, "hash-64", 64)
    assert "--encoder hash-64" in (err.value.hint or "")
    with pytest.raises(DistillError, match="reads hash-32"):  # same size, other embeddings
        pathway.load(path, "chash-32", 32)


def test_a_word_pooled_decoder_is_not_taken_for_its_inner_encoders(tmp_path):
    # regression: the id's comparison dropped everything before the last "/", so
    # "words:sentence-transformers/all-MiniLM-L6-v2" read as "all-MiniLM-L6-v2"
    pooled = get_encoder("words:hash-16", cache=False)
    path = _save(tmp_path, 32, "words:sentence-transformers/all-MiniLM-L6-v2")
    with pytest.raises(DistillError, match="reads words:sentence-transformers"):
        pathway.load(path, "sentence-transformers/all-MiniLM-L6-v2", 32)
    with pytest.raises(DistillError):
        pathway.load(path, "clauses:all-MiniLM-L6-v2", 32)
    assert pathway.load(path, "words:all-MiniLM-L6-v2", 32).describe()["sha256"]
    assert pooled.dim == 32 and pathway.load(_save(tmp_path, 32, pooled.id), pooled.id, 32)


@pytest.fixture(scope="module")
def explore_data():
    automata = [load_task(f) for f in EXPLORE]
    sets = [load(a, find_file(f)) for a, f in zip(automata, EXPLORE, strict=True)]
    cfg = ds_mod.DataConfig(walks=WalkConfig(walks=120, max_length=8), val_walks=40)
    return ds_mod.build(automata, HashingEncoder(32), cfg, seed=0, paraphrases=sets)


def _aux_loss(trainer: Trainer, pw: pathway.DecoderPathway) -> float:
    """The pathway loss of ``trainer``'s net on one fixed training batch, no grounding."""
    trainer.gen.manual_seed(99)
    y, h0, events, _ground, g_emb, _task, states = trainer._batch()
    with torch.no_grad():
        hidden, _ = trainer.net.unroll(y, h0, events)
        valid = states >= 0
        return float(pw.loss(pw(hidden[valid]), pw(g_emb[valid])))


def test_training_with_the_pathway_brings_dphi_of_h_towards_dphi_of_g(explore_data):
    pw = pathway.DecoderPathway(dphi(32, seed=3))
    before = {k: v.clone() for k, v in pw.state_dict().items()}
    cfg = dict(batch_size=32, decoder_hidden=32, eval_every=20, max_steps=80, lr=5e-3)
    with_aux = Trainer(explore_data, TrainConfig(**cfg, aux_weight=1.0), aux=pw)
    with_aux.fit(progress=False)
    plain = Trainer(explore_data, TrainConfig(**cfg))
    plain.fit(progress=False)
    assert all(torch.equal(v, before[k]) for k, v in pw.state_dict().items())
    assert _aux_loss(with_aux, pw) < 0.7 * _aux_loss(plain, pw)


def _cli(tmp_path: Path, monkeypatch, steps: int) -> tuple[Path, Path, list[str]]:
    """(a saved hash-32 D_phi, the model directory, ``clare distill`` arguments for a tiny run
    of two explore tasks)."""
    monkeypatch.setenv("CLARE_CACHE_DIR", str(tmp_path / "cache"))
    path = _save(tmp_path, 32, get_encoder("hash-32", cache=False).id)
    out = tmp_path / "model"
    return path, out, [*map(str, EXPLORE[:2]), "-o", str(out), "--encoder", "hash-32",
                       "--max-steps", str(steps), "--walks", "60", "--val-walks", "20",
                       "--batch-size", "16", "--refine-rounds", "0", "--no-paraphrases", "-q"]


def test_distill_cli_trains_with_the_decoder_and_records_it(tmp_path, monkeypatch):
    path, out, args = _cli(tmp_path, monkeypatch, 20)
    assert main(["distill", *args, "--aux-decoder", str(path)]) == 0
    meta = json.loads((out / "model.json").read_text())
    assert meta["aux"]["kind"] == "decoder" and len(meta["aux"]["sha256"]) == 64
    assert meta["train"]["aux_weight"] == pathway.WEIGHT
    assert main(["distill", *args, "--aux-weight", "0.5"]) == 2  # no decoder to weigh


class _Seen(pathway.DecoderPathway):
    """A pathway that records how many rows its loss saw."""

    rows: list[int]

    def loss(self, pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        self.rows.append(int(pred.shape[0]))
        return super().loss(pred, target)


def test_the_pathway_with_states_is_taken_only_at_those_states(explore_data):
    info = explore_data.info
    pw = _Seen(dphi(32), states=("search",))
    pw.rows = []
    trainer = Trainer(explore_data, TrainConfig(batch_size=16, decoder_hidden=32,
                                                aux_weight=1.0), aux=pw)
    trainer.gen.manual_seed(5)
    y, h0, events, ground, g_emb, task, states = trainer._batch()
    trainer._loss(y, h0, events, ground, g_emb, task, states)
    want = int((states == info.states.index("search")).sum())
    assert 0 < want < int((states >= 0).sum())  # the batch has both states
    assert pw.rows == [want]
    assert pw.describe()["states"] == ["search"]
    assert "states" not in pathway.DecoderPathway(dphi(32)).describe()  # the default: every step
    with pytest.raises(DistillError, match="not states of this family"):
        Trainer(explore_data, TrainConfig(aux_weight=1.0),
                aux=pathway.DecoderPathway(dphi(32), states=("searhc",)))


def test_distill_cli_aux_states_is_recorded_and_needs_a_decoder(tmp_path, monkeypatch):
    path, out, args = _cli(tmp_path, monkeypatch, 10)
    assert main(["distill", *args, "--aux-decoder", str(path), "--aux-states", "search"]) == 0
    assert json.loads((out / "model.json").read_text())["aux"]["states"] == ["search"]
    assert main(["distill", *args, "--aux-states", "search"]) == 2  # no decoder
    assert main(["distill", *args, "--aux-decoder", str(path), "--aux-states", " , "]) == 2
