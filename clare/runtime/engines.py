"""Two engines that run a bundle's exported tracker graphs: onnxruntime, and numpy.

Both have the same batched, hidden-state-in / hidden-state-out interface (numpy arrays)::

    ctx       = engine.context(y)              # [B, d] -> [B, 3d]
    h, logits = engine.start(h0, ctx)          # the start step and its decode
    h, logits = engine.step(h, events, ctx)    # one event step and its decode (events float)
    logits    = engine.decode(h)

:class:`OnnxEngine` runs the ``.onnx`` files with onnxruntime (one thread by default).
:class:`NumpyEngine` runs the same graphs' weights, read from the same files
(:mod:`clare.runtime.onnx_weights`), with numpy: for one robot a call into onnxruntime costs more
than the arithmetic, so this is the faster path there (docs/benchmarks.md, *Export and runtime*).
It stacks the decoder's first layer with the recurrent weights, ``[W_1; W_h]``, so one product
per step both decodes h_{t+1} and prepares W_h h_{t+1} for the next step. Both engines pass the
same parity checks against the torch model on every export (:mod:`clare.export.parity`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from clare.errors import SerializationError
from clare.runtime.blas import on_threads
from clare.runtime.onnx_weights import initializers

GRAPHS = ("context", "start", "step", "decode")


def _sigmoid(x: np.ndarray) -> np.ndarray:
    """sigma(x) = (1 + tanh(x / 2)) / 2: no overflow for large |x|, three numpy calls."""
    out = np.tanh(x * np.float32(0.5))
    out += np.float32(1.0)
    out *= np.float32(0.5)
    return out


class OnnxEngine:
    """The graphs through onnxruntime sessions (CPU, ``threads`` intra-op threads)."""

    name = "onnx"

    def __init__(self, files: dict[str, bytes], threads: int = 1) -> None:
        try:
            import onnxruntime as ort
        except ImportError as err:  # pragma: no cover - a declared dependency
            raise SerializationError(
                "the onnx engine needs onnxruntime", hint="pip install onnxruntime, or use "
                "engine='numpy'") from err
        so = ort.SessionOptions()
        so.intra_op_num_threads = max(1, threads)
        so.inter_op_num_threads = 1
        so.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
        so.log_severity_level = 3
        try:
            self._s = {k: ort.InferenceSession(files[k], so, providers=["CPUExecutionProvider"])
                       for k in GRAPHS}
        except Exception as err:  # onnxruntime raises its own untyped errors
            raise SerializationError(f"onnxruntime cannot load the bundle's graphs: {err}") \
                from None

    def context(self, y: np.ndarray) -> np.ndarray:
        return self._s["context"].run(None, {"y": _f32(y)})[0]

    def start(self, h0: np.ndarray, ctx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        h, logits = self._s["start"].run(None, {"h0": _f32(h0), "ctx": _f32(ctx)})
        return h, logits

    def step(self, h: np.ndarray, events: np.ndarray,
             ctx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        h, logits = self._s["step"].run(None, {"h": _f32(h), "events": _f32(events),
                                               "ctx": _f32(ctx)})
        return h, logits

    def decode(self, h: np.ndarray) -> np.ndarray:
        return self._s["decode"].run(None, {"h": _f32(h)})[0]


class NumpyEngine:
    """The graphs' weights, computed with numpy (module docstring)."""

    name = "numpy"

    def __init__(self, files: dict[str, bytes], threads: int = 1) -> None:
        #: numpy's BLAS threads within this engine's calls (clare.runtime.blas)
        self.threads = max(1, threads)
        w = {}
        for k in GRAPHS:
            w.update(initializers(files[k]))
        need = {"W_y", "b_y", "W_e", "start_bit", "W_h", "b_h", "W_1", "b_1", "W_2", "b_2"}
        if not need <= w.keys():
            raise SerializationError(f"the bundle's graphs lack weights {sorted(need - w.keys())}")
        self.dim = int(w["W_h"].shape[1])
        self._w_y_t = np.ascontiguousarray(w["W_y"].T)
        self._b_y = w["b_y"]
        self._w_e = w["W_e"]
        self._start_bit = w["start_bit"]
        rec = ("W_s", "b_s") if "W_s" in w else ("W_h", "b_h")
        self._w_s_t, self._b_s = np.ascontiguousarray(w[rec[0]].T), w[rec[1]]
        self._w_h_t, self._b_h = np.ascontiguousarray(w["W_h"].T), w["b_h"]
        self._w_1_t, self._b_1 = np.ascontiguousarray(w["W_1"].T), w["b_1"]
        self._w_2_t, self._b_2 = np.ascontiguousarray(w["W_2"].T), w["b_2"]
        self._hidden = int(w["W_1"].shape[0])
        #: [W_1; W_h]^T: one product decodes h and prepares the next step's W_h h
        self._w_cat_t = np.ascontiguousarray(np.concatenate([w["W_1"], w["W_h"]], 0).T)
        self._b_cat = np.concatenate([w["b_1"], w["b_h"]])
        #: the last h returned by start/step (read-only) and its W_h h + b_h
        self._last: tuple[np.ndarray, np.ndarray] | None = None
        self._one = _OneRobot(w, self._w_s_t, self._b_s, self.threads)

    def _threaded(self, fn, *args):
        return on_threads(self.threads, fn, *args)

    def context(self, y: np.ndarray) -> np.ndarray:
        return self._threaded(self._context, y)

    def start(self, h0: np.ndarray, ctx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self._threaded(self._start, h0, ctx)

    def step(self, h: np.ndarray, events: np.ndarray,
             ctx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if h.shape[0] == 1 and ctx.shape[0] == 1:
            return self._threaded(self._one.step, h, events, ctx)
        self._one.cur = -1
        return self._threaded(self._step, h, events, ctx)

    def decode(self, h: np.ndarray) -> np.ndarray:
        return self._threaded(self._decode, h)

    def one_robot(self, h: np.ndarray, ctx: np.ndarray, n_tasks: int) -> _Hot | None:
        """The hot path of one robot whose state is ``h`` ``[1, d]`` (what ``start`` or ``step``
        returned), for :meth:`Bundle.step <clare.runtime.Bundle.step>`; None for a batch."""
        if h.shape[0] != 1 or ctx.shape[0] != 1:
            return None
        one = self._one
        if not one.current(h):
            self._threaded(one.load, np.asarray(h, np.float32), ctx)
        one.set_context(ctx)
        return _Hot(one, n_tasks, self.threads)

    def _context(self, y: np.ndarray) -> np.ndarray:
        return _f32(y) @ self._w_y_t + self._b_y

    def _cell(self, a: np.ndarray, b: np.ndarray, h: np.ndarray) -> np.ndarray:
        d = self.dim
        rz = _sigmoid(a[:, : 2 * d] + b[:, : 2 * d])
        n = np.tanh(a[:, 2 * d :] + rz[:, :d] * b[:, 2 * d :])
        return n + rz[:, d:] * (h - n)

    def _finish(self, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        g = h @ self._w_cat_t
        g += self._b_cat
        k = self._hidden
        logits = np.maximum(g[:, :k], 0.0) @ self._w_2_t + self._b_2
        h.flags.writeable = False
        self._last = (h, g[:, k:])
        if len(h) == 1:  # the one-robot path starts from this h
            self._one.cur = -1
        return h, logits

    def _start(self, h0: np.ndarray, ctx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        h0 = _f32(h0)
        a = _f32(ctx) + self._start_bit
        b = h0 @ self._w_s_t + self._b_s
        return self._finish(self._cell(a, b, h0))

    def _step(self, h: np.ndarray, events: np.ndarray,
              ctx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        last = self._last
        if last is not None and last[0] is h:
            b = last[1]
        else:
            h = _f32(h)
            b = h @ self._w_h_t + self._b_h
        a = _f32(events) @ self._w_e + ctx
        return self._finish(self._cell(a, b, h))

    def _decode(self, h: np.ndarray) -> np.ndarray:
        x = np.maximum(_f32(h) @ self._w_1_t + self._b_1, 0.0)
        return x @ self._w_2_t + self._b_2


class _OneRobot:
    """The event step of one robot: preallocated buffers and as few numpy calls as the algebra
    allows (for one robot each numpy call, ~0.5-1.5 us, weighs against the arithmetic).

    - biases ride in an extra weight row against a constant 1 in the vector;
    - one product ``[h'; 1]^T [W_1; W_h / 2]^T`` both decodes h' and prepares the next step's
      recurrent term. The weights are stored transposed, ``[d + 1, k + 3d]`` row-major, so that
      OpenBLAS runs its column (axpy) kernel: on one thread 1.4-1.5x faster than the
      row (dot) kernel of ``W x`` on this project's CPUs (docs/benchmarks.md, *third pass*);
      with two or more BLAS threads ``W x`` is used (its kernel is the one OpenBLAS splits);
    - the r and z rows of W_h and of the input term are pre-scaled by 1/2 so that
      sigma(x) = (1 + tanh(x/2)) / 2 costs one ``tanh`` for both gates and one ``+ 1``; the n
      rows of W_h by 1/2 so that r * b_n = (1 + t_r) * b_n / 2;
    - the input term W_e x + c is looked up per event vector (2^n rows, built once per context,
      kept as ready views of its r/z and n parts; the row is found from the vector's bytes);
    - every intermediate lives in a buffer allocated once; h and the logits alternate between
      two buffers, so what :meth:`step` returned stays valid through the next step.

    Same weights as the graphs, and the same parity checks against torch at export
    (``random, one robot``) and in ``clare verify BUNDLE``.
    """

    MAX_EVENTS = 10  # above this the 2^n table is too big: compute W_e x + c per step

    def __init__(self, w: dict[str, np.ndarray], w_s_t: np.ndarray, b_s: np.ndarray,
                 threads: int = 1) -> None:
        d, k = int(w["W_h"].shape[1]), int(w["W_1"].shape[0])
        self.d, self.k = d, k
        #: rows [W_1; W_h / 2], with the biases as a last column: [k + 3d, d + 1]
        top = np.concatenate([w["W_1"], w["b_1"][:, None]], 1)
        rec = np.concatenate([w["W_h"], w["b_h"][:, None]], 1) * np.float32(0.5)
        w_cat = np.concatenate([top, rec], 0).astype(np.float32)
        w_2 = np.concatenate([w["W_2"], w["b_2"][:, None]], 1).astype(np.float32)
        self.w_e = w["W_e"]
        self.scale_in = np.ones(3 * d, np.float32)
        self.scale_in[: 2 * d] = 0.5
        self.n_events = n = int(w["W_e"].shape[0])
        self.table_ctx: np.ndarray | None = None
        self.table: np.ndarray | None = None
        #: per table row: its (r/z part, n part) views
        self.rows: list[tuple[np.ndarray, np.ndarray]] = []
        codes = np.arange(1 << min(n, self.MAX_EVENTS))
        self.patterns = ((codes[:, None] >> np.arange(n)) & 1).astype(np.float32)
        #: bool event vector's bytes -> its table row
        self.code = {p.astype(bool).tobytes(): i for i, p in enumerate(self.patterns)} \
            if n <= self.MAX_EVENTS else {}
        n_out = int(w["W_2"].shape[0])
        # two of each: [h' | 1], [W_1 h' + b_1 | (W_h h' + b_h) / 2], logits
        self.x = [np.ones((1, d + 1), np.float32) for _ in range(2)]
        self.g = [np.zeros((1, k + 3 * d), np.float32) for _ in range(2)]
        self.logits = [np.zeros((1, n_out), np.float32) for _ in range(2)]
        self.h = [x[:, :d] for x in self.x]  # the [1, d] views returned as h (read-only)
        for v in self.h:
            v.flags.writeable = False
        self.hv = [x[0, :d] for x in self.x]
        self.xv = [x[0] for x in self.x]
        self.gv = [g[0] for g in self.g]
        self.dec = [g[0, :k] for g in self.g]
        self.b_rz = [g[0, k : k + 2 * d] for g in self.g]
        self.b_n = [g[0, k + 2 * d :] for g in self.g]
        self.lv = [lg[0] for lg in self.logits]
        self.y = np.ones(k + 1, np.float32)  # [relu(W_1 h + b_1) | 1]
        self.yk = self.y[:k]
        #: the products' operands by buffer: (left, right) of np.matmul, layout by thread count
        self.threads = threads
        if threads <= 1:
            w_cat_t = np.ascontiguousarray(w_cat.T)
            w_2_t = np.ascontiguousarray(w_2.T)
            self.p_cat = [(xv, w_cat_t) for xv in self.xv]
            self.p_2 = (self.y, w_2_t)
        else:
            w_cat = np.ascontiguousarray(w_cat)
            self.p_cat = [(w_cat, xv) for xv in self.xv]
            self.p_2 = (np.ascontiguousarray(w_2), self.y)
        self.t = np.empty(2 * d, np.float32)
        self.t_r, self.t_z = self.t[:d], self.t[d:]
        # constants as arrays: a Python float operand costs ~0.9 us more per call than an array
        self.ones = np.ones(2 * d, np.float32)
        self.half = np.full(d, 0.5, np.float32)
        self.zeros = np.zeros(k, np.float32)
        self.n = np.empty(d, np.float32)
        self.a = np.empty(3 * d, np.float32)  # the input term when there is no table
        self.a_parts = (self.a[: 2 * d], self.a[2 * d :])
        self.cur = -1  # which buffer holds the current h (-1: none)

    def load(self, h: np.ndarray, ctx: np.ndarray) -> None:
        """Make ``h`` ``[1, d]`` the current state (one product), under context ``ctx``."""
        j = 1 if self.cur == 0 else 0
        self.hv[j][:] = h[0]
        left, right = self.p_cat[j]
        np.matmul(left, right, out=self.gv[j])
        self.cur = j
        self.set_context(ctx)

    def set_context(self, ctx: np.ndarray) -> None:
        if self.table_ctx is ctx:
            return
        self.table_ctx = ctx
        if self.n_events <= self.MAX_EVENTS:
            self.table = table = np.ascontiguousarray(
                (self.patterns @ self.w_e + ctx[0]) * self.scale_in, dtype=np.float32)
            d2 = 2 * self.d
            self.rows = [(r[:d2], r[d2:]) for r in table]

    def current(self, h: np.ndarray) -> bool:
        return self.cur >= 0 and h is self.h[self.cur]

    def row(self, events: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The (scaled) input term of the event vector ``events`` ``[n]``: its r/z and n
        parts."""
        if self.table is not None:
            if events.dtype != np.bool_:
                events = events != 0
            return self.rows[self.code[events.tobytes()]]
        a = self.a
        np.matmul(np.asarray(events, np.float32), self.w_e, out=a)
        a += self.table_ctx[0]
        a *= self.scale_in
        return self.a_parts

    def on_events(self, events: np.ndarray) -> int:
        """:meth:`advance` on :meth:`row` of ``events``."""
        return self.advance(self.row(events))

    def advance(self, a: tuple[np.ndarray, np.ndarray]) -> int:
        """One step on the input row ``a`` (:meth:`row`); returns the buffer now holding h'
        and its logits."""
        i = self.cur
        j = 1 - i
        t, n, hn = self.t, self.n, self.hv[j]
        np.add(a[0], self.b_rz[i], out=t)
        np.tanh(t, out=t)  # t = tanh(pre / 2)
        t += self.ones  # t = [2 r | 2 z]
        np.multiply(self.t_r, self.b_n[i], out=n)  # r * b_n (b_n pre-halved)
        n += a[1]
        np.tanh(n, out=n)
        np.subtract(self.hv[i], n, out=hn)
        hn *= self.t_z
        hn *= self.half
        hn += n  # h' = n + z (h - n)
        left, right = self.p_cat[j]
        np.matmul(left, right, out=self.gv[j])
        np.maximum(self.dec[j], self.zeros, out=self.yk)
        np.matmul(*self.p_2, out=self.lv[j])
        self.cur = j
        return j

    def step(self, h: np.ndarray, events: np.ndarray,
             ctx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if not self.current(h):
            self.load(np.asarray(h, np.float32), ctx)
        else:
            self.set_context(ctx)
        j = self.advance(self.row(np.asarray(events)[0]))
        return self.h[j], self.logits[j]


class _Hot:
    """One robot's step, events -> (state index, task index), in the fewest Python calls: the
    event row's table lookup, :meth:`_OneRobot.advance` and two argmaxes, BLAS pinned around
    it (the engine's ``threads``)."""

    __slots__ = ("one", "threads", "ls", "lt")

    def __init__(self, one: _OneRobot, n_tasks: int, threads: int) -> None:
        self.one, self.threads = one, threads
        self.ls = [lv[n_tasks:] for lv in one.lv]
        self.lt = [lv[:n_tasks] for lv in one.lv]

    def __call__(self, events: np.ndarray) -> tuple[int, int, int]:
        """(buffer, state, task) after one step on the bool/0-1 vector ``events`` ``[n]``."""
        j = on_threads(self.threads, self.one.on_events, events)
        return j, int(self.ls[j].argmax()), int(self.lt[j].argmax())


def _f32(x: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(x, dtype=np.float32)


def make(kind: str, files: dict[str, bytes], threads: int = 1) -> OnnxEngine | NumpyEngine:
    """``"onnx"`` or ``"numpy"``."""
    if kind == "onnx":
        return OnnxEngine(files, threads)
    if kind == "numpy":
        return NumpyEngine(files, threads)
    raise SerializationError(f"unknown engine {kind!r}", hint="use 'onnx' or 'numpy'")


def read_graphs(root: Path, names: dict[str, str]) -> dict[str, bytes]:
    """The graph files of a bundle by graph name (``names``: graph -> file name)."""
    return {k: (root / names[k]).read_bytes() for k in GRAPHS}
