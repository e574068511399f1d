"""The learned policy's actor (:class:`clare.policy.network.ActorNet`) as one ONNX graph, written
node by node from its weights, and its parity check against the torch actor.

Graph ``policy``: (obs ``[M, N, F]``, h ``[M, N, H]``) -> (action, loc, scale), each
``[M, N, A]``, for M teams of N robots:

1. e = tanh(MLP(obs)) (the encoder: Linear, Tanh, Linear, then tanh);
2. with ``gnn``: the GATv2 layer over the proximity graph, dense: the edge j -> i exists when
   ``|p_i - p_j| <= radius`` (p = obs[..., :2]; self-loops always),
   alpha_ij = softmax_j(att . LeakyReLU_0.2(W_r e_i + W_l e_j)) over i's edges per head,
   z_i = sum_j alpha_ij W_l e_j + bias, heads concatenated, then tanh;
3. the head MLP on [e, z, h] -> (loc, raw); scale = min + (max - min) sigmoid(raw +
   shift) (softplus(raw) + min_scale where max_scale is None);
   action = tanh(loc), the TanhNormal's location squashed (what ``LearnedPolicy.act`` returns).

The dense form equals PyG's sparse GATv2Conv (``add_self_loops=False``, the graph built by
``radius_graph``) for the team sizes of a robot team; :func:`check` compares them on every export.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from clare.export.graphs import IR_VERSION, OPSET
from clare.policy import scale

INPUTS = ["obs", "h"]
OUTPUTS = ["action", "loc", "scale"]


def _linears(state: dict[str, np.ndarray], prefix: str) -> list[tuple[np.ndarray, np.ndarray]]:
    """(W, b) of ``prefix.0``, ``prefix.2``, ... (an ``_mlp``: Linear, Tanh, Linear, ...)."""
    out = []
    i = 0
    while f"{prefix}.{i}.weight" in state:
        out.append((state[f"{prefix}.{i}.weight"], state[f"{prefix}.{i}.bias"]))
        i += 2
    return out


def weights(state: dict[str, np.ndarray], cfg: dict[str, Any]) -> dict[str, np.ndarray]:
    """The actor's parameters as float32 arrays named as the graph names them."""
    f = {k: np.ascontiguousarray(v, dtype=np.float32) for k, v in state.items()}
    w: dict[str, np.ndarray] = {}
    for name in ("encoder", "head"):
        for i, (wt, b) in enumerate(_linears(f, name)):
            w[f"{name}{i}_WT"], w[f"{name}{i}_b"] = np.ascontiguousarray(wt.T), b
    if cfg["gnn"]:
        heads = int(cfg["heads"])
        c = int(cfg["hidden"]) // heads
        w["gat_l_WT"], w["gat_l_b"] = np.ascontiguousarray(f["gnn.lin_l.weight"].T), \
            f["gnn.lin_l.bias"]
        w["gat_r_WT"], w["gat_r_b"] = np.ascontiguousarray(f["gnn.lin_r.weight"].T), \
            f["gnn.lin_r.bias"]
        w["gat_att"] = f["gnn.att"].reshape(heads, c)
        w["gat_bias"] = f["gnn.bias"]
    return w


