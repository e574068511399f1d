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
