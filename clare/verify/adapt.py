"""Turn whatever a user hands the checkers into a :class:`~clare.verify.pair.Pair`."""

from __future__ import annotations

from typing import Any

from clare.automata.automaton import Automaton
from clare.errors import VerificationError
from clare.verify.pair import Pair
from clare.verify.sul import TorchSUL

_SUL_METHODS = ("initial", "step", "output", "take")
_MODEL_METHODS = ("initial_hidden", "step_hidden", "decode")


def pair_for(system: Any, automaton: Automaton) -> Pair:
    """``system`` against ``automaton``: a Pair as is; a BatchedSUL; a distilled Tracker (checked
    on the task of ``automaton``); or a model with the low-level API of
    :mod:`clare.verify.model` (its ``events`` and ``labels`` attributes, else the automaton's;
    sentence input only if it declares ``takes_sentences = True``)."""
    if isinstance(system, Pair):
        return system
    if all(hasattr(system, m) for m in _SUL_METHODS) and hasattr(system, "labels"):
        return Pair(automaton, system)
    if hasattr(system, "family") and hasattr(system, "reset"):
        from clare.verify.tracker import TrackerSUL

        return Pair(automaton, TrackerSUL(system, automaton))
    if all(hasattr(system, m) for m in _MODEL_METHODS):
        events = getattr(system, "events", automaton.events)
        labels = getattr(system, "labels", [s.name for s in automaton.states])
        descriptions = {s.name: s.description for s in automaton.states}
        return Pair(automaton, TorchSUL(system, events, labels, descriptions))
    name = type(system).__name__
    if name in ("RNNCell", "GRUCell", "LSTMCell") or callable(system):
        raise VerificationError(
            f"cannot check a bare {name}: clare needs a decoder too",
            hint="wrap it: clare.verify.wrap(cell, decoder) (decoder: h -> logits over states)",
        )
    raise VerificationError(
        f"cannot check a {name}: expected a model with initial_hidden(batch), "
        "step_hidden(h, events) and decode(h), a Tracker, or a BatchedSUL",
        hint="wrap a torch cell and its decoder with clare.verify.wrap(cell, decoder)",
    )
