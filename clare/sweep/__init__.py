"""Sweeps of distill / verify / export / train-policy jobs over seeds x task families x
settings, on Ray (``clare sweep SPEC.toml``, docs/sweep.md).

:mod:`clare.sweep.spec` reads the spec, :mod:`clare.sweep.jobs` turns it into keyed jobs,
:mod:`clare.sweep.runner` runs them (Ray, or one after another) and skips finished ones,
:mod:`clare.sweep.report` writes the results table and the plot of the spread over seeds. Ray is
an optional dependency (``pip install 'clare[sweep]'``), imported only when a sweep runs on it.
"""

from clare.sweep.jobs import Job, plan
from clare.sweep.spec import SpecError, SweepSpec, load

__all__ = ["Job", "SpecError", "SweepSpec", "load", "plan"]
