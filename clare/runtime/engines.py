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
from clare.runtime.blas import _set_local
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
        self._blas = _set_local()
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
        self._one = _OneRobot(w, self._w_s_t, self._b_s)

    def _threaded(self, fn, *args):
        blas = self._blas
        if blas is None:
            return fn(*args)
        prev = blas(self.threads)
        try:
            return fn(*args)
        finally:
            blas(prev)

    def context(self, y: np.ndarray) -> np.ndarray:
        return self._threaded(self._context, y)

    def start(self, h0: np.ndarray, ctx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self._threaded(self._start, h0, ctx)

    def step(self, h: np.ndarray, events: np.ndarray,
             ctx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if h.shape[0] == 1 and ctx.shape[0] == 1:
            return self._threaded(self._one.step, h, events, ctx)
        return self._threaded(self._step, h, events, ctx)

    def decode(self, h: np.ndarray) -> np.ndarray:
        return self._threaded(self._decode, h)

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
        if len(h) == 1:  # the one-robot path's W_h h (pre-halved) for its first step
            self._one.last = (h, g[0, k:] * np.float32(0.5))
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
    """The event step of one robot, in as few numpy calls as the algebra allows.

    For one robot the matrix-vector products are ~15 us and each numpy call ~0.5 us, so this
    path trims calls: biases ride in an extra weight column against a constant 1 in the vector;
    the r and z rows of W_h and of the input term are pre-scaled by 1/2 so that
    sigma(x) = (1 + tanh(x/2)) / 2 costs one ``tanh`` for both gates; the n rows of W_h by 1/2 so
    that r * b_n = (1 + t_r) * b_n / 2; and the input term W_e x + c is looked up per event
    vector (2^n rows, computed once per context). Same weights, same parity checks.
    """

    MAX_EVENTS = 10  # above this the 2^n table is too big: compute W_e x + c per step

    def __init__(self, w: dict[str, np.ndarray], w_s_t: np.ndarray, b_s: np.ndarray) -> None:
        d = int(w["W_h"].shape[1])
        self.d, self.k = d, int(w["W_1"].shape[0])
        half = np.ones(3 * d, np.float32)
        half[:] = 0.5  # r, z: sigma via tanh(x/2); n: the /2 of (1 + t_r) * b_n / 2
        #: rows [W_1; W_h * half], with the biases as a last column: [k + 3d, d + 1]
        top = np.concatenate([w["W_1"], w["b_1"][:, None]], 1)
        rec = np.concatenate([w["W_h"], w["b_h"][:, None]], 1) * half[:, None]
        self.w_cat = np.ascontiguousarray(np.concatenate([top, rec], 0), dtype=np.float32)
        self.w_2 = np.ascontiguousarray(np.concatenate([w["W_2"], w["b_2"][:, None]], 1))
        self.w_e = w["W_e"]
        self.scale_in = np.ones(3 * d, np.float32)
        self.scale_in[: 2 * d] = 0.5
        self.w_h_t, self.b_h = np.ascontiguousarray(w["W_h"].T), w["b_h"]
        self.n_events = int(w["W_e"].shape[0])
        self.powers = (1 << np.arange(self.n_events)).astype(np.int64)
        codes = np.arange(1 << min(self.n_events, self.MAX_EVENTS))
        self.patterns = ((codes[:, None] >> np.arange(self.n_events)) & 1).astype(np.float32)
        self.table: np.ndarray | None = None
        self.table_ctx: np.ndarray | None = None
        #: the last returned h and its scaled [W_h h + b_h] (3d)
        self.last: tuple[np.ndarray, np.ndarray] | None = None

    def _input(self, events: np.ndarray, ctx: np.ndarray) -> np.ndarray:
        """(W_e x + c) * scale_in for the one robot's event vector."""
        if self.n_events > self.MAX_EVENTS:
            return (np.asarray(events, np.float32)[0] @ self.w_e + ctx[0]) * self.scale_in
        if self.table_ctx is not ctx:
            self.table = (self.patterns @ self.w_e + ctx[0]) * self.scale_in
            self.table_ctx = ctx
        row = np.asarray(events)[0]
        return self.table[int(self.powers[row != 0].sum())]

    def step(self, h: np.ndarray, events: np.ndarray,
             ctx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        d = self.d
        last = self.last
        hv = h[0]
        if last is not None and last[0] is h:
            b = last[1]
        else:
            b = (hv @ self.w_h_t + self.b_h) * 0.5
        a = self._input(events, ctx)
        t = a[: 2 * d] + b[: 2 * d]
        np.tanh(t, out=t)  # t = tanh(pre / 2): r = (1 + t_r) / 2, z = (1 + t_z) / 2
        n = t[:d] + 1.0
        n *= b[2 * d :]  # r * b_n (b_n pre-halved)
        n += a[2 * d :]
        np.tanh(n, out=n)
        x = np.empty(d + 1, np.float32)  # [h' | 1]
        x[d] = 1.0
        hn = x[:d]
        np.subtract(hv, n, out=hn)
        t_z = t[d:]
        t_z += 1.0
        hn *= t_z
        hn *= 0.5
        hn += n  # h' = n + z (h - n)
        g = self.w_cat @ x
        k = self.k
        y = np.empty(k + 1, np.float32)
        np.maximum(g[:k], 0.0, out=y[:k])
        y[k] = 1.0
        logits = (self.w_2 @ y)[None]
        h_new = hn[None]
        h_new.flags.writeable = False
        self.last = (h_new, g[k:])
        return h_new, logits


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
