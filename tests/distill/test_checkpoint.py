"""Regression tests of issue 14 (hardening), model side: damaged model directories are one clear
error in every command that loads one (``rollout``, ``verify``, ``simulate --tracker``), never a
traceback; non-finite weights or outputs are errors; outputs are checked before the work and
written atomically."""

from __future__ import annotations

import json
import shutil

import pytest
import torch
from safetensors.torch import load_file, save_file

from clare.cli import main
from clare.distill import checkpoint
from clare.distill.checkpoint import METADATA, WEIGHTS, save_model
from clare.distill.model import ModelConfig, TrackerNet
from clare.distill.tracker import Tracker
from clare.errors import DistillError, SerializationError

from .conftest import TASKS
from .tiny_model import make_model

TASK = "Find the flag and bring it back to base."


@pytest.fixture(scope="module")
def good(ctf, tmp_path_factory):
    return make_model(tmp_path_factory.mktemp("tiny-model"), ctf)


@pytest.fixture
def model(good, tmp_path):
    """A fresh copy of the tiny model, to damage."""
    return shutil.copytree(good, tmp_path / "model")


def run(capsys, *argv):
    rc = main([str(a) for a in argv])
    out = capsys.readouterr()
    return rc, out.out, out.err


def rollout(capsys, model, *extra):
    return run(capsys, "rollout", model, "--task", TASK, "--word", "found_flag;on_base",
               "--cache-dir", model / "cache", *extra)


COMMANDS = {
    "rollout": lambda m: ["rollout", m, "--task", TASK, "--word", "found_flag",
                          "--cache-dir", m / "cache"],
    "verify": lambda m: ["verify", m, "--depth", "1", "--epsilon", "0",
                         "--robustness-steps", "0"],
    "simulate": lambda m: ["simulate", "flag_return", "--task", TASKS / "flag_return.clare",
                           "--tracker", m, "--episodes", "1", "--horizon", "5"],
}


