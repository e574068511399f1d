"""``clare sentences --explore``: the file it writes, and its usage errors (exit 2)."""

from __future__ import annotations

import json

from clare.cli import main


def test_sentences_explore_writes_train_and_heldout_pairs(tmp_path, capsys):
    out = tmp_path / "e.jsonl"
    assert main(["sentences", "--explore", "40", "--heldout-n", "10", "-o", str(out)]) == 0
    rows = [json.loads(x) for x in out.read_text().splitlines()]
    assert [r["split"] for r in rows].count("train") == 40
    assert [r["split"] for r in rows].count("heldout") == 10
    assert all(r["task"] == "explore" and r["label"]["roi"] for r in rows)
    assert "50 exploration pairs" in capsys.readouterr().out


def test_sentences_explore_usage_errors_exit_2(tmp_path, capsys):
    out = str(tmp_path / "e.jsonl")
    assert main(["sentences", "--explore", "5", "x.clare", "-o", out]) == 2
    assert "no task files" in capsys.readouterr().err
    assert main(["sentences", "--explore", "5", "--heldout-n", "-1", "-o", out]) == 2
    assert main(["sentences", "--explore", "5", "-o", str(tmp_path / "no" / "e.jsonl")]) == 2
    assert main(["sentences", "-o", out]) == 2
    assert "--explore" in capsys.readouterr().err


def test_sentences_explore_val_n_writes_validation_pairs(tmp_path, capsys):
    out = tmp_path / "e.jsonl"
    assert main(["sentences", "--explore", "30", "--val-n", "10", "--heldout-n", "10", "-o",
                 str(out)]) == 0
    splits = [json.loads(x)["split"] for x in out.read_text().splitlines()]
    assert [splits.count(s) for s in ("train", "val", "heldout")] == [30, 10, 10]
    assert "10 validation" in capsys.readouterr().out
    assert main(["sentences", "--explore", "5", "--val-n", "-1", "-o", str(out)]) == 2
    assert "--val-n" in capsys.readouterr().err
