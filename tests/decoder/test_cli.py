"""``clare decoder train|eval|show`` end to end (hashing encoder, tiny data) and bad input."""

from __future__ import annotations

import json

import pytest

from clare.cli import main
from clare.explore import describe


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("dec")
    data = d / "pairs.jsonl"
    describe.write_jsonl(describe.generate_dataset(120, 30, seed=0), data)
    model = d / "m"
    args = ["decoder", "train", str(data), "-o", str(model), "--encoder", "hash-64",
            "--epochs", "3", "--hidden", "16", "--cache-dir", str(d / "cache"), "--json"]
    assert main(args) == 0
    return d, data, model


def test_train_writes_weights_metadata_and_heldout_scores(files, capsys):
    d, data, model = files
    meta = json.loads((d / "m.json").read_text())
    assert meta["format"] == "clare-decoder/1" and meta["encoder"] == "hash-64"
    assert meta["hidden"] == [16] and len(meta["history"]["test"]) == 3
    assert meta["history"]["val"] == []  # no validation split: the held-out one is only measured
    assert set(meta["scores"]) == {"heldout", "baseline"}
    assert meta["data"]["train"] == 120 and meta["data"]["heldout"] == 30
    assert (d / "m.safetensors").stat().st_size > 0


def test_eval_prints_decoder_beside_baseline(files, capsys):
    d, data, model = files
    capsys.readouterr()
    assert main(["decoder", "eval", str(model), str(data), "--json",
                 "--cache-dir", str(d / "cache")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["n"] == 30 and out["split"] == "heldout"
    assert set(out["decoder"]) == set(out["baseline"]) >= {"centroid_median", "colour_acc"}
    # three epochs of a 16-unit decoder miss the targets: --check says so with exit 1
    assert main(["decoder", "eval", str(model), str(data), "--check",
                 "--cache-dir", str(d / "cache")]) == 1
    assert "targets missed" in capsys.readouterr().out


def test_show_prints_heads_and_draws_png(files, tmp_path, capsys):
    d, data, model = files
    png = tmp_path / "g.png"
    assert main(["decoder", "show", str(model), "Search the north-east corner for two red "
                 "targets.", "-o", str(png), "--cache-dir", str(d / "cache")]) == 0
    out = capsys.readouterr().out
    assert "colour:" in out and "count:" in out and "confidence:" in out
    assert len([x for x in out.splitlines() if x.startswith("  ")]) == 10
    assert png.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("argv, code, message", [
    (["decoder"], 2, "required"),
    (["decoder", "train", "missing.jsonl", "-o", "m"], 2, "no such data file"),
    (["decoder", "train", "{data}", "-o", "m", "--hidden", "12,x"], 2, "expected sizes"),
    (["decoder", "train", "{data}", "-o", "m", "--epochs", "0"], 2, "--epochs"),
    (["decoder", "train", "{data}", "-o", "m", "--patience", "-1"], 2, "--patience"),
    (["decoder", "train", "{data}", "-o", "/no/such/dir/m"], 2, "no such directory"),
    (["decoder", "train", "{bad}", "-o", "{tmp}/m"], 1, "bad.jsonl:1:1"),
    (["decoder", "eval", "{tmp}/none", "{data}"], 2, "no such decoder"),
    (["decoder", "eval", "{model}", "{data}", "--split", "nope"], 2, "invalid choice"),
    (["decoder", "show", "{model}", "   "], 2, "sentence is empty"),
    (["decoder", "show", "{corrupt}", "go north"], 1, "cannot load the decoder"),
])
def test_bad_input_gets_a_clear_error_and_exit_code(files, tmp_path, capsys, argv, code,
                                                    message):
    d, data, model = files
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"text": "go", "label": {"roi": []}}\n')
    corrupt = tmp_path / "c"
    (tmp_path / "c.json").write_text((d / "m.json").read_text())
    (tmp_path / "c.safetensors").write_bytes(b"\x00" * 16)
    subs = {"{data}": str(data), "{bad}": str(bad), "{tmp}": str(tmp_path),
            "{model}": str(model), "{corrupt}": str(corrupt)}
    argv = [subs.get(a, a) for a in argv]
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    try:
        rc = main(argv)
    except SystemExit as exc:
        rc = exc.code
    assert rc == code
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_train_with_a_validation_split_stops_on_it_and_scores_both(tmp_path, capsys):
    data = tmp_path / "pairs.jsonl"
    describe.write_jsonl(describe.generate_dataset(120, 30, seed=0, n_val=30), data)
    args = ["decoder", "train", str(data), "-o", str(tmp_path / "m"), "--encoder", "hash-64",
            "--epochs", "4", "--hidden", "16", "--patience", "2",
            "--cache-dir", str(tmp_path / "cache"), "--json"]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["val_pairs"] == 30 and out["heldout_pairs"] == 30 and out["train_pairs"] == 120
    meta = json.loads((tmp_path / "m.json").read_text())
    assert set(meta["scores"]) == {"val", "val_baseline", "heldout", "baseline"}
    assert len(meta["history"]["val"]) == len(meta["history"]["test"]) == out["epochs"]
    assert meta["config"]["patience"] == 2
    assert main(["decoder", "eval", str(tmp_path / "m"), str(data), "--split", "val",
                 "--cache-dir", str(tmp_path / "cache"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["n"] == 30


def test_a_pooled_encoder_trains_and_its_recorded_id_reloads_for_eval(files, tmp_path, capsys):
    d, data, _ = files
    enc = "words:hash-16+clauses:hash-8+chash-8"
    model = tmp_path / "pooled"
    assert main(["decoder", "train", str(data), "-o", str(model), "--encoder", enc,
                 "--epochs", "2", "--hidden", "8", "--cache-dir", str(tmp_path / "c"),
                 "--json"]) == 0
    meta = json.loads((tmp_path / "pooled.json").read_text())
    assert meta["encoder"] == enc and meta["config"]["encoder"] == enc
    capsys.readouterr()
    assert main(["decoder", "eval", str(model), str(data), "--json",
                 "--cache-dir", str(tmp_path / "c")]) == 0
    out = json.loads(capsys.readouterr().out)
    # the eval re-encoded with the recorded encoder: the same held-out scores as training's
    assert out["decoder"] == pytest.approx(meta["scores"]["heldout"])


def test_the_default_decoder_encoder_is_defined_once_and_used_by_the_cli():
    import argparse

    from clare.commands.decoder import add_arguments
    from clare.decoder.model import DecoderConfig

    p = argparse.ArgumentParser()
    add_arguments(p)
    args = p.parse_args(["train", "x.jsonl", "-o", "m"])
    assert args.encoder == DecoderConfig().encoder
