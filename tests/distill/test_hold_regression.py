"""Regression (issue 12): `clare verify --init-sentences` catches a tracker trained without dwell
walks and passes one trained with them. A tiny tracker (hashing encoder, d = 32) of flag_return,
the task whose main-job model drifted under held `on_base` events; the dwell check runs 300
steps (runs of mean 200) from the initial state and from every state's sentence in the file."""

from __future__ import annotations

import json

import pytest

from clare.cli import main
from clare.distill import dataset as ds_mod
from clare.distill.encoders import HashingEncoder
from clare.distill.hold import HoldConfig
from clare.distill.paraphrases import find_file, load
from clare.distill.runner import distill
from clare.distill.train import TrainConfig
from clare.distill.walks import WalkConfig

from .conftest import TASKS, task


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    a = task("flag_return")
    p = load(a, find_file(TASKS / "flag_return.clare"))
    out = {}
    for name, hold in (("without", 0), ("with", 32)):
        path = tmp_path_factory.mktemp(f"hold_{name}")
        distill([a], path, encoder=HashingEncoder(32), progress=False, paraphrases=[p],
                data=ds_mod.DataConfig(walks=WalkConfig(walks=150, max_length=10), val_walks=30,
                                       hold=HoldConfig(walks=hold, length=96, run_mean=24.0),
                                       engine_sentences=0),
                train=TrainConfig(batch_size=32, decoder_hidden=32, eval_every=50,
                                  max_steps=1500, lr=5e-3))
        out[name] = path
    return a, out


def _verify(model, sentences, capsys, stepping="raw"):
    capsys.readouterr()
    rc = main(["verify", str(model), "--depth", "0", "--epsilon", "0",
               "--robustness-steps", "300", "--init-sentences", str(sentences), "--json",
               "--stepping", stepping])
    return rc, json.loads(capsys.readouterr().out)


def test_init_sentence_dwell_check_catches_a_tracker_trained_without_dwell_walks(models, capsys,
                                                                                  tmp_path):
    a, paths = models
    sentences = tmp_path / "starts.txt"
    sentences.write_text("".join(f"{s.name}: {s.description}\n" for s in a.states))
    rc, cert = _verify(paths["without"], sentences, capsys)
    assert rc == 1 and not cert["passed"]
    rc, cert = _verify(paths["with"], sentences, capsys)
    assert rc == 0 and cert["passed"], cert
    (check,) = cert["certificates"][0]["checks"]
    assert check["method"] == "robustness" and check["parameters"]["dwell_mean"] == 200.0
    given = {s["sentence"] for s in check["parameters"]["starts"] if s and s["sentence"]}
    assert given == {s.description for s in a.states}  # the file's sentences were starts


def test_snapped_steps_leave_no_drift_for_the_dwell_check_to_find(models, capsys, tmp_path):
    """The model trained without dwell walks, which drifts raw (above), run with snapped steps
    (the default): closure proves it for every length, and the same dwell walks pass."""
    a, paths = models
    sentences = tmp_path / "starts.txt"
    sentences.write_text("".join(f"{s.name}: {s.description}\n" for s in a.states))
    rc, cert = _verify(paths["without"], sentences, capsys, stepping="snap")
    checks = {c["method"]: c for c in cert["certificates"][0]["checks"]}
    assert list(checks) == ["closure", "robustness"]
    assert checks["closure"]["passed"], checks["closure"]["counterexample"]
    assert checks["robustness"]["passed"] and rc == 0
    assert cert["certificates"][0]["extra"]["stepping"] == "snap"
