"""The tracker's computation as ONNX graphs, written node by node from its weights.

Four graphs, one per call a robot makes (thesis 4.2, :mod:`clare.distill.model`):

- ``context``: y ``[B, d]`` -> c = W_y y + b_i ``[B, 3d]`` (once per instruction);
- ``start``:   (h0 ``[B, d]``, c ``[B|1, 3d]``) -> (h ``[B, d]``, logits ``[B, L]``): the start
  step on the start bit, with W_s (start cell) or W_h;
- ``step``:    (h, events ``[B, n]`` float, c) -> (h', logits): one event step *and* its decode,
  fused so that a robot makes one call per control tick;
- ``decode``:  h -> logits.

The graphs are built with ``onnx.helper`` rather than traced: the bytes depend only on the weights
(so an export is reproducible and its content hashes are stable), and each node is the
``TrackerNet`` line it mirrors. That the graphs compute what the torch model computes is not taken
on trust: :mod:`clare.export.parity` checks it on every export.
"""

from __future__ import annotations

import numpy as np

#: ONNX opset of every exported graph (recorded in the manifest).
OPSET = 17
#: ONNX IR version written (readable by onnxruntime >= 1.14).
IR_VERSION = 8


def _weights(state: dict[str, np.ndarray], config: dict) -> dict[str, np.ndarray]:
    """The TrackerNet parameters as float32 arrays, laid out as the graphs use them."""
    f = {k: np.ascontiguousarray(v, dtype=np.float32) for k, v in state.items()}
    w_e = f["w_e.weight"]  # [3d, n + 1]
    out = {
        "W_e": np.ascontiguousarray(w_e[:, :-1].T),  # [n, 3d]
        "start_bit": np.ascontiguousarray(w_e[:, -1]),  # [3d]
        "W_y": f["w_y.weight"], "b_y": f["w_y.bias"],
        "W_h": f["w_h.weight"], "b_h": f["w_h.bias"],
        "W_1": f["decoder.0.weight"], "b_1": f["decoder.0.bias"],
        "W_2": f["decoder.2.weight"], "b_2": f["decoder.2.bias"],
    }
    if config.get("start_cell"):
        out["W_s"], out["b_s"] = f["w_s.weight"], f["w_s.bias"]
    return out


def build(state: dict[str, np.ndarray], config: dict, producer: str) -> dict[str, bytes]:
    """Serialised ONNX models ``{"context", "start", "step", "decode"}`` of one TrackerNet.

    ``state``: its ``state_dict`` as numpy arrays; ``config``: its ``ModelConfig`` as a dict."""
    import onnx
    from onnx import TensorProto, helper, numpy_helper

    w = _weights(state, config)
    d, n = int(config["dim"]), int(config["n_events"])
    n_out = int(config["n_tasks"]) + int(config["n_states"])

    def tensor(name: str, shape: list) -> onnx.ValueInfoProto:
        return helper.make_tensor_value_info(name, TensorProto.FLOAT, shape)

    def inits(*names: str) -> list[onnx.TensorProto]:
        return [numpy_helper.from_array(w[k], k) for k in names]

    split = numpy_helper.from_array(np.array([d, d, d], dtype=np.int64), "split3")

    def gru(prefix: str, a: str, h: str, w_rec: str, b_rec: str) -> list[onnx.NodeProto]:
        """The GRU update of ``TrackerNet.cell``: ``a`` input pre-activation, ``h`` state."""
        p = prefix
        return [
            helper.make_node("Gemm", [h, w_rec, b_rec], [f"{p}b"], transB=1),
            helper.make_node("Split", [a, "split3"], [f"{p}a_r", f"{p}a_z", f"{p}a_n"], axis=-1),
            helper.make_node("Split", [f"{p}b", "split3"], [f"{p}b_r", f"{p}b_z", f"{p}b_n"],
                             axis=-1),
            helper.make_node("Add", [f"{p}a_r", f"{p}b_r"], [f"{p}pre_r"]),
            helper.make_node("Sigmoid", [f"{p}pre_r"], [f"{p}r"]),
            helper.make_node("Add", [f"{p}a_z", f"{p}b_z"], [f"{p}pre_z"]),
            helper.make_node("Sigmoid", [f"{p}pre_z"], [f"{p}z"]),
            helper.make_node("Mul", [f"{p}r", f"{p}b_n"], [f"{p}rb_n"]),
            helper.make_node("Add", [f"{p}a_n", f"{p}rb_n"], [f"{p}pre_n"]),
            helper.make_node("Tanh", [f"{p}pre_n"], [f"{p}n"]),
            # h' = n + z * (h - n)
            helper.make_node("Sub", [h, f"{p}n"], [f"{p}h_minus_n"]),
            helper.make_node("Mul", [f"{p}z", f"{p}h_minus_n"], [f"{p}z_h_minus_n"]),
            helper.make_node("Add", [f"{p}n", f"{p}z_h_minus_n"], ["h_next"]),
        ]

    def decoder(h: str) -> list[onnx.NodeProto]:
        return [
            helper.make_node("Gemm", [h, "W_1", "b_1"], ["dec_pre"], transB=1),
            helper.make_node("Relu", ["dec_pre"], ["dec_hidden"]),
            helper.make_node("Gemm", ["dec_hidden", "W_2", "b_2"], ["logits"], transB=1),
        ]

    def model(name: str, nodes, inputs, outputs, initializers) -> bytes:
        graph = helper.make_graph(nodes, f"clare_tracker_{name}", inputs, outputs, initializers)
        m = helper.make_model(graph, producer_name=producer,
                              opset_imports=[helper.make_opsetid("", OPSET)])
        m.ir_version = IR_VERSION
        onnx.checker.check_model(m)
        return m.SerializeToString()

    rec = ("W_s", "b_s") if config.get("start_cell") else ("W_h", "b_h")
    out: dict[str, bytes] = {}
    out["context"] = model(
        "context",
        [helper.make_node("Gemm", ["y", "W_y", "b_y"], ["ctx"], transB=1)],
        [tensor("y", ["batch", d])], [tensor("ctx", ["batch", 3 * d])], inits("W_y", "b_y"))
    out["start"] = model(
        "start",
        # a = c + W_e[:, start bit] ([1|B, 3d]; broadcast against h0's rows in the cell)
        [helper.make_node("Add", ["ctx", "start_bit"], ["a"]),
         *gru("", "a", "h0", *rec), *decoder("h_next")],
        [tensor("h0", ["batch", d]), tensor("ctx", ["ctx_batch", 3 * d])],
        [tensor("h_next", ["batch", d]), tensor("logits", ["batch", n_out])],
        [*inits("start_bit", *rec, "W_1", "b_1", "W_2", "b_2"), split])
    out["step"] = model(
        "step",
        [helper.make_node("MatMul", ["events", "W_e"], ["we_x"]),
         helper.make_node("Add", ["we_x", "ctx"], ["a"]),
         *gru("", "a", "h", "W_h", "b_h"), *decoder("h_next")],
        [tensor("h", ["batch", d]), tensor("events", ["batch", n]),
         tensor("ctx", ["ctx_batch", 3 * d])],
        [tensor("h_next", ["batch", d]), tensor("logits", ["batch", n_out])],
        [*inits("W_e", "W_h", "b_h", "W_1", "b_1", "W_2", "b_2"), split])
    out["decode"] = model(
        "decode",
        decoder("h"),
        [tensor("h", ["batch", d])], [tensor("logits", ["batch", n_out])],
        inits("W_1", "b_1", "W_2", "b_2"))
    return out
