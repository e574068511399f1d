"""How a tracker starts from a sentence (issue 12, item 3), defined once for ``Tracker.reset``,
``clare verify --starts`` and the pipeline.

- ``snap``: the sentence is decoded to a (task, state), and the tracker goes on from that state's
  canonical start (the task's own sentence as context, h0 = E(the state's description)), the
  start every check of ``clare verify`` runs from; so what runs after an operator's sentence is
  exactly what was verified, and a sentence is right or wrong as a whole, at step 0.
- ``raw``: the tracker goes on from the sentence's own hidden state (thesis 4.5), whose dynamics
  differ a little from sentence to sentence.
"""

START_MODES = ("snap", "raw")
START_MODE = "snap"


def snapping(snap: bool | None) -> bool:
    """Whether a reset snaps: ``snap`` as given, or :data:`START_MODE` when None."""
    return START_MODE == "snap" if snap is None else snap
