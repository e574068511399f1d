"""How a tracker steps (issue 12), defined once for ``Tracker.step``, ``clare verify --stepping``,
the pipeline and ``clare.runtime``.

- ``snap``: after every event step, each robot's hidden state is replaced by the canonical
  hidden state of the state it decodes to (the start ``clare verify`` checks for that state:
  :meth:`clare.distill.tracker.Tracker.canonical`). The hard form of the state-regularised RNN
  of Wang and Niepert, *State-Regularized Recurrent Neural Networks* (ICML 2019): the tracker
  becomes a finite machine over the task's canonical states, so it cannot drift in a long dwell,
  and :mod:`clare.verify.closure` proves it equal to its DFA on every word by checking each
  canonical state's successor under every event vector.
- ``raw``: ``h' = F(e, h | y)`` as trained (thesis 4.2), whose long runs can drift.

A decoded state that is not a state of the robot's task is not snapped (the raw state goes on,
and its wrong output is what the checks report).
"""

STEP_MODES = ("snap", "raw")
STEP_MODE = "snap"


def snapping_steps(snap: bool | None) -> bool:
    """Whether steps snap: ``snap`` as given, or :data:`STEP_MODE` when None."""
    return STEP_MODE == "snap" if snap is None else snap
