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

    def __init__(self, files: dict[str, bytes]) -> None:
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

    def context(self, y: np.ndarray) -> np.ndarray:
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
        return h, logits

    def start(self, h0: np.ndarray, ctx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        h0 = _f32(h0)
        a = _f32(ctx) + self._start_bit
        b = h0 @ self._w_s_t + self._b_s
        return self._finish(self._cell(a, b, h0))

    def step(self, h: np.ndarray, events: np.ndarray,
             ctx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        last = self._last
        if last is not None and last[0] is h:
            b = last[1]
        else:
            h = _f32(h)
            b = h @ self._w_h_t + self._b_h
        a = _f32(events) @ self._w_e + ctx
        return self._finish(self._cell(a, b, h))

    def decode(self, h: np.ndarray) -> np.ndarray:
        x = np.maximum(_f32(h) @ self._w_1_t + self._b_1, 0.0)
        return x @ self._w_2_t + self._b_2


def _f32(x: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(x, dtype=np.float32)


def make(kind: str, files: dict[str, bytes], threads: int = 1) -> OnnxEngine | NumpyEngine:
    """``"onnx"`` or ``"numpy"``."""
    if kind == "onnx":
        return OnnxEngine(files, threads)
    if kind == "numpy":
        return NumpyEngine(files)
    raise SerializationError(f"unknown engine {kind!r}", hint="use 'onnx' or 'numpy'")


def read_graphs(root: Path, names: dict[str, str]) -> dict[str, bytes]:
    """The graph files of a bundle by graph name (``names``: graph -> file name)."""
    return {k: (root / names[k]).read_bytes() for k in GRAPHS}
