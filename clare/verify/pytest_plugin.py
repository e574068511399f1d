"""clare's pytest plugin (registered through the ``pytest11`` entry point).

Kept import-light: it must not import torch, since it loads in every pytest run of every project
that has clare installed. Everything heavy is imported inside the fixtures.

Fixtures:

- ``clare_check``: ``clare_check(system, automaton, **settings)`` runs ``clare.verify.check``
  (the default suite of :mod:`clare.verify.settings`: exhaustive depth 6, statistical
  epsilon = delta = 1e-3 over long geometric words, 10^4-step coverage and dwell runs; any
  ``SuiteConfig`` field as a keyword, e.g. ``extract=True``) and fails the test with the
  counterexamples when any is found; returns the :class:`clare.verify.api.Report`. ``system`` is
  anything ``clare.verify.check`` accepts: a model with ``initial_hidden(batch)`` /
  ``step_hidden(h, events)`` / ``decode(h)`` (sentence starts only if it declares
  ``takes_sentences = True``), a ``clare.verify.wrap``-ed cell and decoder, a distilled
  ``Tracker`` (checked against ``automaton``, one task of its family), or a BatchedSUL.
- ``clare_strategies``: the module :mod:`clare.verify.strategies` (hypothesis strategies for
  event vectors, words, coverage-biased walks, random automata and task files).
- ``clare_settings``: the settings the command line gives ``clare_check``: ``--clare-depth``,
  ``--clare-epsilon``, ``--clare-delta`` (each left out: the default suite's value, from
  :mod:`clare.verify.settings`, the one place the defaults are defined).
"""

from __future__ import annotations

from typing import Any

import pytest

#: the suite settings the command line can change, and their options
OPTIONS = {"depth": ("--clare-depth", int, "exhaustive depth"),
           "epsilon": ("--clare-epsilon", float, "statistical epsilon"),
           "delta": ("--clare-delta", float, "statistical delta")}


def pytest_addoption(parser: Any) -> None:
    from clare.verify.settings import DEFAULTS  # import-light: dataclasses and clare.errors

    group = parser.getgroup("clare", "clare verification checks")
    for name, (flag, kind, what) in OPTIONS.items():
        group.addoption(flag, type=kind, default=None,
                        help=f"{what} of the clare_check fixture (default: the default suite's, "
                        f"{getattr(DEFAULTS, name):g})")


@pytest.fixture
def clare_settings(request: Any) -> dict[str, Any]:
    """The parameters ``clare_check`` runs with unless a call says otherwise: the default suite's
    (:mod:`clare.verify.settings`), changed by the ``--clare-*`` options."""
    from clare.verify.settings import DEFAULTS

    given = {name: request.config.getoption(flag) for name, (flag, _, _) in OPTIONS.items()}
    return {k: getattr(DEFAULTS, k) if v is None else v for k, v in given.items()}


@pytest.fixture
def clare_strategies():
    """:mod:`clare.verify.strategies` (for ``data.draw(...)`` inside ``@given(st.data())``)."""
    from clare.verify import strategies

    return strategies


@pytest.fixture
def clare_check(clare_settings: dict[str, Any]):
    """A function that checks a system against an automaton and fails the test on a
    counterexample (see the module docstring)."""

    def check(system: Any, automaton: Any, **settings: Any):
        from clare.verify.api import check as run_check

        report = run_check(system, automaton, **{**clare_settings, **settings})
        if not report.passed:
            lines = [f"{v.method}: {v.counterexample.describe(0)}" for v in report
                     if not v.passed]
            pytest.fail("clare found counterexamples:\n  " + "\n  ".join(lines), pytrace=False)
        return report

    return check
