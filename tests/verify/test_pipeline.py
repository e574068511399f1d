"""``clare pipeline``: compile, distil, verify, report; a re-run reuses finished stages."""

from __future__ import annotations

import contextlib
import io
import json
import re
import shutil
from pathlib import Path

import pytest

from clare.cli import main

ROOT = Path(__file__).resolve().parents[2]
TASKS = [str(ROOT / "examples/tasks/flag_return.clare"),
         str(ROOT / "examples/tasks/flag_defend.clare")]
QUICK = ["--encoder", "hash-32", "--budget", "30", "--max-steps", "30", "--walks", "100",
         "--depth", "2", "--epsilon", "0.1", "--delta", "0.1", "--robustness-steps", "50",
         "--refine-rounds", "1"]


@pytest.fixture(scope="module")
def first_run(tmp_path_factory) -> tuple[Path, Path, int, str]:
    """One QUICK pipeline run shared by the tests below (each copies it before running again):
    its run directory, its cache, its exit code and what it printed."""
    base = tmp_path_factory.mktemp("pipeline")
    cache, run = base / "cache", base / "run"
    printed = io.StringIO()
    with pytest.MonkeyPatch.context() as mp, contextlib.redirect_stdout(printed):
        mp.setenv("CLARE_CACHE_DIR", str(cache))
        code = main(["pipeline", *TASKS, "-o", str(run), *QUICK])
    return run, cache, code, printed.getvalue()


def _copy(first_run, tmp_path: Path, monkeypatch) -> Path:
    """A copy of the shared run directory to run again, with the shared cache."""
    run, cache, _code, _out = first_run
    monkeypatch.setenv("CLARE_CACHE_DIR", str(cache))
    return Path(shutil.copytree(run, tmp_path / "run"))


def test_pipeline_writes_a_self_contained_report_and_reuses_stages(first_run, tmp_path, capsys,
                                                                   monkeypatch):
    run = _copy(first_run, tmp_path, monkeypatch)
    code, out = first_run[2], first_run[3]
    cert = json.loads((run / "certificate.json").read_text())
    # 30 training steps do not make the automata yet: the checks find counterexamples, the
    # certificate says so and the command exits 1 (input failed a check)
    checks = [c for doc in cert["certificates"] for c in doc["checks"]]
    assert {c["method"] for c in checks} >= {"exhaustive", "statistical"}
    assert not all(c["passed"] for c in checks)
    assert cert["passed"] is False and code == 1
    assert "distill: done" in out
    page = (run / "report.html").read_text()
    # both automata drawn inline: a system dot or the graphviz-pure dependency always draws
    assert page.count("<svg") == 2
    assert "data:image/png;base64," in page  # training curves inline
    assert not re.search(r"""(src|href)=["'](?!data:)""", page)  # nothing external
    assert "flag_return" in page and "Counterexample" in page
    md = (run / "report.md").read_text()
    assert "## flag_defend" in md and "| t | events | spec | tracker |" in md
    assert (run / "automata" / "flag_return.json").is_file()
    stages = json.loads((run / "stages.json").read_text())
    assert set(stages) == {"distill", "verify"}

    code2 = main(["pipeline", *TASKS, "-o", str(run), *QUICK])
    out2 = capsys.readouterr().out
    assert code2 == code
    assert "distill: cached" in out2 and "verify: checking" not in out2
    assert json.loads((run / "certificate.json").read_text())["passed"] == cert["passed"]


def test_pipeline_stops_on_task_errors(tmp_path, capsys):
    bad = tmp_path / "bad.clare"
    bad.write_text('TASK = "x"\nEVENTS = ["a"]\nSTATES = {"s": "S."}\nINITIAL = "t"\n'
                   'ACCEPTING = []\nDELTA = {"s": "s"}\n')
    assert main(["pipeline", str(bad), "-o", str(tmp_path / "run")]) == 1
    out = capsys.readouterr().out
    assert "bad.clare:4" in out and "nothing was trained" in out
    assert main(["pipeline", str(tmp_path / "missing.clare"), "-o", str(tmp_path / "r")]) == 2


def test_pipeline_rerun_with_other_training_settings_retrains_the_model(first_run, tmp_path,
                                                                       capsys, monkeypatch):
    # regression: a finished run dir re-run with another seed (or after clare's training
    # defaults changed) hit "checkpoint of another run" instead of training the new model
    run = _copy(first_run, tmp_path, monkeypatch)
    first = json.loads((run / "model" / "model.json").read_text())["seed"]
    capsys.readouterr()
    code = main(["pipeline", *TASKS, "-o", str(run), *QUICK, "--seed", "1"])
    out = capsys.readouterr().out
    assert code in (0, 1), out
    assert "distill: done" in out
    assert (first, json.loads((run / "model" / "model.json").read_text())["seed"]) == (0, 1)


def test_pipeline_cache_keys_follow_the_stage_configs(first_run, tmp_path, capsys, monkeypatch):
    """The keys are derived from each stage's typed config and inputs (no hand-bumped tag): a
    change of a verification setting re-runs verify only; the distilled model is reused."""
    run = _copy(first_run, tmp_path, monkeypatch)
    stages = json.loads((run / "stages.json").read_text())
    main(["pipeline", *TASKS, "-o", str(run), *QUICK, "--depth", "3"])
    out = capsys.readouterr().out
    assert "distill: cached" in out and "verify: checking" in out
    again = json.loads((run / "stages.json").read_text())
    assert again["distill"] == stages["distill"]
    assert again["verify"]["key"] != stages["verify"]["key"]
    cert = json.loads((run / "certificate.json").read_text())
    assert {c["parameters"]["depth"] for d in cert["certificates"] for c in d["checks"]
            if c["method"] == "exhaustive"} == {3}
