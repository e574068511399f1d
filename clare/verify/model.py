"""Your own recurrent network as a model clare can check: the low-level API, and a helper that
wraps a torch cell and a decoder into it.

The API every entry point of :mod:`clare.verify` accepts (batched, torch tensors, no grad)::

    initial_hidden(batch) -> H            # [B, ...] h0
    step_hidden(h, events) -> H           # events: float tensor [B, n], one column per event
    decode(h) -> LongTensor[B]            # the decoded output: an index into `labels`

plus optional attributes ``events`` (the event order of the columns; default the automaton's)
and ``labels`` (the names of the outputs; default the automaton's state names). A model that
grounds h0 in a sentence declares ``takes_sentences = True`` and is called
``initial_hidden(batch, sentence)`` (``None``: h0); only then is it checked from NL starts.

:func:`wrap` builds such a model from ``nn.RNNCell`` / ``nn.GRUCell`` / ``nn.LSTMCell`` (or any
callable ``cell(x, h) -> h``) and a decoder (any callable ``h -> logits [B, K]`` or indices).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from clare.errors import VerificationError


class CellModel:
    """A recurrent cell and a decoder with the low-level API (module docstring).

    An ``nn.LSTMCell``'s state (h, c) travels as one tensor [B, 2H] (h first), so the checkers
    can select and repeat rows of it; the decoder sees h alone."""

    takes_sentences = False

    def __init__(self, cell: Callable, decoder: Callable, h0: Any = None,
                 events: Sequence[str] | None = None, labels: Sequence[str] | None = None,
                 lstm: bool | None = None) -> None:
        import torch

        self.cell, self.decoder = cell, decoder
        self.lstm = isinstance(cell, torch.nn.LSTMCell) if lstm is None else bool(lstm)
        if h0 is None:
            size = getattr(cell, "hidden_size", None)
            if size is None:
                raise VerificationError(
                    f"cannot tell the hidden size of a {type(cell).__name__}",
                    hint="pass h0= (the initial hidden state, a 1-D tensor)")
            h0 = torch.zeros(2 * size if self.lstm else size)
        self.h0 = torch.as_tensor(h0, dtype=torch.float32).reshape(-1)
        if events is not None:
            self.events = tuple(events)
        if labels is not None:
            self.labels = tuple(labels)

    def initial_hidden(self, batch: int):
        return self.h0.expand(batch, -1).clone()

    def step_hidden(self, h, events):
        x = events.float()
        if not self.lstm:
            return self.cell(x, h)
        half = h.shape[1] // 2
        hx, cx = self.cell(x, (h[:, :half], h[:, half:]))
        import torch

        return torch.cat([hx, cx], dim=1)

    def decode(self, h):
        if self.lstm:
            h = h[:, : h.shape[1] // 2]
        out = self.decoder(h)
        if out.dim() == 2:
            out = out.argmax(dim=1)
        return out.long()


def wrap(cell: Callable, decoder: Callable, *, h0: Any = None,
         events: Sequence[str] | None = None, labels: Sequence[str] | None = None,
         lstm: bool | None = None) -> CellModel:
    """``cell`` and ``decoder`` as a checkable model.

    - ``cell``: ``nn.RNNCell``, ``nn.GRUCell``, ``nn.LSTMCell``, or any callable
      ``cell(x [B, n], h [B, H]) -> h'`` (``lstm=True``: ``cell(x, (h, c)) -> (h', c')``);
    - ``decoder``: any callable ``h -> logits [B, K]`` (argmax taken) or ``-> indices [B]``;
    - ``h0``: the initial hidden state (1-D; default zeros of ``cell.hidden_size``);
    - ``events``: the input columns' event names (default: the automaton's order);
    - ``labels``: the output indices' state names (default: the automaton's states, in order).
    """
    return CellModel(cell, decoder, h0=h0, events=events, labels=labels, lstm=lstm)
