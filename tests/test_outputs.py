"""clare.outputs (issue 14): output paths are checked before the work, and files are written
atomically, so a crash never leaves half a file (task file, certificate, model, IR)."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from clare import outputs
from clare.cli import main
from clare.errors import UsageError

TASK = Path(__file__).resolve().parents[1] / "examples" / "tasks" / "flag_return.clare"


def test_check_writable_accepts_new_and_existing_files(tmp_path):
    assert outputs.check_writable(tmp_path / "new.json") == tmp_path / "new.json"
    assert outputs.check_writable(tmp_path / "a" / "b" / "new.json")  # folders to be made
    (tmp_path / "old.json").write_text("x")
    assert outputs.check_writable(tmp_path / "old.json")


@pytest.mark.parametrize("bad, match", [
    (lambda t: t, "is a directory"),
    (lambda t: t / "file" / "c.json", "is not a directory"),
    (lambda t: "", "does not name a file"),
    (lambda t: t / "..", "does not name a file"),
])
def test_check_writable_refuses_what_cannot_be_written(tmp_path, bad, match):
    (tmp_path / "file").write_text("x")
    with pytest.raises(UsageError, match=match):
        outputs.check_writable(bad(tmp_path))


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write anywhere")
def test_check_writable_refuses_a_read_only_folder(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        with pytest.raises(UsageError, match="not writable"):
            outputs.check_writable(ro / "c.json")
    finally:
        ro.chmod(0o700)


def test_check_writable_without_force_refuses_an_existing_file(tmp_path):
    (tmp_path / "x").write_text("x")
    with pytest.raises(UsageError, match="--force"):
        outputs.check_writable(tmp_path / "x", force=False)


def test_a_crash_while_writing_leaves_the_old_file_and_no_temp_file(tmp_path, monkeypatch):
    target = tmp_path / "cert.json"
    target.write_text("old")

    def crash(*_a, **_k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(outputs.os, "replace", crash)
    with pytest.raises(UsageError, match="No space left"):
        outputs.write_text(target, "new")
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cert.json"]


def test_an_interrupt_inside_the_writer_leaves_nothing_behind(tmp_path):
    def writer(tmp: Path) -> None:
        tmp.write_bytes(b"half")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        outputs.write_with(tmp_path / "model.safetensors", writer)
    assert list(tmp_path.iterdir()) == []


def test_written_files_get_the_usual_mode_not_the_temp_files_0600(tmp_path):
    path = outputs.write_text(tmp_path / "a" / "task.clare", "TASK = 'x'\n")
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~mask
    path.chmod(0o640)
    outputs.write_text(path, "again\n")  # an existing file keeps its mode
    assert stat.S_IMODE(path.stat().st_mode) == 0o640
    assert path.read_text() == "again\n"


def test_compile_to_a_directory_is_a_usage_error_before_compiling(tmp_path, capsys):
    rc = main(["compile", str(TASK), "-o", str(tmp_path)])
    assert rc == 2 and "is a directory" in capsys.readouterr().err
    rc = main(["compile", str(TASK), "-o", str(tmp_path / "ir" / "flag.json")])
    assert rc == 0 and (tmp_path / "ir" / "flag.json").is_file()


def test_pipeline_out_that_is_a_file_is_a_usage_error_not_a_traceback(tmp_path, capsys):
    blocker = tmp_path / "run"
    blocker.write_text("x")
    rc = main(["pipeline", str(TASK), "-o", str(blocker)])
    assert rc == 2 and "is a file, not a folder" in capsys.readouterr().err


def test_distill_output_that_is_a_file_is_a_usage_error_before_training(tmp_path, capsys):
    blocker = tmp_path / "model"
    blocker.write_text("x")
    rc = main(["distill", str(TASK), "-o", str(blocker), "--encoder", "hash-16"])
    assert rc == 2 and "is a file, not a model directory" in capsys.readouterr().err
