"""A tiny distilled model (test encoder ``hash-32``) and its exported bundle, per session."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
TASKS = [ROOT / "examples/tasks/flag_return.clare", ROOT / "examples/tasks/flag_defend.clare"]


@pytest.fixture(autouse=True)
def _cache_dir(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("CLARE_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "clare-cache"))


@pytest.fixture(scope="session")
def tiny_model(tmp_path_factory):
    from clare.distill.dataset import DataConfig
    from clare.distill.runner import distill
    from clare.distill.train import TrainConfig
    from clare.distill.walks import WalkConfig
    from clare.dsl import load_task

    out = tmp_path_factory.mktemp("tiny") / "model"
    distill([load_task(p) for p in TASKS], out, encoder="hash-32",
            data=DataConfig(walks=WalkConfig(walks=200), val_walks=40),
            train=TrainConfig(max_steps=60, eval_every=30, batch_size=32, decoder_hidden=32,
                              threads=1),
            cache_dir=tmp_path_factory.mktemp("cache"))
    return out


@pytest.fixture(scope="session")
def small_parity():
    from clare.export import ParityConfig

    return ParityConfig(steps=2000, length=40, depth=3)


@pytest.fixture(scope="session")
def tiny_bundle(tiny_model, small_parity, tmp_path_factory):
    from clare.export import export

    out = tmp_path_factory.mktemp("bundle") / "bundle"
    with pytest.MonkeyPatch.context() as mp:  # session scope: never the user's cache
        mp.setenv("CLARE_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "clare-cache"))
        export(tiny_model, out, small_parity)
    return out
