"""Parity of an exported tracker with the torch model it came from.

Both systems are stepped side by side, each on its *own* hidden state (so drift accumulates as it
would on the robot), and compared at every step: the decoded state and task must be identical, and
the largest absolute difference of the outputs (the probabilities ``Tracker.step`` returns:
sigmoid, or a softmax per block for ``ce`` models) must stay within ``tolerance``; the largest
differences of the logits and of the hidden state are reported beside it (logits of magnitude
~10-30 differ by a few float32 ulps, ~1e-5). Two word sets:

- ``random``: ``steps`` robot-steps, walks of ``length`` over the family's events (each step
  repeats the last vector with probability 0.3, as sensors dwell, else a fresh one with every
  event a fair coin), each walk on a task chosen in turn, half of them started from the
  description of a random state (h0 = E(sentence)), half from h0 = 0;
- ``random, one robot``: ``one_robot_walks`` such walks stepped one robot at a time (batch 1
  takes its own path in the numpy engine);
- ``exhaustive``: for every automaton and every start (the initial state, and each state's
  description), every word up to ``depth`` over its alphabet classes (each class stepped with its
  representative vector), breadth-first over the prefix tree: every node is compared, as in
  :mod:`clare.verify.exhaustive`.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class ParityConfig:
    steps: int = 100_000
    length: int = 100
    depth: int = 6
    seed: int = 0
    tolerance: float = 1e-5
    one_robot_walks: int = 20


@dataclass(frozen=True)
class ParityResult:
    """One engine against torch on one word set."""

    engine: str
    words: str
    count: int  # words (exhaustive: prefix-tree nodes) compared
    steps: int  # robot-steps compared (start steps included)
    mismatches: int  # steps whose decoded state or task differ
    max_abs_outputs: float  # the output probabilities
    max_abs_logits: float
    max_abs_hidden: float
    tolerance: float
    seconds: float

    @property
    def passed(self) -> bool:
        return self.mismatches == 0 and self.max_abs_outputs <= self.tolerance

    def to_dict(self) -> dict[str, Any]:
        return {**asdict(self), "passed": self.passed}


class _Torch:
    """The torch model with the engines' interface (one thread, no grad)."""

    name = "torch"

    def __init__(self, net: Any) -> None:
        self.net = net

    def _run(self, fn, *args):
        import torch

        from clare.threads import torch_threads

        with torch.no_grad(), torch_threads(1):
            out = fn(*(torch.as_tensor(np.ascontiguousarray(a, dtype=np.float32)) for a in args))
        return tuple(o.numpy() for o in out) if isinstance(out, tuple) else out.numpy()

    def context(self, y):
        return self._run(self.net.context, y)

    def _start(self, h0, ctx):
        h = self.net.start(h0, ctx)
        return h, self.net.decode(h)

    def _step(self, h, ev, ctx):
        h = self.net.step(h, ev, ctx)
        return h, self.net.decode(h)

    def start(self, h0, ctx):
        return self._run(self._start, h0, ctx)

    def step(self, h, ev, ctx):
        return self._run(self._step, h, ev, ctx)


def probabilities(logits: np.ndarray, n_tasks: int, loss: str) -> np.ndarray:
    """The tracker's outputs from its logits (``clare.distill.tracker.Tracker.outputs``)."""
    x = logits.astype(np.float64)
    if loss != "ce":
        return 1.0 / (1.0 + np.exp(-x))
    out = []
    for block in (x[:, :n_tasks], x[:, n_tasks:]):
        e = np.exp(block - block.max(-1, keepdims=True))
        out.append(e / e.sum(-1, keepdims=True))
    return np.concatenate(out, -1)


class _Compare:
    def __init__(self, n_tasks: int, loss: str) -> None:
        self.nt = n_tasks
        self.loss = loss
        self.steps = self.mismatches = 0
        self.outputs = self.logits = self.hidden = 0.0

    def add(self, ref: tuple[np.ndarray, np.ndarray], got: tuple[np.ndarray, np.ndarray]) -> None:
        (h1, l1), (h2, l2) = ref, got
        nt = self.nt
        same = (l1[:, nt:].argmax(-1) == l2[:, nt:].argmax(-1)) & \
            (l1[:, :nt].argmax(-1) == l2[:, :nt].argmax(-1))
        self.steps += len(l1)
        self.mismatches += int(np.count_nonzero(~same))
        if len(l1):
            p1, p2 = (probabilities(x, nt, self.loss) for x in (l1, l2))
            self.outputs = max(self.outputs, float(np.abs(p1 - p2).max()))
            self.logits = max(self.logits, float(np.abs(l1 - l2).max()))
            self.hidden = max(self.hidden, float(np.abs(h1 - h2).max()))


