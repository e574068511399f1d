"""D_phi: the loss of eq. 3.13, learning a tiny synthetic set, metrics, baseline, safetensors IO."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from clare.decoder import data, io, metrics, predict, train
from clare.decoder.model import DecoderConfig, DPhi, loss_terms, total_loss
from clare.errors import DistillError, SerializationError
from clare.explore.labels import GRID, sample_labels


def synthetic(n: int, dim: int = 128, seed: int = 0) -> data.Pairs:
    """Labels whose embedding is a fixed random linear image of the label (plus noise): a
    decoder that learns must recover them."""
    labs = sample_labels(n, seed=seed)
    t = data.targets(labs)
    rng = np.random.default_rng(1)
    feats = np.concatenate([t.roi, 3 * np.eye(3)[t.confidence], 3 * np.eye(5)[t.colour],
                            3 * np.eye(5)[t.count]], axis=1)
    w = rng.normal(size=(feats.shape[1], dim))
    emb = feats @ w + 0.05 * np.random.default_rng(seed).normal(size=(n, dim))
    emb /= np.linalg.norm(emb, axis=1, keepdims=True)
    return data.Pairs(tuple(f"s{i}" for i in range(n)), emb.astype(np.float32), t)


@pytest.fixture(scope="module")
def trained():
    tr, te = synthetic(400, seed=0), synthetic(100, seed=9)
    cfg = DecoderConfig(hidden=(64,), lr=3e-3, epochs=60, batch_size=32)
    model, hist = train.train(cfg, tr, te)
    return model, hist, tr, te


def test_dphi_learns_a_tiny_synthetic_set(trained):
    model, hist, tr, te = trained
    s = predict.evaluate(model, te.embeddings, te.targets)
    b = metrics.baseline(tr.targets, te.targets)
    assert s.colour_acc > 0.9 and s.count_acc > 0.9 and s.confidence_acc > 0.9
    assert s.centroid_median < 1.0 < b.centroid_median
    assert s.iou_mean > 2 * b.iou_mean
    assert hist.val[-1] < hist.val[0] / 2 and len(hist.val) == 60


def test_loss_is_equation_3_13_with_its_weights():
    torch.manual_seed(0)
    out = {"roi": torch.randn(4, 100), "confidence": torch.randn(4, 3),
           "colour": torch.randn(4, 5), "count": torch.randn(4, 5)}
    roi = (torch.rand(4, 100) > 0.8).float()
    c, k, n = torch.tensor([0, 1, 2, 0]), torch.tensor([4, 3, 2, 1]), torch.tensor([0, 0, 1, 4])
    terms = loss_terms(out, roi, c, k, n)
    p = torch.sigmoid(out["roi"])
    bce = -(roi * p.log() + (1 - roi) * (1 - p).log()).sum(1).mean()
    assert float(terms["spat"]) == pytest.approx(float(bce), rel=1e-5)
    ce = -torch.log_softmax(out["colour"], 1)[torch.arange(4), k].mean()
    assert float(terms["color"]) == pytest.approx(float(ce), rel=1e-5)
    cfg = DecoderConfig(a_spat=2.0, b_conf=0.5, c_color=0.0, d_num=3.0)
    want = 2 * terms["spat"] + 0.5 * terms["conf"] + 3 * terms["num"]
    assert float(total_loss(terms, cfg)) == pytest.approx(float(want), rel=1e-6)


@pytest.mark.parametrize("hidden", [(128,), (128, 128), (256, 256)])
def test_hidden_layouts_shape_the_trunk(hidden):
    m = DPhi(384, hidden)
    linears = [x for x in m.trunk if isinstance(x, torch.nn.Linear)]
    assert [x.out_features for x in linears] == list(hidden)
    out = m(torch.zeros(2, 384))
    assert {k: tuple(v.shape) for k, v in out.items()} == {
        "roi": (2, 100), "confidence": (2, 3), "colour": (2, 5), "count": (2, 5)}


def test_metrics_on_hand_made_grids():
    truth = data.targets(sample_labels(1, seed=0))
    m = int(truth.roi[0].sum())
    exact = truth.roi.copy()
    s = metrics.score(exact, truth.confidence, truth.colour, truth.count, truth)
    assert s.centroid_median == 0 and s.iou_mean == 1 and s.colour_acc == 1
    shifted = np.roll(truth.roi.reshape(1, GRID, GRID), 1, axis=2).reshape(1, -1)
    if shifted[0, :].sum() == m and not (shifted.reshape(GRID, GRID)[:, 0] > 0).any():
        s2 = metrics.score(shifted, truth.confidence, truth.colour, truth.count, truth)
        assert s2.centroid_median == pytest.approx(1.0)
    assert metrics.top_m(np.array([[0.1, 0.9, 0.5, 0.2]]), np.array([2])).tolist() == \
        [[False, True, True, False]]


def test_misses_names_each_target_not_met():
    ok = metrics.Scores(10, 0.5, 0.6, 0.7, 0.99, 0.99, 0.96)
    assert ok.misses() == []
    bad = metrics.Scores(10, 1.5, 1.6, 0.2, 0.5, 0.99, 0.9)
    assert bad.misses() == ["centroid_median", "colour_acc", "confidence_acc"]


def test_baseline_predicts_training_mean_and_majority():
    tr = data.targets(sample_labels(50, seed=1))
    b = metrics.fit_baseline(tr)
    assert b.colour == int(np.bincount(tr.colour).argmax())
    assert np.allclose(b.roi_mean, tr.roi.mean(0))
    assert metrics.Baseline.from_dict(b.to_dict()).colour == b.colour


def test_save_load_round_trip_predicts_the_same(tmp_path, trained):
    model, hist, tr, te = trained
    w, m = io.save(model, tmp_path / "d", {"encoder": "synthetic", "config":
                                          DecoderConfig(hidden=(64,)).to_dict()})
    assert w.name == "d.safetensors" and m.name == "d.json"
    back, meta = io.load(tmp_path / "d.json")
    assert meta["encoder"] == "synthetic" and meta["hidden"] == [64]
    a = predict.probabilities(model, te.embeddings)
    b = predict.probabilities(back, te.embeddings)
    assert all(np.allclose(a[k], b[k]) for k in a)
    assert not list(tmp_path.glob("*.tmp"))


def test_load_rejects_missing_and_corrupt_files(tmp_path, trained):
    with pytest.raises(SerializationError, match="no such decoder file"):
        io.load(tmp_path / "none")
    io.save(trained[0], tmp_path / "d", {})
    (tmp_path / "d.safetensors").write_bytes(b"not safetensors")
    with pytest.raises(SerializationError, match="cannot load"):
        io.load(tmp_path / "d")
    (tmp_path / "d.json").write_text('{"format": "other"}')
    with pytest.raises(SerializationError, match="not a clare-decoder/1"):
        io.load(tmp_path / "d")


def test_config_rejects_bad_values():
    for kw in ({"hidden": ()}, {"hidden": (0,)}, {"lr": 0}, {"epochs": 0}, {"a_spat": -1},
               {"dropout": 1.0}):
        with pytest.raises(DistillError):
            DecoderConfig(**kw)
    assert DecoderConfig.from_dict(DecoderConfig(hidden=(256, 256)).to_dict()).hidden == \
        (256, 256)


def test_early_stopping_keeps_the_best_validation_epoch():
    tr, va, te = synthetic(120, seed=0), synthetic(60, seed=5), synthetic(60, seed=6)
    # noise as validation targets: the validation loss soon rises, training stops early
    va = data.Pairs(va.texts, va.embeddings, te.targets)
    cfg = DecoderConfig(hidden=(64,), lr=1e-2, epochs=200, batch_size=32, patience=5,
                        per_head=False)
    model, hist = train.train(cfg, tr, va, test=te)
    assert len(hist.train) < 200 and len(hist.test) == len(hist.val) == len(hist.train)
    assert hist.best_epoch == int(np.argmin(hist.val))
    assert len(hist.train) - 1 - hist.best_epoch == 5
    assert train.evaluate_loss(model, va, cfg)[0] == pytest.approx(min(hist.val), rel=1e-5)


def test_per_head_trunks_keep_each_head_at_its_own_best_validation_epoch():
    tr, va, te = synthetic(120, seed=0), synthetic(60, seed=5), synthetic(60, seed=6)
    va = data.Pairs(va.texts, va.embeddings, te.targets)
    cfg = DecoderConfig(hidden=(32,), lr=1e-2, epochs=200, batch_size=32, patience=5,
                        per_head=True)
    model, hist = train.train(cfg, tr, va)
    assert len(hist.train) < 200 and set(model.trunks) == {"roi", "confidence", "colour",
                                                            "count"}
    terms = train.evaluate_loss(model, va, cfg)[1]
    for t in ("spat", "conf", "color", "num"):
        assert terms[t] == pytest.approx(min(e[t] for e in hist.val_terms), rel=1e-5), t
    best = {t: int(np.argmin([e[t] for e in hist.val_terms])) for t in terms}
    assert len(set(best.values())) > 1 and hist.best_epoch == max(best.values())


def test_per_head_model_round_trips(tmp_path):
    tr = synthetic(60, seed=0)
    cfg = DecoderConfig(hidden=(8,), epochs=2, per_head=True)
    model, _ = train.train(cfg, tr)
    io.save(model, tmp_path / "p", {"encoder": "x", "config": cfg.to_dict()})
    back, _ = io.load(tmp_path / "p")
    assert back.per_head
    a = predict.probabilities(model, tr.embeddings)["roi"]
    assert np.allclose(a, predict.probabilities(back, tr.embeddings)["roi"])
