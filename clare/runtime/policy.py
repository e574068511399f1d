"""A bundle's policy graph (``clare export --policy``) at run time: onnxruntime or numpy.

``run(obs [M, N, F] or [N, F], h [..., N, H]) -> (action, loc, scale)``, the actor of
:mod:`clare.export.policy_graph` (``action = tanh(loc)``, in [-1, 1]^A). :class:`NumpyPolicy`
computes it from the weights of the same ``.onnx`` file (:mod:`clare.runtime.onnx_weights`);
both are checked against the torch actor at export.
"""

from __future__ import annotations

import numpy as np

from clare.errors import SerializationError
from clare.policy import scale
from clare.runtime.blas import on_threads
from clare.runtime.onnx_weights import initializers

_NEG_INF = np.float32(-np.inf)


def _as3(obs: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
    obs = np.ascontiguousarray(obs, dtype=np.float32)
    h = np.ascontiguousarray(h, dtype=np.float32)
    two = obs.ndim == 2
    if two:
        obs, h = obs[None], h[None]
    if obs.ndim != 3 or h.shape[:2] != obs.shape[:2]:
        raise SerializationError(f"policy inputs obs {obs.shape} and h {h.shape}: expected "
                                 "[teams, robots, F] and [teams, robots, H] (or without teams)")
    return obs, h, two


class OnnxPolicy:
    name = "onnx"

    def __init__(self, data: bytes, threads: int = 1) -> None:
        import onnxruntime as ort

        so = ort.SessionOptions()
        so.intra_op_num_threads = max(1, threads)
        so.inter_op_num_threads = 1
        so.log_severity_level = 3
        try:
            self._s = ort.InferenceSession(data, so, providers=["CPUExecutionProvider"])
        except Exception as err:  # onnxruntime raises its own untyped errors
            raise SerializationError(f"onnxruntime cannot load the policy graph: {err}") \
                from None

    def run(self, obs: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, ...]:
        obs, h, two = _as3(obs, h)
        out = self._s.run(None, {"obs": obs, "h": h})
        return tuple(o[0] for o in out) if two else tuple(out)


class NumpyPolicy:
    """The actor in numpy, from the graph's weights (its layout: :func:`policy_graph.weights`)."""

    name = "numpy"

    def __init__(self, data: bytes, config: dict, threads: int = 1) -> None:
        self.threads = max(1, threads)
        w = initializers(data)
        self.cfg = config
        self.encoder = self._layers(w, "encoder")
        self.head = self._layers(w, "head")
        self.gnn = bool(config["gnn"])
        if self.gnn:
            heads = int(config["heads"])
            self.heads, self.c = heads, int(config["hidden"]) // heads
            # W_l and W_r side by side: one product gives both
            self.w_lr = np.ascontiguousarray(np.concatenate([w["gat_l_WT"], w["gat_r_WT"]], 1))
            self.b_lr = np.concatenate([w["gat_l_b"], w["gat_r_b"]])
            self.att = w["gat_att"]
            self.bias = w["gat_bias"]
        self.radius = np.float32(config["radius"])
        self.a = int(config["action_dim"])
        self.min_scale = np.float32(config["min_scale"])
        hi = config.get("max_scale")  # None (or absent): a policy of the unbounded scale
        self.max_scale = None if hi is None else np.float32(hi)
        if hi is not None:
            self.scale_shift = np.float32(scale.shift(float(config["min_scale"]), float(hi)))
            self.scale_span = np.float32(float(hi) - float(config["min_scale"]))

    @staticmethod
    def _layers(w: dict[str, np.ndarray], name: str) -> list[tuple[np.ndarray, np.ndarray]]:
        out = []
        while f"{name}{len(out)}_WT" in w:
            out.append((w[f"{name}{len(out)}_WT"], w[f"{name}{len(out)}_b"]))
        if not out:
            raise SerializationError(f"the policy graph has no {name} weights")
        return out

    def _head(self, y: np.ndarray) -> np.ndarray:
        """The MLP head on [z || h]: tanh between layers, the last layer linear."""
        last = len(self.head) - 1
        for i, (wt, bias) in enumerate(self.head):
            y = y @ wt
            y += bias
            if i < last:
                np.tanh(y, out=y)
        return y

    def _team(self, obs: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, ...]:
        """One team ``[N, F]``: the same arithmetic in fewer numpy calls (no einsum; the heads'
        weighted sums as one batched product)."""
        x = obs
        for wt, b in self.encoder:
            x = x @ wt
            x += b
            np.tanh(x, out=x)
        parts = [x]
        if self.gnn:
            n = len(obs)
            hc, heads, c = self.heads * self.c, self.heads, self.c
            lr = x @ self.w_lr
            lr += self.b_lr
            xl = lr[:, :hc].reshape(n, heads, c)
            s = lr[:, None, hc:].reshape(n, 1, heads, c) + xl[None]  # [i, j, heads, c]
            s = np.maximum(s, s * np.float32(0.2))  # LeakyReLU 0.2
            logits = (s * self.att).sum(-1)  # [i, j, heads]
            d = obs[:, None, :2] - obs[None, :, :2]
            far = np.sqrt((d * d).sum(-1)) > self.radius
            logits[far] = -np.inf
            logits -= logits.max(1, keepdims=True)
            np.exp(logits, out=logits)
            logits /= logits.sum(1, keepdims=True)
            z = np.matmul(logits.transpose(2, 0, 1), xl.transpose(1, 0, 2))  # [heads, i, c]
            z = z.transpose(1, 0, 2).reshape(n, hc)
            z += self.bias
            parts.append(np.tanh(z, out=z))
        parts.append(h)
        y = self._head(np.concatenate(parts, -1))
        loc, raw = y[:, : self.a], y[:, self.a :]
        return np.tanh(loc), loc, self._scale(raw)

    def _scale(self, raw: np.ndarray) -> np.ndarray:
        """The TanhNormal's scale (:mod:`clare.policy.scale`), float32."""
        if self.max_scale is None:  # unbounded: softplus(raw) + min
            out = np.logaddexp(np.float32(0), raw)
            out += self.min_scale
            return out.astype(np.float32, copy=False)
        out = raw + self.scale_shift
        np.clip(out, np.float32(-60), np.float32(60), out=out)  # exp without overflow
        np.negative(out, out=out)
        np.exp(out, out=out)
        out += np.float32(1)
        np.divide(self.scale_span, out, out=out)  # (max - min) sigmoid(raw + shift)
        out += self.min_scale
        return out.astype(np.float32, copy=False)

    def prepare_rows(self) -> None:
        """What :meth:`act_rows` needs beyond :meth:`run`'s weights, made once: the attention
        vector as a block-diagonal ``[hc, heads]`` matrix (one product scores both heads) and
        the squared radius (the mask compares squared distances)."""
        if getattr(self, "_rows_ready", False):
            return
        if self.gnn:
            hc = self.heads * self.c
            self.radius2 = self.radius * self.radius
            att = np.asarray(self.att, np.float32).reshape(self.heads, self.c)
            blk = np.zeros((hc, self.heads), np.float32)
            for k in range(self.heads):
                blk[k * self.c : (k + 1) * self.c, k] = att[k]
            self.att_blk = blk
        self._rows_ready = True

    def act_rows(self, obs: np.ndarray, h: np.ndarray) -> np.ndarray:
        """The actions ``[B, A]`` of the first ``B = len(h)`` robots of one team ``obs``
        ``[N, F]`` (float32; the other robots' h is 0): what :meth:`Bundle.step
        <clare.runtime.Bundle.step>` returns. The same arithmetic as :meth:`run` restricted to
        the rows asked for: every robot's encoder, W_l and W_r (one product; a team is a few
        rows, so two products would cost more calls than multiply-adds), the targets'
        attention and head only (docs/benchmarks.md, *third pass*)."""
        return on_threads(self.threads, self._act_rows, obs, h)

    def _act_rows(self, obs: np.ndarray, h: np.ndarray) -> np.ndarray:
        self.prepare_rows()
        b = len(h)
        x = obs
        for wt, bias in self.encoder:
            x = x @ wt
            x += bias
            np.tanh(x, out=x)
        xb = x[:b]
        parts = [xb]
        if self.gnn:
            n = len(obs)
            heads, c = self.heads, self.c
            hc = heads * c
            lr = x @ self.w_lr  # [W_l | W_r] of every robot (W_r of the targets' rows used)
            lr += self.b_lr
            xl = lr[:, :hc]  # [N, hc]
            s = lr[:b, None, hc:] + xl[None]  # [B, N, hc]
            s = np.maximum(s, s * np.float32(0.2))  # LeakyReLU 0.2
            logits = s @ self.att_blk  # [B, N, heads]
            pos = obs[:, None, :2]
            d = pos[:b] - pos.reshape(1, n, 2)
            d *= d
            far = d.sum(-1, keepdims=True) > self.radius2  # [B, N, 1]
            np.copyto(logits, _NEG_INF, where=far)
            logits -= logits.max(1, keepdims=True)
            np.exp(logits, out=logits)
            logits /= logits.sum(1, keepdims=True)
            # z[i, k, :] = sum_j alpha[i, j, k] xl[j, k, :]
            z = np.matmul(logits.transpose(2, 0, 1), xl.reshape(n, heads, c).transpose(1, 0, 2))
            z = z.transpose(1, 0, 2).reshape(b, hc)
            z += self.bias
            parts.append(np.tanh(z, out=z))
        parts.append(h)
        return np.tanh(self._head(np.concatenate(parts, -1))[:, : self.a])

    def run(self, obs: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, ...]:
        """(action, loc, scale); numpy's BLAS on ``threads`` threads within, as in the
        tracker's engine (OpenBLAS switching thread counts between the two costs milliseconds)."""
        return on_threads(self.threads, self._run, obs, h)

    def _run(self, obs: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, ...]:
        if obs.ndim == 2 and h.ndim == 2 and obs.dtype == np.float32 and \
                h.dtype == np.float32 and len(obs) == len(h):
            return self._team(obs, h)
        obs, h, two = _as3(obs, h)
        x = obs
        for wt, b in self.encoder:
            x = x @ wt + b
            np.tanh(x, out=x)  # between the layers, and tanh(encoder(obs)) after the last
        parts = [x]
        if self.gnn:
            m, n = obs.shape[:2]
            hc = self.heads * self.c
            lr = x @ self.w_lr + self.b_lr
            xl = lr[..., :hc].reshape(m, n, self.heads, self.c)
            xr = lr[..., hc:].reshape(m, n, self.heads, self.c)
            s = xr[:, :, None] + xl[:, None]  # [m, i, j, heads, c]
            s = np.where(s > 0, s, np.float32(0.2) * s)
            logits = (s * self.att).sum(-1)  # [m, i, j, heads]
            pos = obs[..., :2]
            dist = np.sqrt(((pos[:, :, None] - pos[:, None]) ** 2).sum(-1))
            logits = np.where((dist <= self.radius)[..., None], logits, np.float32(-np.inf))
            logits -= logits.max(2, keepdims=True)
            alpha = np.exp(logits)
            alpha /= alpha.sum(2, keepdims=True)
            z = np.einsum("mijh,mjhc->mihc", alpha, xl).reshape(m, n, hc) + self.bias
            parts.append(np.tanh(z))
        parts.append(h)
        y = np.concatenate(parts, -1)
        last = len(self.head) - 1
        for i, (wt, b) in enumerate(self.head):
            y = y @ wt + b
            if i < last:
                np.tanh(y, out=y)
        loc, raw = y[..., : self.a], y[..., self.a :]
        out = (np.tanh(loc), loc, self._scale(raw))
        return tuple(o[0] for o in out) if two else out


def make(kind: str, data: bytes, config: dict, threads: int = 1) -> OnnxPolicy | NumpyPolicy:
    if kind == "onnx":
        return OnnxPolicy(data, threads)
    if kind == "numpy":
        return NumpyPolicy(data, config, threads)
    raise SerializationError(f"unknown engine {kind!r}", hint="use 'onnx' or 'numpy'")
