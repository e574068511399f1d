"""Models clare did not train (issue 18): a plain GRUCell + linear decoder trained in the test
(tests/verify/external_models.py), checked through every entry point at the defaults."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from external_models import flag_return, good, missing, short

import clare.verify as cv
from clare.cli import main
from clare.verify import exhaustive, extract, robustness, statistical
from clare.verify.adapt import pair_for
from clare.verify.emulator import DFAEmulator
from clare.verify.settings import DEFAULTS

HERE = Path(__file__).parent
TASK = str(HERE.parents[1] / "examples" / "tasks" / "flag_return.clare")
FLAWED = {"short": short, "missing": missing}


@pytest.fixture(autouse=True)
def _importable(monkeypatch):
    monkeypatch.syspath_prepend(str(HERE))  # `--model external_models:good`


def replay(model: torch.nn.Module, word) -> str:
    """The raw nn.Module stepped by hand over a counterexample's word: its decoded state."""
    a = flag_return()
    with torch.no_grad():
        h = model.initial_hidden(1)
        for step in word:
            x = torch.tensor([[e in step for e in a.events]], dtype=torch.float32)
            h = model.step_hidden(h, x)
        return a.states[int(model.decode(h)[0])].name


def test_good_external_model_passes_check_at_defaults():
    report = cv.check(good(), flag_return())
    assert report.passed, report.summary()
    assert [v.method for v in report] == ["exhaustive", "statistical", "robustness"]
    assert report.config == DEFAULTS
    # regression (issue 18): every model failed at step 0 from sentence starts it cannot take
    assert all(v.parameters["starts"] == [None] for v in report)


def test_good_external_model_passes_the_clare_check_fixture(clare_check):
    assert clare_check(good(), flag_return()).passed


def test_good_external_model_passes_each_checker_and_extraction_at_their_defaults():
    pair = pair_for(good(), flag_return())
    assert exhaustive.check(pair).passed
    assert statistical.check(pair).passed
    assert robustness.check(pair).passed
    x = extract.extract(pair)
    assert x.verdict.passed and x.difference(flag_return()) is None
    assert x.verdict.counts["conformance_walks"] == 3 * DEFAULTS.conformance_words


def test_good_external_model_passes_the_cli_route(capsys):
    assert main(["verify", "--model", "external_models:good", "--task", TASK]) == 0
    assert "PASSED" in capsys.readouterr().out


@pytest.mark.parametrize("name", sorted(FLAWED))
def test_flawed_external_model_fails_at_defaults_with_a_short_cex_that_replays(name):
    model = FLAWED[name]()
    report = cv.check(model, flag_return())
    assert not report.passed
    for cex in report.counterexamples:
        assert cex.confirmed and cex.start is None
        assert len(cex.word) == cex.step <= 12, cex.describe()
        assert replay(model, cex.word) == cex.got != cex.expected


@pytest.mark.parametrize("name", sorted(FLAWED))
def test_flawed_external_model_fails_extraction_and_the_cli(name, capsys, tmp_path):
    model = FLAWED[name]()
    cex = extract.extract(pair_for(model, flag_return())).verdict.counterexample
    assert cex is not None and len(cex.word) <= 12
    assert replay(model, cex.word) == cex.got
    cert = tmp_path / "c.json"
    code = main(["verify", "--model", f"external_models:{name}", "--task", TASK,
                 "--certificate", str(cert), "--robustness-steps", "0"])
    assert code == 1 and "FAIL" in capsys.readouterr().out
    assert not json.loads(cert.read_text())["passed"]


class Exact:
    """flag_return's exact emulator behind the low-level API *without* sentence input."""

    def __init__(self) -> None:
        self.inner = DFAEmulator(flag_return())

    def initial_hidden(self, batch, sentence=None):  # takes one, but does not declare it
        return self.inner.initial_hidden(batch, sentence)

    def step_hidden(self, h, events):
        return self.inner.step_hidden(h, events)

    def decode(self, h):
        return self.inner.decode(h)


def test_no_false_alarm_on_a_model_without_sentence_input(clare_check):
    a = flag_return()
    settings = {"epsilon": 0.05, "robustness_steps": 200}
    assert cv.check(Exact(), a, **settings).passed
    assert clare_check(Exact(), a, **settings).passed
    # the same network declaring sentence input is also checked from every NL start
    declared = cv.check(DFAEmulator(a), a, **settings)
    assert declared.passed and len(declared[0].parameters["starts"]) == 1 + 3 + 6


@pytest.mark.parametrize("cell", [torch.nn.RNNCell, torch.nn.GRUCell, torch.nn.LSTMCell])
def test_wrap_adapts_torch_cells_and_their_counterexamples_replay(cell):
    torch.manual_seed(0)
    a = flag_return()
    c, head = cell(4, 8), torch.nn.Linear(8, 3)
    model = cv.wrap(c, head)
    report = cv.check(model, a, depth=3, epsilon=0.1, robustness_steps=50)
    cex = report.counterexample
    assert cex is not None  # an untrained cell is not the automaton
    with torch.no_grad():
        lstm = cell is torch.nn.LSTMCell
        state = (torch.zeros(1, 8), torch.zeros(1, 8)) if lstm else torch.zeros(1, 8)
        for step in cex.word:
            x = torch.tensor([[e in step for e in a.events]], dtype=torch.float32)
            state = c(x, state)
        out = state[0] if lstm else state
        assert a.states[int(head(out).argmax())].name == cex.got


def test_wrap_of_the_good_model_is_the_good_model():
    m = good()
    wrapped = cv.wrap(m.cell, m.head)
    x = torch.as_tensor(np.random.default_rng(0).random((32, 4)) < 0.5, dtype=torch.float32)
    with torch.no_grad():
        assert torch.equal(wrapped.decode(wrapped.step_hidden(wrapped.initial_hidden(32), x)),
                           m.decode(m.step_hidden(m.initial_hidden(32), x)))


def test_a_bare_cell_is_a_clear_error():
    from clare.errors import VerificationError

    with pytest.raises(VerificationError, match="wrap it"):
        cv.check(torch.nn.GRUCell(4, 8), flag_return())
    from clare.errors import UsageError

    with pytest.raises(UsageError, match="unknown verification setting"):
        cv.check(Exact(), flag_return(), dept=3)


def test_cli_model_route_bad_usage_exits_2(capsys):
    assert main(["verify", "--model", "no_such_module_xyz:f", "--task", TASK]) == 2
    assert main(["verify", "--model", "external_models:good"]) == 2
    assert main(["verify"]) == 2
    assert "--task" in capsys.readouterr().err