def random_words(net: Any, engine: Any, manifest: dict[str, Any],
                 config: ParityConfig, ref: Any = None) -> ParityResult:
    rng = np.random.default_rng(config.seed)
    ref = _Torch(net) if ref is None else ref
    emb = manifest["embeddings"]
    automata = manifest["automata"]
    walks = max(1, config.steps // config.length)
    n = len(manifest["events"])
    task = np.arange(walks) % len(automata)
    y = np.stack([np.asarray(emb[automata[j]["task"]], np.float32) for j in task])
    h0 = np.zeros_like(y)
    for r in range(walks):
        if rng.random() < 0.5:
            states = automata[task[r]]["states"]
            h0[r] = np.asarray(emb[states[rng.integers(len(states))]["description"]], np.float32)
    t0 = time.perf_counter()
    cmp = _Compare(len(manifest["tasks"]), manifest.get("loss", "bce"))
    ca, cb = ref.context(y), engine.context(y)
    a, b = ref.start(h0, ca), engine.start(h0, cb)
    cmp.add(a, b)
    ev = rng.random((walks, n)) < 0.5
    for _ in range(config.length):
        fresh = rng.random((walks, n)) < 0.5
        keep = rng.random(walks) < 0.3
        ev = np.where(keep[:, None], ev, fresh)
        x = ev.astype(np.float32)
        a, b = ref.step(a[0], x, ca), engine.step(b[0], x, cb)
        cmp.add(a, b)
    return ParityResult(_name(engine, ref), "random", walks, cmp.steps, cmp.mismatches, cmp.outputs,
                        cmp.logits, cmp.hidden, config.tolerance,
                        round(time.perf_counter() - t0, 3))


def one_robot(net: Any, engine: Any, manifest: dict[str, Any],
              config: ParityConfig, ref: Any = None) -> ParityResult:
    """The random walks' first ``walks`` rows, stepped one robot at a time (the engines have
    a separate path for a batch of one)."""
    walks = max(1, min(config.one_robot_walks, config.steps // config.length))
    rng = np.random.default_rng(config.seed + 1)
    ref = _Torch(net) if ref is None else ref
    emb = manifest["embeddings"]
    automata = manifest["automata"]
    n = len(manifest["events"])
    t0 = time.perf_counter()
    cmp = _Compare(len(manifest["tasks"]), manifest.get("loss", "bce"))
    for r in range(walks):
        a_info = automata[r % len(automata)]
        y = np.asarray(emb[a_info["task"]], np.float32)[None]
        h0 = np.zeros_like(y)
        if r % 2:
            states = a_info["states"]
            h0[0] = np.asarray(emb[states[rng.integers(len(states))]["description"]], np.float32)
        ca, cb = ref.context(y), engine.context(y)
        a, b = ref.start(h0, ca), engine.start(h0, cb)
        cmp.add(a, b)
        ev = rng.random((1, n)) < 0.5
        for _ in range(config.length):
            if rng.random() >= 0.3:
                ev = rng.random((1, n)) < 0.5
            x = ev.astype(np.float32)
            a, b = ref.step(a[0], x, ca), engine.step(b[0], x, cb)
            cmp.add(a, b)
    return ParityResult(_name(engine, ref), "random, one robot", walks, cmp.steps, cmp.mismatches,
                        cmp.outputs, cmp.logits, cmp.hidden, config.tolerance,
                        round(time.perf_counter() - t0, 3))


def exhaustive_words(net: Any, engine: Any, manifest: dict[str, Any], automata: list[Any],
                     config: ParityConfig, ref: Any = None) -> ParityResult:
    """``automata``: the family's ``clare.automata.Automaton`` objects (for the classes)."""
    ref = _Torch(net) if ref is None else ref
    emb = manifest["embeddings"]
    events = list(manifest["events"])
    t0 = time.perf_counter()
    cmp = _Compare(len(manifest["tasks"]), manifest.get("loss", "bce"))
    nodes = 0
    for a in automata:
        cols = [events.index(e) for e in a.events]
        reps = np.zeros((a.alphabet.size, len(events)), dtype=np.float32)
        reps[:, cols] = a.vectors(a.alphabet.representatives)
        c = a.alphabet.size
        y = np.asarray(emb[a.task], np.float32)[None]
        starts = [np.zeros_like(y)] + [np.asarray(emb[s.description], np.float32)[None]
                                       for s in a.states]
        ca, cb = ref.context(y), engine.context(y)
        for h0 in starts:
            r, g = ref.start(h0, ca), engine.start(h0, cb)
            cmp.add(r, g)
            nodes += 1
            for _ in range(config.depth):
                rows = len(r[0])
                parent = np.repeat(np.arange(rows), c)
                x = reps[np.tile(np.arange(c), rows)]
                r = ref.step(r[0][parent], x, ca)
                g = engine.step(g[0][parent], x, cb)
                cmp.add(r, g)
                nodes += len(x)
    return ParityResult(_name(engine, ref), f"exhaustive depth {config.depth}", nodes, cmp.steps,
                        cmp.mismatches, cmp.outputs, cmp.logits, cmp.hidden, config.tolerance,
                        round(time.perf_counter() - t0, 3))


def _name(engine: Any, ref: Any) -> str:
    return engine.name if ref is None or ref.name == "torch" else f"{engine.name}/{ref.name}"


def check(net: Any, engines: list[Any], manifest: dict[str, Any], automata: list[Any],
          config: ParityConfig | None = None) -> list[ParityResult]:
    """Every engine against torch on both word sets; then each engine against the first (the
    robot's, ``numpy``) directly: named ``numpy/onnx``, the numpy engine against the ONNX
    graphs run by onnxruntime."""
    config = ParityConfig() if config is None else config
    out = []
    pairs = [(e, None) for e in engines] + [(e, engines[0]) for e in engines[1:]]
    for engine, ref in pairs:
        if ref is not None:
            engine, ref = ref, engine  # "numpy/onnx": the robot's engine, the graphs as reference
        if config.steps:
            out.append(random_words(net, engine, manifest, config, ref))
            out.append(one_robot(net, engine, manifest, config, ref))
        if config.depth:
            out.append(exhaustive_words(net, engine, manifest, automata, config, ref))
    return out
