"""clare sweep: spec errors with positions, job keys, the runner (serial and Ray), resume."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from clare.cli import main
from clare.sweep import SpecError, load, plan
from clare.sweep.runner import SerialExecutor, read_result, run

TASKS = Path(__file__).resolve().parents[2] / "examples" / "tasks"

TINY = f"""\
seeds = [0]
stages = ["distill", "verify"]

[families]
ctf = ["{TASKS}/flag_return.clare", "{TASKS}/flag_defend.clare"]

[distill]
encoder = "hash-32"
max-steps = 20
eval-every = 10
walks = 40
val-walks = 10
decoder-hidden = 16
no-paraphrases = true
refine-rounds = 0
dwell-walks = 0
engine-sentences = 0

[verify]
depth = 2
epsilon = 0.3
robustness-steps = 0
"""


def _spec(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


# -- the spec ------------------------------------------------------------------------------------

def test_invalid_toml_is_reported_at_its_line_and_column(tmp_path):
    p = _spec(tmp_path, TINY.replace("max-steps = 20", "max-steps = = 20"))
    with pytest.raises(SpecError) as err:
        load(p)
    line = TINY.splitlines().index("max-steps = 20") + 1
    assert err.value.message.startswith(f"{p}:{line}:")
    assert "not valid TOML" in err.value.message


def test_an_unknown_option_is_reported_at_its_key(tmp_path):
    p = _spec(tmp_path, TINY.replace("walks = 40", "walkz = 40"))
    with pytest.raises(SpecError) as err:
        load(p)
    line = TINY.splitlines().index("walks = 40") + 1
    assert err.value.message == f"{p}:{line}:1: clare distill has no option --walkz"


def test_a_bad_option_value_names_its_table(tmp_path):
    p = _spec(tmp_path, TINY.replace("depth = 2", 'depth = "deep"'))
    with pytest.raises(SpecError) as err:
        load(p)
    line = TINY.splitlines().index("[verify]") + 1
    assert err.value.message.startswith(f"{p}:{line}:1: clare verify: argument --depth")


@pytest.mark.parametrize("edit, expect", [
    (("seeds = [0]", "seeds = [0, 0]"), ":1:1: seeds repeat"),
    (("seeds = [0]", "seed = [0]"), ":1:1: unknown key 'seed'"),
    (('stages = ["distill", "verify"]', 'stages = ["verify"]'), ":2:1: verify needs the model"),
    (("flag_defend.clare", "no_such_task.clare"), ":5:1: no task file"),
    (("walks = 40", "output = 'x'"), ":11:1: the sweep sets --output itself"),
])
def test_spec_mistakes_are_reported_with_file_line_col(tmp_path, edit, expect):
    p = _spec(tmp_path, TINY.replace(*edit))
    with pytest.raises(SpecError) as err:
        load(p)
    assert err.value.message.startswith(f"{p}{expect}"), err.value.message


def test_cli_exits_2_with_the_position_of_a_bad_spec(tmp_path, capsys):
    p = _spec(tmp_path, TINY.replace("walks = 40", "walkz = 40"))
    assert main(["sweep", str(p), "--serial"]) == 2
    assert f"{p}:11:1: clare distill has no option --walkz" in capsys.readouterr().err


def test_missing_ray_is_a_usage_error_with_the_install_hint(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    assert main(["sweep", str(_spec(tmp_path, TINY)), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "Ray, which is not installed" in err and "pip install 'clare[sweep]'" in err
    assert not (tmp_path / "out").exists()


# -- job keys ------------------------------------------------------------------------------------

def test_job_keys_follow_what_determines_the_result(tmp_path):
    base = plan(load(_spec(tmp_path, TINY)), tmp_path / "out")
    assert [j.stage for j in base] == ["distill", "verify"]
    assert base[1].needs == base[0].key and base[0].needs is None
    same = plan(load(_spec(tmp_path, TINY)), tmp_path / "elsewhere")
    assert [j.key for j in same] == [j.key for j in base]  # not the output directory
    other = plan(load(_spec(tmp_path, TINY.replace("max-steps = 20", "max-steps = 21"))), tmp_path)
    assert other[0].key != base[0].key and other[1].key != base[1].key  # verify needs it
    deeper = plan(load(_spec(tmp_path, TINY.replace("depth = 2", "depth = 3"))), tmp_path)
    assert deeper[0].key == base[0].key and deeper[1].key != base[1].key
    two = plan(load(_spec(tmp_path, TINY.replace("seeds = [0]", "seeds = [0, 1]"))), tmp_path)
    assert len(two) == 4 and two[0].key == base[0].key and two[2].key != base[0].key


def test_settings_are_a_grid_axis_and_cuda_jobs_request_a_gpu(tmp_path):
    text = TINY.replace('stages = ["distill", "verify"]', 'stages = ["distill"]').split(
        "[verify]")[0] + "\n[settings.a.distill]\nlr = 0.01\n\n[settings.b.distill]\nlr = 0.02\n"
    jobs = plan(load(_spec(tmp_path, text)), tmp_path / "out")
    assert [(j.setting, j.argv[j.argv.index("--lr") + 1]) for j in jobs] == [("a", "0.01"),
                                                                             ("b", "0.02")]
    assert all(j.resources.gpus == 0 for j in jobs)
    gpu = text.replace("[distill]", "[resources.distill]\ngpus = 1\n\n[distill]")
    assert all(j.resources.gpus == 1 for j in plan(load(_spec(tmp_path, gpu)), tmp_path))


# -- running ------------------------------------------------------------------------------------

def test_serial_sweep_runs_two_jobs_and_resume_skips_done_ones(tmp_path):
    spec = load(_spec(tmp_path, TINY))
    out = tmp_path / "out"
    jobs = plan(spec, out)
    results, skipped, _ = run(jobs, SerialExecutor())
    assert skipped == []
    d, v = (results[j.key] for j in jobs)
    assert d["status"] == "ok" and 0 <= d["metrics"]["state_acc"] <= 1
    assert v["status"] in ("ok", "check-failed") and isinstance(v["metrics"]["passed"], bool)
    cert = json.loads((Path(jobs[1].workdir) / "certificate.json").read_text())
    assert cert["passed"] == v["metrics"]["passed"]
    assert read_result(jobs[0])["key"] == jobs[0].key
    # resume: both are done, nothing runs
    again, skipped, _ = run(jobs, SerialExecutor())
    assert sorted(skipped) == sorted(j.key for j in jobs) and again == results
    # a verify whose result is gone runs again; its distill is not run again
    (Path(jobs[1].workdir) / "result.json").unlink()
    mtime = (Path(jobs[0].workdir) / "result.json").stat().st_mtime_ns
    lines: list[str] = []
    _, skipped, _ = run(jobs, SerialExecutor(), lines.append)
    assert skipped == [jobs[0].key] and read_result(jobs[1]) is not None
    assert (Path(jobs[0].workdir) / "result.json").stat().st_mtime_ns == mtime
    assert lines[0].startswith("2 jobs: 1 done already (skipped), 1 to run")


def test_a_failed_job_blocks_its_dependants_and_is_not_marked_done(tmp_path):
    spec = load(_spec(tmp_path, TINY.replace('encoder = "hash-32"',
                                            'encoder = "/no/such/encoder"')))
    jobs = plan(spec, tmp_path / "out")
    results, _, _ = run(jobs, SerialExecutor())
    d, v = (results[j.key] for j in jobs)
    assert d["status"] == "error" and d["exit"] != 0 and d["error"]
    assert v["status"] == "blocked" and not Path(jobs[1].workdir).exists()
    assert read_result(jobs[0]) is None  # an error is run again on resume


@pytest.mark.slow
def test_ray_sweep_cli_writes_the_table_and_the_plot(tmp_path, capsys):
    pytest.importorskip("ray")
    spec = _spec(tmp_path, TINY)
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--workers", "2", "-o", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["executor"] == "local ray, 2 CPUs" and len(doc["rows"]) == 1
    row = doc["rows"][0]
    assert row["distill.status"] == "ok" and row["verify.status"] in ("ok", "check-failed")
    assert (out / "results.md").read_text().count("| ctf | default |") == 2
    assert (out / "spread.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # resumed on Ray: everything is done, nothing is submitted
    assert main(["sweep", str(spec), "--workers", "2", "-o", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["skipped"] == 2
