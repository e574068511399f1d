"""Options defined once (issue 15, item 2): the same defaults, flag names and range checks in
every command that has them, and progress bars (item 9) on stderr, off with ``-q``."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from clare import progress
from clare.cli import build_parser, main

ROOT = Path(__file__).resolve().parents[1]
TASK = str(ROOT / "examples/tasks/flag_return.clare")


def _parse(*argv: str):
    return build_parser(argv[0]).parse_args(list(argv))


def test_distill_pipeline_and_verify_share_their_defaults_with_the_configs():
    from clare.commands.options import BUDGET
    from clare.distill.refine import RefineConfig
    from clare.distill.train import TrainConfig
    from clare.distill.walks import WalkConfig
    from clare.verify.settings import DEFAULTS

    d = vars(_parse("distill", TASK, "-o", "m"))
    p = vars(_parse("pipeline", TASK, "-o", "r"))
    v = vars(_parse("verify", "m"))
    training = ["encoder", "budget", "seed", "max_steps", "batch_size", "lr", "grounding",
                "weight_decay", "init_weight", "start_cell", "reject_weight", "decoder_hidden",
                "eval_every", "patience", "walks", "random_start", "val_walks", "refine_rounds",
                "threads"]
    assert {k: d[k] for k in training} == {k: p[k] for k in training}
    checks = ["depth", "epsilon", "delta", "robustness_steps", "extract", "seed", "threads"]
    assert {k: p[k] for k in checks} == {k: v[k] for k in checks}
    t = TrainConfig()
    assert (p["budget"], p["max_steps"], p["walks"], p["refine_rounds"]) == (
        BUDGET, t.max_steps, WalkConfig().walks, RefineConfig().rounds)
    # one statistical epsilon: the default suite's (the pipeline used to say 1e-4)
    assert (p["epsilon"], p["delta"], p["depth"]) == (DEFAULTS.epsilon, DEFAULTS.delta,
                                                      DEFAULTS.depth) == (1e-3, 1e-3, 6)


@pytest.mark.parametrize("command", ["distill", "pipeline"])
def test_no_grounding_means_no_nl_initialised_walks_in_both_commands(command):
    from clare.commands.options import training_configs

    data, train, _ = training_configs(_parse(command, TASK, "-o", "x", "--grounding", "0"))
    assert (train.grounding, data.walks.random_start) == (0.0, 0.0)
    data, _, _ = training_configs(_parse(command, TASK, "-o", "x"))
    assert data.walks.random_start == 0.25


@pytest.mark.parametrize("command", ["distill", "pipeline"])
def test_both_commands_train_refusals_by_default_and_no_refusals_turns_them_off(command):
    """The recipe's sentences to refuse (off-topic orders, orders naming two tasks) are on in
    both training commands, so a default model refuses them (issue 12); ``--no-refusals`` is
    the old recipe."""
    from clare.commands.options import training_configs
    from clare.distill.hold import RECIPE

    data, _, _ = training_configs(_parse(command, TASK, "-o", "x"))
    assert data.engine_refusals is True is RECIPE["engine_refusals"]
    assert data.engine_sentences > 0
    data, _, _ = training_configs(_parse(command, TASK, "-o", "x", "--no-refusals"))
    assert data.engine_refusals is False
    data, _, _ = training_configs(_parse(command, TASK, "-o", "x", "--refusals"))
    assert data.engine_refusals is True


@pytest.mark.parametrize("bad", [["--epsilon", "2"], ["--delta", "0"], ["--depth", "-1"],
                                 ["--robustness-steps", "-5"], ["--random-start", "1.5"],
                                 ["--budget", "0"], ["--refine-rounds", "-1"],
                                 ["--grounding", "2"], ["--threads", "0"]])
def test_pipeline_range_checks_are_verify_and_distill_ones(tmp_path, capsys, bad):
    """Regression: the pipeline lacked verify's range checks (a bad epsilon failed after the
    training, or not at all). Now it is exit 2 before anything is written."""
    run = tmp_path / "run"
    assert main(["pipeline", TASK, "-o", str(run), *bad]) == 2
    assert "error" in capsys.readouterr().err
    assert not run.exists()


def test_verify_keeps_its_range_checks(tmp_path, capsys):
    (tmp_path / "m").mkdir()
    assert main(["verify", str(tmp_path / "m"), "--epsilon", "2"]) == 2
    assert "--epsilon and --delta must lie in (0, 1)" in capsys.readouterr().err


@pytest.mark.parametrize("command", ["distill", "pipeline", "compile", "show", "export",
                                     "sentences", "translate", "paraphrase", "train-policy"])
def test_every_output_option_is_o_out_and_the_old_output_spelling_still_parses(command):
    parser = build_parser(command)
    sub = next(a for a in parser._actions if a.dest == "command").choices[command]
    (out,) = [a for a in sub._actions if "-o" in a.option_strings]
    assert out.option_strings == ["-o", "--out"]  # what --help shows
    assert sub._option_string_actions["--output"] is out  # the old spelling still parses
    assert "--output" not in sub.format_help() and "--out" in sub.format_help()


def test_distill_old_steps_spelling_still_parses():
    assert _parse("distill", TASK, "-o", "m", "--steps", "7").max_steps == 7


def test_every_command_takes_q(capsys):
    assert main(["check", TASK, "-q"]) == 0
    assert progress.is_quiet()
    assert main(["check", TASK]) == 0
    assert not progress.is_quiet()


def test_progress_bars_go_to_stderr_and_q_silences_them(capsys, monkeypatch):
    monkeypatch.setenv("CLARE_PROGRESS", "1")
    progress.set_quiet(False)
    with progress.bar(3, "verify", unit="check") as b:
        b.update(3)
    out, err = capsys.readouterr()
    assert out == "" and "verify" in err and "/3 " in err and "check/s" in err
    progress.set_quiet(True)
    try:
        with progress.bar(3, "verify") as b:
            b.update(3)
        assert capsys.readouterr() == ("", "")
    finally:
        progress.set_quiet(False)
    monkeypatch.delenv("CLARE_PROGRESS")
    assert not progress.enabled()  # stderr is not a terminal here: no bar by default


def test_verify_shows_a_bar_on_stderr_and_stdout_stays_the_same(tiny_model, tmp_path, capsys,
                                                               monkeypatch):
    argv = ["verify", str(tiny_model), "--depth", "2", "--epsilon", "0.2", "--delta", "0.2",
            "--robustness-steps", "20", "--json", "--certificate", str(tmp_path / "c.json")]
    code = main([*argv, "-q"])
    quiet_out, quiet_err = capsys.readouterr()
    assert quiet_err == ""
    monkeypatch.setenv("CLARE_PROGRESS", "1")
    assert main(argv) == code
    out, err = capsys.readouterr()
    assert "verify" in err and "check" in err  # the bar: what, and how far
    strip = lambda doc: [{k: v for k, v in c.items() if k != "created"}  # noqa: E731
                         for c in json.loads(doc)["certificates"]]
    assert len(strip(out)) == len(strip(quiet_out))
    assert [c["passed"] for c in strip(out)] == [c["passed"] for c in strip(quiet_out)]
