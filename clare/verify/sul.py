"""Systems under test: the small batched protocol every checker of ``clare.verify`` talks to.

In the spirit of AALpy's ``SUL`` (a system is reset, then stepped), but batched: a checker holds
the hidden states of B copies of a system at once, steps them on B event vectors, reads B decoded
outputs, and selects or repeats rows to share prefixes. Two implementations live here: the exact
:class:`DFASUL` (the specification, and a test double) and :class:`TorchSUL`, which adapts any model
exposing the low-level batched API ``initial_hidden`` / ``step_hidden`` / ``decode`` (the distilled
tracker of ``clare.distill``, or the hand-built emulator in :mod:`clare.verify.emulator`).

Outputs are indices into ``labels`` (state names); checkers compare labels by name, so a tracker
over a family's union of states can be checked against one automaton of the family.
"""

from __future__ import annotations

from collections.abc import Sequence
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from clare.automata.automaton import Automaton
from clare.errors import AlphabetMismatch, VerificationError
from clare.threads import torch_threads


@dataclass(frozen=True)
class Start:
    """Where a run starts: at ``state`` (a state name), reached by natural-language initialisation
    with ``sentence`` (thesis 4.5, h0 = g0); ``sentence=None`` means the state's own description.
    A start of ``None`` everywhere in ``clare.verify`` means the initial state with h0 = 0."""

    state: str
    sentence: str | None = None

    def to_dict(self) -> dict[str, Any]:
        return {"state": self.state, "sentence": self.sentence}


@runtime_checkable
class BatchedSUL(Protocol):
    """A system under test with batched hidden states ``H`` (any type: an array, a tensor).

    - ``events``: the names of the event-vector columns ``step`` reads, in order.
    - ``labels``: the names of the output indices ``output`` returns.
    - ``initial(batch, start)``: hidden states of ``batch`` fresh copies (``start=None``: h0).
    - ``step(h, events)``: one step of every copy on ``events`` (a (B, n) bool array).
    - ``output(h)``: the decoded output of every copy, an int array (B,) into ``labels``.
    - ``take(h, idx)``: the rows ``idx`` (an int array; rows may repeat) of a batch.

    Optional: ``takes_sentences`` (default True for a BatchedSUL): False says ``initial`` only
    accepts ``start=None``, so checkers run from the initial state alone.
    """

    events: tuple[str, ...]
    labels: tuple[str, ...]

    def initial(self, batch: int, start: Start | None = None) -> Any: ...

    def step(self, h: Any, events: np.ndarray) -> Any: ...

    def output(self, h: Any) -> np.ndarray: ...

    def take(self, h: Any, idx: np.ndarray) -> Any: ...


def concat(sul: BatchedSUL, hs: Sequence[Any]) -> Any:
    """Hidden-state batches joined along the batch axis (``sul.concat`` if it has one; numpy
    arrays and torch tensors otherwise)."""
    own = getattr(sul, "concat", None)
    if own is not None:
        return own(hs)
    if isinstance(hs[0], np.ndarray):
        return np.concatenate(hs, axis=0)
    import torch

    return torch.cat(list(hs), dim=0)


def projection(source: Sequence[str], target: Sequence[str]) -> np.ndarray:
    """Column indices into ``source`` for each event of ``target`` (for ``V[:, idx]``).

    Raises :class:`AlphabetMismatch` when ``target`` names an event ``source`` lacks."""
    index = {e: i for i, e in enumerate(source)}
    missing = [e for e in target if e not in index]
    if missing:
        raise AlphabetMismatch(
            f"events {missing} are not among the system's events {list(source)}",
            hint="check the tracker against an automaton of its own family",
        )
    return np.asarray([index[e] for e in target], dtype=np.int64)