def _truncate(m):
    data = (m / WEIGHTS).read_bytes()
    (m / WEIGHTS).write_bytes(data[: len(data) // 2])


def _corrupt(m):
    data = bytearray((m / WEIGHTS).read_bytes())
    data[8:40] = b"\xff" * 32  # inside the header
    (m / WEIGHTS).write_bytes(bytes(data))


def _empty(m):
    (m / WEIGHTS).write_bytes(b"")


def _nan(m):
    state = load_file(str(m / WEIGHTS))
    state["w_h.weight"][0, 0] = float("nan")
    save_file(state, str(m / WEIGHTS))


def _no_model_field(m):
    meta = json.loads((m / METADATA).read_text())
    del meta["model"]
    (m / METADATA).write_text(json.dumps(meta))


def _non_numeric_dim(m):
    meta = json.loads((m / METADATA).read_text())
    meta["model"]["dim"] = "sixteen"
    (m / METADATA).write_text(json.dumps(meta))


DAMAGE = {"truncated": _truncate, "corrupted": _corrupt, "empty": _empty, "nan-weights": _nan,
          "no-model-field": _no_model_field, "non-numeric-dim": _non_numeric_dim}


@pytest.mark.parametrize("command", sorted(COMMANDS))
@pytest.mark.parametrize("damage", sorted(DAMAGE))
def test_damaged_model_is_a_clear_error_in_every_command(capsys, model, command, damage):
    DAMAGE[damage](model)
    rc, _, err = run(capsys, *COMMANDS[command](model))
    assert rc == 1, err
    assert "Traceback" not in err and "error:" in err
    assert str(model) in err and "hint:" in err


def test_truncated_weights_is_a_serialization_error_naming_the_file(model):
    _truncate(model)
    with pytest.raises(SerializationError, match="not a readable safetensors file") as info:
        checkpoint.read_model(model)
    assert WEIGHTS in str(info.value)


def test_metadata_without_model_is_a_serialization_error_not_a_key_error(model):
    _no_model_field(model)
    with pytest.raises(SerializationError, match='no "model" object'):
        Tracker.load(model)


def test_non_numeric_dimension_is_a_serialization_error_not_a_type_error(model):
    _non_numeric_dim(model)
    with pytest.raises(SerializationError, match="model.dim must be an integer"):
        Tracker.load(model)


@pytest.mark.parametrize("edit, match", [
    (lambda m: m["model"].update(dim=10**9), "model.dim must be an integer in"),
    (lambda m: m["model"].update(n_events=True), "model.n_events must be an integer"),
    (lambda m: m["model"].update(start_cell="yes"), "start_cell must be true or false"),
    (lambda m: m["model"].update(extra=1), "unknown model fields"),
    (lambda m: m["family"]["events"].pop(), "family.events has 3 names"),
    (lambda m: m["family"].update(states=[1, 2]), "family.states must be a list of names"),
    (lambda m: m["family"]["tasks"].append(m["family"]["tasks"][0]), "a name twice"),
    (lambda m: m["encoder"].update(dim=64), "encoder.dim 64 is not model.dim 16"),
    (lambda m: m.pop("encoder"), 'no "encoder" object'),
    (lambda m: m["automata"].pop(), "one entry per task"),
    (lambda m: m["automata"][0]["states"].append(7), r"automata\[0\] needs"),
    (lambda m: m.update(train={"loss": "mse"}), "train.loss"),
    (lambda m: m.update(format="clare.tracker/9"), "format"),
])
def test_metadata_is_checked_against_the_schema(model, edit, match):
    meta = json.loads((model / METADATA).read_text())
    edit(meta)
    (model / METADATA).write_text(json.dumps(meta))
    with pytest.raises(SerializationError, match=match):
        checkpoint.read_model(model)


@pytest.mark.parametrize("edit, match", [
    (lambda s: s.pop("w_e.weight"), "missing"),
    (lambda s: s.update(extra=torch.zeros(1)), "unexpected"),
    (lambda s: s.update({"w_y.bias": torch.zeros(5)}), "has shape"),
    (lambda s: s.update({"w_y.bias": torch.zeros(48, dtype=torch.int32)}), "not a float"),
    (lambda s: s["decoder.2.bias"].fill_(float("inf")), "NaN or infinite"),
])
def test_tensors_are_checked_for_names_shapes_dtypes_and_finiteness(model, edit, match):
    state = load_file(str(model / WEIGHTS))
    edit(state)
    save_file(state, str(model / WEIGHTS))
    with pytest.raises(SerializationError, match=match):
        checkpoint.read_model(model)


def test_metadata_that_is_not_json_or_nested_too_deep(model):
    (model / METADATA).write_bytes(b"\xff\xfe binary")
    with pytest.raises(SerializationError, match="not JSON"):
        checkpoint.read_model(model)
    (model / METADATA).write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(SerializationError):
        checkpoint.read_model(model)


def test_expected_shapes_are_those_of_the_network():
    for start_cell in (False, True):
        config = ModelConfig(n_events=3, dim=8, n_tasks=2, n_states=5, decoder_hidden=4,
                             start_cell=start_cell)
        real = {k: tuple(v.shape) for k, v in TrackerNet(config).state_dict().items()}
        assert checkpoint.expected_shapes(config) == real


def test_nan_weights_make_rollout_exit_1_not_print_nan(capsys, model):
    _nan(model)
    rc, out, err = rollout(capsys, model)
    assert rc == 1 and "nan" not in out.lower() and "NaN or infinite" in err


def test_finite_weights_with_non_finite_outputs_are_an_error(capsys, model):
    """Weights that pass the load check but overflow when stepped: an error, not a NaN row."""
    state = load_file(str(model / WEIGHTS))
    state["decoder.0.weight"].zero_()
    state["decoder.0.bias"].fill_(3e38)  # every hidden unit 3e38: 8 of them sum to inf
    state["decoder.2.weight"].fill_(1.0)
    save_file(state, str(model / WEIGHTS))
    rc, out, err = rollout(capsys, model)
    assert rc == 1 and "non-finite" in err and "Traceback" not in err
    tracker = Tracker.load(model, cache_dir=model / "cache")
    with pytest.raises(DistillError, match="non-finite"):
        tracker.reset(TASK)


def test_good_tiny_model_rolls_out(capsys, model):
    # an untrained model is unsure of every task: --threshold 0 runs it instead of refusing
    rc, out, err = rollout(capsys, model, "--json", "--threshold", "0")
    assert rc == 0, err
    doc = json.loads(out)
    assert len(doc["steps"]) == 3


def test_rollout_with_an_empty_task_is_a_usage_error(capsys, model):
    for task in ("", "   "):
        rc, _, err = run(capsys, "rollout", model, "--task", task, "--word", "found_flag")
        assert rc == 2 and "--task is empty" in err


def test_rollout_with_a_malformed_word_is_a_usage_error(capsys, model):
    rc, _, err = run(capsys, "rollout", model, "--task", TASK, "--word", ",,,")
    assert rc == 2 and "empty event name" in err


def test_verify_certificate_in_a_missing_folder_is_written(capsys, model, tmp_path):
    """The issue: FileNotFoundError after the whole check had run. The folder is created now."""
    out = tmp_path / "missing" / "c.json"
    rc, _, err = run(capsys, *COMMANDS["verify"](model), "--certificate", out)
    assert rc in (0, 1) and "Traceback" not in err, err
    assert json.loads(out.read_text())["schema"].startswith("clare.certificate/1")


def test_verify_certificate_that_cannot_be_written_fails_before_the_check(capsys, model,
                                                                          tmp_path,
                                                                          monkeypatch):
    import clare.verify.verify_model as vm

    def never(*a, **k):
        raise AssertionError("the check ran although its certificate cannot be written")

    monkeypatch.setattr(vm, "verify_tracker", never)
    blocker = tmp_path / "file"
    blocker.write_text("x")
    for bad in (blocker / "c.json", tmp_path):  # under a file; a directory
        rc, _, err = run(capsys, *COMMANDS["verify"](model), "--certificate", bad)
        assert rc == 2 and "certificate" in err and "Traceback" not in err


def test_verify_init_sentences_on_a_binary_file_is_a_usage_error(capsys, model, tmp_path):
    binary = tmp_path / "sentences.txt"
    binary.write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe\x00")
    rc, _, err = run(capsys, *COMMANDS["verify"](model), "--init-sentences", binary)
    assert rc == 2 and "not a UTF-8 text file" in err and "Traceback" not in err


def test_save_model_is_atomic_a_crash_leaves_the_old_model(model, monkeypatch):
    """A crash while writing the weights leaves the old files whole and no temp files."""
    before = {p.name: p.read_bytes() for p in model.iterdir() if p.is_file()}
    loaded = checkpoint.read_model(model)

    def crash(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr("clare.distill.checkpoint.save_file", crash)
    with pytest.raises(KeyboardInterrupt):
        save_model(model, loaded.state, {k: v for k, v in loaded.meta.items()
                                         if k != "format"})
    after = {p.name: p.read_bytes() for p in model.iterdir() if p.is_file()}
    assert after == before
    checkpoint.read_model(model)
