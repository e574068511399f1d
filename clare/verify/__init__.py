"""Verification: a learned tracker checked against its DFA (DEVELOPERS.md, stage 4).

The entry point is :func:`check` (``clare.verify.check(model, automaton, **settings) ->
Report``), with :func:`wrap` for a torch cell plus decoder; the default suite is
:data:`clare.verify.settings.DEFAULTS`.

One module per job; every checker returns a :class:`~clare.verify.counterexample.Verdict` whose
``counterexample`` (a word on which the tracker and the DFA really disagree, confirmed on the
tracker itself) is None when the check passed:

- :mod:`.api` (:func:`check`, :class:`~.api.Report`), :mod:`.model` (the model API,
  :func:`wrap`), :mod:`.settings` (the defaults, once), :mod:`.shrink` (counterexample shrinking);
- :mod:`.sul`: the batched system-under-test protocol, the exact :class:`~.sul.DFASUL` and the
  :class:`~.sul.TorchSUL` adapter; :mod:`.tracker` adapts a ``clare.distill`` tracker;
  :mod:`.emulator` is a hand-built torch network that emulates a DFA exactly; :mod:`.pair`
  compares a spec with a system;
- checkers: :mod:`.rollout`, :mod:`.exhaustive`, :mod:`.statistical`, :mod:`.extract` (L*),
  :mod:`.robustness`; :mod:`.suite` runs them all; :mod:`.walks` is the stated distribution;
- :mod:`.certificate` (JSON + summary), :mod:`.report` (HTML/Markdown), :mod:`.verify_model`;
- :mod:`.strategies` (hypothesis) and :mod:`.pytest_plugin` (the ``clare_check`` fixture) for
  users' own test suites.

Importing ``clare.verify`` imports nothing heavy (no torch): the pytest plugin loads it everywhere.
"""

from __future__ import annotations

from typing import Any


def check(model: Any, automaton: Any, **settings: Any) -> Any:
    """Check ``model`` against ``automaton`` with the default suite (changed by ``settings``);
    returns a :class:`clare.verify.api.Report`. See :func:`clare.verify.api.check`."""
    from clare.verify.api import check as _check

    return _check(model, automaton, **settings)


def wrap(cell: Any, decoder: Any, **kw: Any) -> Any:
    """A torch cell (``nn.RNNCell``/``GRUCell``/``LSTMCell`` or a callable) and a decoder as a
    checkable model; see :func:`clare.verify.model.wrap`."""
    from clare.verify.model import wrap as _wrap

    return _wrap(cell, decoder, **kw)
