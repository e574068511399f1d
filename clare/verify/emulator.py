"""A hand-built torch network that emulates a DFA exactly: a known-good "tracker" for testing the
checkers, whose weights can then be corrupted one at a time.

The hidden state is the one-hot state vector. One step is four linear layers with ReLUs, exact on
boolean inputs: a minterm detector (unit m fires iff the read events equal m's bits:
relu(sum_i s_i x_i - |m| + 1) with s_i = +1 on m's bits and -1 elsewhere), a class layer (sums the
minterms of each alphabet class), a pair layer (unit (q, c) fires iff h_q = 1 and class c:
relu(h_q + c - 1)), and a transition layer (unit (q, c) votes for table[q, c]). ``decode`` is the
argmax. Offers the low-level API :class:`clare.verify.sul.TorchSUL` adapts.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from torch import nn

from clare.automata.automaton import Automaton
from clare.errors import VerificationError
from clare.verify.sul import TorchSUL


class DFAEmulator(nn.Module):
    """Exact emulation of ``automaton`` over the event order ``events`` (default its own).
    NL initialisation from any state's description or paraphrase (``takes_sentences``)."""

    takes_sentences = True

    def __init__(self, automaton: Automaton, events: Sequence[str] | None = None) -> None:
        super().__init__()
        self.automaton = automaton
        self.events = tuple(automaton.events if events is None else events)
        alphabet = automaton.alphabet
        read = [self.events.index(e) for e in alphabet.read]
        nq, nc, nm = automaton.num_states, alphabet.size, 1 << len(read)
        self.minterm = nn.Linear(len(self.events), nm)
        self.classes = nn.Linear(nm, nc, bias=False)
        self.pair = nn.Linear(nq + nc, nq * nc)
        self.transition = nn.Linear(nq * nc, nq, bias=False)
        with torch.no_grad():
            for layer in (self.minterm, self.classes, self.pair, self.transition):
                layer.weight.zero_()
            for m in range(nm):
                bits = [(m >> i) & 1 for i in range(len(read))]
                for i, col in enumerate(read):
                    self.minterm.weight[m, col] = 1.0 if bits[i] else -1.0
                self.minterm.bias[m] = 1.0 - sum(bits)
            class_of = np.asarray(alphabet.class_of)
            for m in range(nm):
                self.classes.weight[int(class_of[m]), m] = 1.0
            table = np.asarray(automaton.table)
            for q in range(nq):
                for c in range(nc):
                    u = q * nc + c
                    self.pair.weight[u, q] = 1.0
                    self.pair.weight[u, nq + c] = 1.0
                    self.pair.bias[u] = -1.0
                    self.transition.weight[int(table[q, c]), u] = 1.0
        self._sentences: dict[str, int] = {}
        for i, s in enumerate(automaton.states):
            for text in (s.description, *s.paraphrases):
                self._sentences[text] = i

    def unit(self, state: str, cls: int) -> int:
        """The index of pair unit (state, class): the column of ``transition.weight`` it feeds."""
        return self.automaton.state_index(state) * self.automaton.alphabet.size + cls

    def initial_hidden(self, batch: int, sentence: str | None = None) -> torch.Tensor:
        """h0: the initial state's one-hot, or the state whose description/paraphrase is given."""
        if sentence is None:
            q = self.automaton.initial
        elif sentence in self._sentences:
            q = self._sentences[sentence]
        else:
            raise VerificationError(f"the emulator knows no state described as {sentence!r}")
        h = torch.zeros(batch, self.automaton.num_states)
        h[:, q] = 1.0
        return h

    def step_hidden(self, h: torch.Tensor, events: torch.Tensor) -> torch.Tensor:
        minterms = torch.relu(self.minterm(events.float()))
        classes = self.classes(minterms)
        pairs = torch.relu(self.pair(torch.cat([h, classes], dim=1)))
        return self.transition(pairs)

    def decode(self, h: torch.Tensor) -> torch.Tensor:
        return h.argmax(dim=1)

    def sul(self) -> TorchSUL:
        """This network as a system under test (labels: the automaton's state names)."""
        return TorchSUL(
            self,
            self.events,
            [s.name for s in self.automaton.states],
            {s.name: s.description for s in self.automaton.states},
        )