class DFASUL:
    """The exact system of an automaton: hidden state = state index, output = that state.

    ``events`` may be any superset of the automaton's events (a family's order): extra columns are
    ignored. ``corrupt`` maps (state name, class index) to a wrong target state name, giving a
    deliberately faulty system for tests of the checkers themselves.
    """

    def __init__(
        self,
        automaton: Automaton,
        events: Sequence[str] | None = None,
        corrupt: dict[tuple[str, int], str] | None = None,
    ) -> None:
        self.automaton = automaton
        self.events = tuple(automaton.events if events is None else events)
        self.labels = tuple(s.name for s in automaton.states)
        self._cols = projection(self.events, automaton.events)
        table = np.array(automaton.table, dtype=np.int64)
        for (state, cls), target in (corrupt or {}).items():
            table[automaton.state_index(state), cls] = automaton.state_index(target)
        self.table = table

    def initial(self, batch: int, start: Start | None = None) -> np.ndarray:
        q = self.automaton.initial if start is None else self.automaton.state_index(start.state)
        return np.full(batch, q, dtype=np.int64)

    def step(self, h: np.ndarray, events: np.ndarray) -> np.ndarray:
        classes = self.automaton.classify(np.asarray(events, dtype=bool)[:, self._cols])
        return self.table[h, classes]

    def output(self, h: np.ndarray) -> np.ndarray:
        return np.asarray(h, dtype=np.int64)

    def take(self, h: np.ndarray, idx: np.ndarray) -> np.ndarray:
        return h[np.asarray(idx, dtype=np.int64)]


#: Below this batch size TorchSUL runs torch on one thread: on a busy machine the OpenMP pool
#: turns a microsecond-sized op into milliseconds of spinning.
SMALL_BATCH = 4096


def _threads(batch: int) -> AbstractContextManager[None]:
    """Run torch on one thread for small batches (restored afterwards)."""
    return torch_threads(1) if batch < SMALL_BATCH else nullcontext()


def takes_sentences(model: Any) -> bool:
    """Whether a model with the low-level API declares sentence input: a true class or instance
    attribute ``takes_sentences``. Declared, never guessed from a signature: a model that does
    not say so is checked from its initial state only (``initial_hidden(batch)``)."""
    return getattr(model, "takes_sentences", False) is True


class TorchSUL:
    """Adapter over a torch model with the low-level batched tracker API.

    The model must offer ``initial_hidden(batch) -> Tensor`` (h0),
    ``step_hidden(h, events: Tensor[B, n] float) -> Tensor`` and ``decode(h) -> Tensor[B]``
    (decoded output indices). A model that declares ``takes_sentences = True`` is called
    ``initial_hidden(batch, sentence)`` instead (``None``: h0; a sentence: its embedding, NL
    initialisation) and is checked from NL starts too; ``sentences=`` overrides the declaration.
    Runs under ``torch.no_grad``, on CPU, stepping in chunks of ``chunk`` rows to bound memory.
    """

    def __init__(
        self,
        model: Any,
        events: Sequence[str],
        labels: Sequence[str],
        descriptions: dict[str, str] | None = None,
        chunk: int = 65536,
        sentences: bool | None = None,
    ) -> None:
        self.model = model
        self.events = tuple(events)
        self.labels = tuple(labels)
        self.descriptions = dict(descriptions or {})
        self.chunk = chunk
        self.takes_sentences = takes_sentences(model) if sentences is None else bool(sentences)

    def initial(self, batch: int, start: Start | None = None) -> Any:
        import torch

        if not self.takes_sentences:
            if start is not None:
                raise VerificationError(
                    f"cannot start at {start.state!r}: the model takes no sentence input",
                    hint="set takes_sentences = True on a model whose initial_hidden(batch, "
                    "sentence) accepts one, or check from the initial state only",
                )
            with torch.no_grad(), _threads(batch):
                return self.model.initial_hidden(batch)
        sentence = None
        if start is not None:
            sentence = start.sentence or self.descriptions.get(start.state)
            if sentence is None:
                raise VerificationError(f"no sentence to initialise state {start.state!r} from")
        with torch.no_grad(), _threads(batch):
            return self.model.initial_hidden(batch, sentence)

    def step(self, h: Any, events: np.ndarray) -> Any:
        import torch

        ev = torch.as_tensor(np.asarray(events, dtype=np.float32))
        with torch.no_grad(), _threads(len(ev)):
            if len(ev) <= self.chunk:
                return self.model.step_hidden(h, ev)
            parts = [
                self.model.step_hidden(h[i : i + self.chunk], ev[i : i + self.chunk])
                for i in range(0, len(ev), self.chunk)
            ]
            return torch.cat(parts, dim=0)

    def output(self, h: Any) -> np.ndarray:
        import torch

        with torch.no_grad(), _threads(len(h)):
            return self.model.decode(h).cpu().numpy().astype(np.int64)

    def take(self, h: Any, idx: np.ndarray) -> Any:
        import torch

        return h[torch.as_tensor(np.asarray(idx, dtype=np.int64))]
