"""The pytest plugin's fixtures, used exactly as a user's suite would."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import torch

from clare.verify.emulator import DFAEmulator


def test_clare_check_passes_an_exact_model(clare_check, flag_return_automaton):
    a = flag_return_automaton
    verdicts = clare_check(DFAEmulator(a), a, depth=4, epsilon=0.05, robustness_steps=300)
    assert [v.method for v in verdicts] == ["exhaustive", "statistical", "robustness"]
    assert all(v.passed for v in verdicts)


def test_clare_check_fails_a_test_with_the_counterexample(clare_check, flag_return_automaton):
    a = flag_return_automaton
    model = DFAEmulator(a)
    with torch.no_grad():
        model.transition.weight[2, model.unit("navigate_home", 4)] = 2.0
    with pytest.raises(pytest.fail.Exception, match="decodes 'idle_at_base'"):
        clare_check(model, a, depth=3, epsilon=0.05, robustness_steps=None)


def test_clare_settings_default_to_the_documented_values(clare_settings):
    # this suite is run without --clare-* options
    from clare.verify.settings import DEFAULTS

    # the default suite's values, defined once in clare.verify.settings and pinned here
    assert clare_settings == {"depth": DEFAULTS.depth, "epsilon": DEFAULTS.epsilon,
                              "delta": DEFAULTS.delta} == {"depth": 6, "epsilon": 1e-3,
                                                           "delta": 1e-3}


TASK = Path(__file__).resolve().parents[2] / "examples" / "tasks" / "flag_return.clare"

INNER = f"""
from clare.dsl import load_task
from clare.verify.emulator import DFAEmulator


def test_inner(clare_settings, clare_check):
    print("SETTINGS", sorted(clare_settings.items()))
    a = load_task({str(TASK)!r})
    # robustness shortened (not a --clare-* option); depth, epsilon, delta left to the options
    for v in clare_check(DFAEmulator(a), a, robustness_steps=300):
        print("VERDICT", v.method, sorted((k, v.parameters[k]) for k in
              ("depth", "epsilon", "delta") if k in v.parameters))
"""


def test_clare_settings_and_clare_check_honour_the_command_line_options(pytester):
    """The options reach both the fixture and the checks clare_check runs when the test names
    none of their parameters (a plugin that ignored them would run depth 6, epsilon 0.001)."""
    pytester.makepyfile(INNER)
    result = pytester.runpytest("-s", "-p", "no:cacheprovider", "--clare-depth", "1",
                                "--clare-epsilon", "0.5", "--clare-delta", "0.25")
    result.assert_outcomes(passed=1)
    lines = [line.rsplit(".py ", 1)[-1] for line in result.outlines]
    assert "SETTINGS [('delta', 0.25), ('depth', 1), ('epsilon', 0.5)]" in lines
    assert "VERDICT exhaustive [('depth', 1)]" in lines
    assert "VERDICT statistical [('delta', 0.25), ('epsilon', 0.5)]" in lines


def test_clare_check_defaults_are_the_default_suite(clare_settings):
    # regression (issue 18): the fixture ran depth 4, epsilon 0.01 and no long runs while
    # `clare verify` ran depth 6, epsilon 0.001 and 10^4-step runs; a drifting model passed it
    from clare.verify.settings import DEFAULTS

    assert clare_settings == {"depth": DEFAULTS.depth, "epsilon": DEFAULTS.epsilon,
                              "delta": DEFAULTS.delta}
    assert DEFAULTS.robustness_steps == 10_000 and DEFAULTS.mean_length > 16


def test_plugin_module_does_not_import_torch():
    code = ("import sys, clare.verify.pytest_plugin, clare.verify.strategies; "
            "print('torch' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_clare_strategies_fixture_draws_walks(clare_strategies, flag_return_automaton):
    # Regression: the assertion pinned the shrunk word to at most 3 steps, but how far hypothesis
    # shrinks depends on its database and seed; a clean CI clone got a 4-step word.
    from hypothesis import HealthCheck, find, settings

    a = flag_return_automaton
    word = find(clare_strategies.walks(a, max_length=6),
                lambda w: a.names(a.run(w))[-1] == "idle_at_base",
                settings=settings(database=None, derandomize=True,
                                  suppress_health_check=list(HealthCheck)))
    path = a.names(a.run(word))
    assert path[-1] == "idle_at_base" and 2 <= len(word) <= 6
    # the way home: the flag is found before the base is reached
    home = path.index("idle_at_base")
    assert "navigate_home" in path[:home]
    assert all(step <= set(a.events) for step in word)