def build(state: dict[str, np.ndarray], cfg: dict[str, Any], producer: str) -> bytes:
    """The serialised ONNX model of the actor (module docstring)."""
    import onnx
    from onnx import TensorProto, helper, numpy_helper

    w = weights(state, cfg)
    nodes: list[onnx.NodeProto] = []
    inits = [numpy_helper.from_array(v, k) for k, v in w.items()]

    def const(name: str, value: np.ndarray) -> str:
        inits.append(numpy_helper.from_array(value, name))
        return name

    def node(op: str, ins: list[str], out: str, **kw) -> str:
        nodes.append(helper.make_node(op, ins, [out], **kw))
        return out

    def mlp(x: str, name: str, last_act: bool) -> str:
        n = sum(1 for k in w if k.startswith(name) and k.endswith("_WT"))
        for i in range(n):
            x = node("Add", [node("MatMul", [x, f"{name}{i}_WT"], f"{name}{i}_mm"),
                             f"{name}{i}_b"], f"{name}{i}_out")
            if i < n - 1 or last_act:
                x = node("Tanh", [x], f"{name}{i}_act")
        return x

    e = mlp("obs", "encoder", last_act=True)  # tanh(encoder(obs))
    parts = [e]
    if cfg["gnn"]:
        heads = int(cfg["heads"])
        c = int(cfg["hidden"]) // heads
        shape = const("gat_shape", np.array([0, 0, heads, c], np.int64))
        flat = const("gat_flat", np.array([0, 0, heads * c], np.int64))
        ax1, ax2, ax3 = (const(f"axis{k}", np.array([k], np.int64)) for k in (1, 2, 3))
        ax4 = const("axis4", np.array([4], np.int64))
        xl = node("Reshape", [node("Add", [node("MatMul", [e, "gat_l_WT"], "xl_mm"),
                                          "gat_l_b"], "xl_flat"), shape], "xl")
        xr = node("Reshape", [node("Add", [node("MatMul", [e, "gat_r_WT"], "xr_mm"),
                                          "gat_r_b"], "xr_flat"), shape], "xr")
        # s[m, i, j] = W_r e_i + W_l e_j
        s = node("Add", [node("Unsqueeze", [xr, ax2], "xr_i"),
                         node("Unsqueeze", [xl, ax1], "xl_j")], "gat_s")
        s = node("LeakyRelu", [s], "gat_s_act", alpha=0.2)
        logits = node("ReduceSum", [node("Mul", [s, "gat_att"], "gat_s_att"), ax4],
                      "gat_logits", keepdims=0)  # [M, N, N, heads]
        pos = node("Slice", ["obs", const("pos_start", np.array([0], np.int64)),
                             const("pos_end", np.array([2], np.int64)), ax2], "pos")
        diff = node("Sub", [node("Unsqueeze", [pos, ax2], "pos_i"),
                            node("Unsqueeze", [pos, ax1], "pos_j")], "pos_diff")
        dist = node("Sqrt", [node("ReduceSum", [node("Mul", [diff, diff], "pos_sq"), ax3],
                                  "pos_d2", keepdims=0)], "pos_dist")
        edge = node("LessOrEqual", [dist, const("radius", np.array(cfg["radius"], np.float32))],
                    "edge")
        masked = node("Where", [node("Unsqueeze", [edge, ax3], "edge_h"), logits,
                                const("neg_inf", np.array(-np.inf, np.float32))], "gat_masked")
        alpha = node("Softmax", [masked], "gat_alpha", axis=2)
        z = node("Einsum", [alpha, xl], "gat_z", equation="mijh,mjhc->mihc")
        z = node("Add", [node("Reshape", [z, flat], "gat_z_flat"), "gat_bias"], "gat_out")
        parts.append(node("Tanh", [z], "z"))
    parts.append("h")
    cat = node("Concat", parts, "head_in", axis=-1)
    out = mlp(cat, "head", last_act=False)
    a = int(cfg["action_dim"])
    nodes.append(helper.make_node("Split", [out, const("split_a", np.array([a, a], np.int64))],
                                  ["loc", "raw"], axis=-1))
    lo = const("min_scale", np.array(cfg["min_scale"], np.float32))
    if cfg.get("max_scale") is None:  # unbounded: softplus(raw) + min
        node("Add", [node("Softplus", ["raw"], "softplus"), lo], "scale")
    else:  # min + (max - min) sigmoid(raw + shift) (clare.policy.network.action_scale)
        shift = const("scale_shift", np.array(scale.shift(cfg["min_scale"], cfg["max_scale"]),
                                              np.float32))
        span = const("scale_span", np.array(cfg["max_scale"] - cfg["min_scale"], np.float32))
        sig = node("Sigmoid", [node("Add", ["raw", shift], "raw_shifted")], "scale_sigmoid")
        node("Add", [node("Mul", [sig, span], "scale_part"), lo], "scale")
    node("Tanh", ["loc"], "action")

    def tensor(name: str, shape: list) -> onnx.ValueInfoProto:
        return helper.make_tensor_value_info(name, TensorProto.FLOAT, shape)

    graph = helper.make_graph(
        nodes, "clare_policy_actor",
        [tensor("obs", ["teams", "robots", int(cfg["obs_dim"])]),
         tensor("h", ["teams", "robots", int(cfg["h_dim"])])],
        [tensor(k, ["teams", "robots", a]) for k in OUTPUTS], inits)
    m = helper.make_model(graph, producer_name=producer,
                          opset_imports=[helper.make_opsetid("", OPSET)])
    m.ir_version = IR_VERSION
    onnx.checker.check_model(m)
    return m.SerializeToString()


@dataclass(frozen=True)
class PolicyParity:
    """One engine against the torch actor on random teams."""

    engine: str
    teams: int
    robots: str  # the team sizes checked
    samples: int  # robot actions compared
    max_abs_action: float
    max_abs_loc: float
    max_abs_scale: float
    edges_cut: float  # fraction of robot pairs outside the radius (the graph is not complete)
    tolerance: float
    seconds: float

    @property
    def passed(self) -> bool:
        return self.max_abs_action <= self.tolerance and self.max_abs_scale <= self.tolerance

    def to_dict(self) -> dict[str, Any]:
        return {**asdict(self), "passed": self.passed}


def check(actor: Any, engines: list[Any], teams: int = 200, tolerance: float = 1e-5,
          seed: int = 0) -> list[PolicyParity]:
    """Each engine's (action, loc, scale) against ``actor`` (the torch ActorNet) on ``teams``
    random teams of 1, 2, the trained size and twice it: observations standard normal with the
    positions uniform in [-r, r]^2 scaled so that some pairs fall outside the radius, h ~ N(0,1)."""
    import torch

    from clare.threads import torch_threads

    cfg = actor.cfg
    sizes = sorted({1, 2, int(cfg.n_robots), 2 * int(cfg.n_robots)})
    out = []
    for engine in engines:
        rng = np.random.default_rng(seed)  # every engine on the same teams
        t0 = time.perf_counter()
        diffs = [0.0, 0.0, 0.0]
        samples = 0
        cut = pairs = 0
        for n in sizes:
            obs = rng.standard_normal((teams, n, cfg.obs_dim)).astype(np.float32)
            obs[..., :2] = rng.uniform(-1.5, 1.5, (teams, n, 2)) * cfg.radius
            h = rng.standard_normal((teams, n, cfg.h_dim)).astype(np.float32)
            with torch.no_grad(), torch_threads(1):
                loc, scale = actor(torch.as_tensor(obs), torch.as_tensor(h))
                ref = (torch.tanh(loc).numpy(), loc.numpy(), scale.numpy())
            got = engine.run(obs, h)
            for k in range(3):
                diffs[k] = max(diffs[k], float(np.abs(ref[k] - got[k]).max()))
            samples += teams * n
            d = np.linalg.norm(obs[:, :, None, :2] - obs[:, None, :, :2], axis=-1)
            cut += int((d > cfg.radius).sum())
            pairs += teams * n * n
        out.append(PolicyParity(engine.name, teams, ",".join(map(str, sizes)), samples,
                                *diffs, round(cut / pairs, 3), tolerance,
                                round(time.perf_counter() - t0, 3)))
    return out
