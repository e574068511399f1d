"""A spec DFA and a system under test, side by side: the one place outputs are compared.

Words are event vectors over the system's event order (``pair.events``); the spec reads its own
events from them by name. Outputs are compared by label: the spec's state name against the name of
the system's decoded output index.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from clare.automata.automaton import Automaton, StepLike
from clare.verify.counterexample import Counterexample
from clare.verify.sul import DFASUL, BatchedSUL, Start, projection


class Pair:
    """``spec`` (the automaton) and ``sut``: any :class:`BatchedSUL` over a superset of its
    events."""

    def __init__(self, spec: Automaton, sut: BatchedSUL) -> None:
        self.spec = spec
        self.sut = sut
        self.events = tuple(sut.events)
        self.spec_cols = projection(self.events, spec.events)
        labels = {name: i for i, name in enumerate(sut.labels)}
        #: spec state index -> the system's output index of the same name (-1: it has none).
        self.label_map = np.asarray([labels.get(s.name, -1) for s in spec.states], dtype=np.int64)
        #: one event vector per alphabet class (its representative), in the system's order.
        self.class_vectors = self.lift(spec.vectors(spec.alphabet.representatives))
        self.spec_sul = DFASUL(spec, self.events)

    # -- conversions ---------------------------------------------------------------------------

    @property
    def num_classes(self) -> int:
        return self.spec.alphabet.size

    def lift(self, spec_vectors: np.ndarray) -> np.ndarray:
        """Event vectors over the spec's events -> over the system's events (others false)."""
        spec_vectors = np.asarray(spec_vectors, dtype=bool)
        out = np.zeros(spec_vectors.shape[:-1] + (len(self.events),), dtype=bool)
        out[..., self.spec_cols] = spec_vectors
        return out

    def vectors(self, word: Iterable[StepLike]) -> np.ndarray:
        """A word given as sets of event names (system's events) -> a (T, n) bool array."""
        index = {e: i for i, e in enumerate(self.events)}
        rows = []
        for step in word:
            if isinstance(step, np.ndarray) and step.dtype == bool:
                rows.append(step)
                continue
            v = np.zeros(len(self.events), dtype=bool)
            for e in step:
                v[index[e]] = True
            rows.append(v)
        return np.stack(rows) if rows else np.zeros((0, len(self.events)), dtype=bool)

    @property
    def takes_sentences(self) -> bool:
        """Whether the system can be started by NL initialisation (``sut.takes_sentences``,
        True for a BatchedSUL that does not say)."""
        return getattr(self.sut, "takes_sentences", True) is not False

    def starts(self, sentences: dict[str, Sequence[str]] | None = None) -> list[Start | None]:
        """The starts a check runs from by default: :func:`nl_starts` of the spec when the system
        takes sentences, else the initial state alone."""
        if not self.takes_sentences:
            return [None]
        return nl_starts(self.spec, sentences)

    def spec_state(self, start: Start | None) -> int:
        return self.spec.initial if start is None else self.spec.state_index(start.state)

    def label(self, index: int) -> str:
        return self.sut.labels[index] if 0 <= index < len(self.sut.labels) else f"<output {index}>"

    # -- running -------------------------------------------------------------------------------

    def run(
        self, words: np.ndarray, start: Start | None = None, lengths: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Run B words (a (B, T, n) bool array) from ``start`` on both systems, batched.

        Returns ``(first, expected, got)``: the first step where the outputs differ per word (-1:
        none within its length), and the two output arrays (B, T + 1) in the system's label space.
        Steps at or beyond a word's length (``lengths``, default T) are not compared.
        """
        words = np.asarray(words, dtype=bool)
        b, t = words.shape[:2]
        lengths = np.full(b, t) if lengths is None else np.asarray(lengths)
        # longest first, so that the words still running at step i are a prefix of the batch
        # and finished ones cost nothing (a batch of mixed lengths costs sum(lengths) steps)
        order = np.argsort(-lengths, kind="stable")
        inverse = np.empty_like(order)
        inverse[order] = np.arange(b)
        sorted_words, sorted_lengths = words[order], lengths[order]
        h = self.sut.initial(b, start)
        q = np.full(b, self.spec_state(start), dtype=np.int64)
        expected = np.full((b, t + 1), -2, dtype=np.int64)
        got = np.full((b, t + 1), -2, dtype=np.int64)
        expected[:, 0] = self.label_map[q]
        got[:, 0] = self.sut.output(h)
        active = b
        for i in range(t):
            n = int(np.count_nonzero(sorted_lengths > i))
            if n == 0:
                break
            if n < active:
                h, q, active = self.sut.take(h, np.arange(n)), q[:n], n
            h = self.sut.step(h, sorted_words[:n, i])
            q = self.spec_sul.step(q, sorted_words[:n, i])
            expected[:n, i + 1] = self.label_map[q]
            got[:n, i + 1] = self.sut.output(h)
        expected, got = expected[inverse], got[inverse]
        valid = np.arange(t + 1)[None, :] <= lengths[:, None]
        differ = (expected != got) & valid
        first = np.where(differ.any(axis=1), differ.argmax(axis=1), -1)
        return first, expected, got

    def counterexample(
        self, word: np.ndarray, step: int, start: Start | None, method: str
    ) -> Counterexample | None:
        """Confirm a candidate on the system itself: re-run the word alone, one step at a time,
        with nothing batched. Returns the counterexample (cut at the first disagreement of the
        re-run) or None when the re-run agrees with the spec throughout."""
        word = np.asarray(word, dtype=bool)[:step]
        outputs = self._run_alone(word, start)
        q = self.spec_state(start)
        path = [q]
        spec_labels = [int(self.label_map[q])]
        for v in word:
            q = int(self.spec_sul.step(np.asarray([q]), v[None, :])[0])
            path.append(q)
            spec_labels.append(int(self.label_map[q]))
        differ = [i for i, (e, g) in enumerate(zip(spec_labels, outputs, strict=True)) if e != g]
        if not differ:
            return None
        k = differ[0]
        return Counterexample(
            word=tuple(frozenset(e for e, on in zip(self.events, v, strict=True) if on)
                       for v in word[:k]),
            step=k,
            expected=self.spec.states[path[k]].name,
            got=self.label(outputs[k]),
            path=tuple(self.spec.states[i].name for i in path[: k + 1]),
            start=start,
            method=method,
            confirmed=True,
        )

    def _run_alone(self, word: np.ndarray, start: Start | None) -> list[int]:
        alone = getattr(self.sut, "run_alone", None)
        if alone is not None:  # an independent code path offered by the system (e.g. Tracker)
            return [int(x) for x in alone(word, start)]
        h = self.sut.initial(1, start)
        outputs = [int(self.sut.output(h)[0])]
        for v in word:
            h = self.sut.step(h, v[None, :])
            outputs.append(int(self.sut.output(h)[0]))
        return outputs

    def first_confirmed(
        self,
        words: np.ndarray,
        first: np.ndarray,
        start: Start | None,
        method: str,
        order: Sequence[int] | None = None,
    ) -> tuple[Counterexample | None, int]:
        """The first candidate (shortest divergence first, then index) that is confirmed on the
        system; returns it and the number of candidates that failed to reproduce."""
        failing = np.flatnonzero(first >= 0)
        if order is None:
            order = failing[np.lexsort((failing, first[failing]))]
        unconfirmed = 0
        for i in order:
            cex = self.counterexample(words[i], int(first[i]), start, method)
            if cex is not None:
                return cex, unconfirmed
            unconfirmed += 1
        return None, unconfirmed


def nl_starts(
    spec: Automaton, sentences: dict[str, Sequence[str]] | None = None, include_initial: bool = True
) -> list[Start | None]:
    """The starts a check runs from: the initial state (h0 = 0), then every state reached by NL
    initialisation -- from the given sentences per state, else from each state's description."""
    starts: list[Start | None] = [None] if include_initial else []
    for s in spec.states:
        given = (sentences or {}).get(s.name)
        if given:
            starts.extend(Start(s.name, text) for text in given)
        elif sentences is None:
            starts.append(Start(s.name, None))
    return starts
