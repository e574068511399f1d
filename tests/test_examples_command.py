"""``clare examples``: copies the bundled examples, never overwriting without --force."""

from __future__ import annotations

from pathlib import Path

from clare.cli import main

ROOT = Path(__file__).resolve().parents[1]


def test_examples_copies_the_bundle_and_refuses_to_overwrite(tmp_path, capsys):
    assert main(["examples", str(tmp_path / "ex")]) == 0
    task = tmp_path / "ex" / "tasks" / "flag_return.clare"
    assert task.read_bytes() == (ROOT / "examples" / "tasks" / "flag_return.clare").read_bytes()
    task.write_text("mine")
    assert main(["examples", str(tmp_path / "ex")]) == 2
    assert "already in" in capsys.readouterr().err
    assert task.read_text() == "mine"                    # nothing already written is lost
    assert main(["examples", str(tmp_path / "ex"), "--force"]) == 0
    assert task.read_bytes() == (ROOT / "examples" / "tasks" / "flag_return.clare").read_bytes()


def test_examples_list_and_usage(tmp_path, capsys):
    assert main(["examples", "--list"]) == 0
    listed = capsys.readouterr().out.split()
    assert "tasks/four_flags_red.clare" in listed and "envs/four_flags.toml" in listed
    assert main(["examples"]) == 2
    (tmp_path / "f").write_text("x")
    assert main(["examples", str(tmp_path / "f")]) == 2
