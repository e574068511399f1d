"""The sentence encoder (a BERT sentence-transformers model, the default all-MiniLM-L6-v2) as one
ONNX graph, written node by node from its safetensors weights, and its parity check.

``clare export MODEL --encoder`` puts it in the bundle so that a robot can embed a *new*
instruction without torch (:mod:`clare.runtime.encoder`: the HF ``tokenizers`` package and
onnxruntime). Graph ``encoder``: (input_ids, attention_mask, both int64 ``[B, T]``) ->
embedding ``[B, d]``, what sentence-transformers computes for ``modules.json`` =
Transformer, Pooling (mean), Normalize:

1. x = LayerNorm(word_emb[ids] + pos_emb[0:T] + type_emb[0]) (single sentences: token type 0);
2. each layer: x = LN(x + W_o MHA(x)), x = LN(x + W_2 GELU(W_1 x)), attention scores
   ``q k^T / sqrt(d_head) + (1 - mask) * min_float32`` (HF's extended mask), GELU exact (erf);
3. mean pooling over the mask, ``sum(x * m) / max(sum(m), 1e-9)``, then
   ``x / max(|x|, 1e-12)`` (``torch.nn.functional.normalize``).

Built with ``onnx.helper`` rather than traced (the legacy tracer is deprecated, the dynamo one
needs onnxscript): the bytes depend only on the weights. That it computes what the torch encoder
computes is checked on every export (:func:`check`: cosine and max |diff| on the bundle's
sentences and some unseen ones).
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from clare.errors import ClareError
from clare.export.graphs import IR_VERSION, OPSET

INPUTS = ["input_ids", "attention_mask"]
OUTPUTS = ["embedding"]
#: sentences outside every bundle's task family, for the parity check (new instructions)
UNSEEN = (
    "Go and fetch the red box from the loading dock.",
    "  patrol the perimeter, then return to the charging station  ",
    "If you see an intruder, follow it and report its position!",
    "Wait.",
    "Pick up every flag, one after another, and bring each back to base before the timer "
    "runs out; avoid the enemies on the way and never leave a flag behind unattended.",
)


class EncoderExportError(ClareError):
    """The sentence encoder cannot be exported: not a BERT sentence-transformers model."""


def _config(path: Path) -> dict[str, Any]:
    def read(name: str) -> Any:
        f = path / name
        return json.loads(f.read_text()) if f.is_file() else None

    cfg, modules = read("config.json"), read("modules.json") or []
    pooling = read("1_Pooling/config.json") or {}
    sbert = read("sentence_bert_config.json") or {}
    kinds = [m.get("type", "").rsplit(".", 1)[-1] for m in modules]
    if cfg is None or cfg.get("model_type") != "bert" or kinds[:2] != ["Transformer", "Pooling"]:
        raise EncoderExportError(
            f"{path}: only BERT sentence-transformers models (Transformer, Pooling[, Normalize])"
            f" can be exported; this is {cfg and cfg.get('model_type')} with modules {kinds}",
            hint="use the default encoder all-MiniLM-L6-v2, or leave out --encoder")
    if not pooling.get("pooling_mode_mean_tokens") or any(
            pooling.get(k) for k in ("pooling_mode_cls_token", "pooling_mode_max_tokens",
                                     "pooling_mode_mean_sqrt_len_tokens")):
        raise EncoderExportError(f"{path}: only mean pooling is exported (got {pooling})")
    if cfg.get("hidden_act") != "gelu" or cfg.get("position_embedding_type",
                                                  "absolute") != "absolute":
        raise EncoderExportError(f"{path}: hidden_act {cfg.get('hidden_act')!r}, position "
                                 f"embeddings {cfg.get('position_embedding_type')!r}: only "
                                 "gelu and absolute are exported")
    return {"hidden": int(cfg["hidden_size"]), "heads": int(cfg["num_attention_heads"]),
            "layers": int(cfg["num_hidden_layers"]), "eps": float(cfg["layer_norm_eps"]),
            "max_positions": int(cfg["max_position_embeddings"]),
            "max_seq_length": int(sbert.get("max_seq_length") or cfg["max_position_embeddings"]),
            "normalize": "Normalize" in kinds, "do_lower_case": bool(sbert.get("do_lower_case"))}


def build(path: str | Path, producer: str,
          projection: np.ndarray | None = None) -> tuple[bytes, dict[str, Any]]:
    """(serialised ONNX model, config) of the sentence-transformers model directory ``path``;
    with ``projection`` ``[d, D]`` (a ``NAME@D`` encoder), the embedding is then projected to D
    and renormalised (:class:`clare.distill.encoders.ProjectedEncoder`)."""
    import onnx
    from onnx import TensorProto, helper, numpy_helper
    from safetensors.numpy import load_file

    path = Path(path)
    cfg = _config(path)
    if not (path / "model.safetensors").is_file() or not (path / "tokenizer.json").is_file():
        raise EncoderExportError(f"{path}: model.safetensors and tokenizer.json are needed")
    raw = load_file(str(path / "model.safetensors"))
    w = {k.removeprefix("bert."): np.ascontiguousarray(v, np.float32) for k, v in raw.items()
         if v.dtype.kind == "f"}
    d, heads, eps = cfg["hidden"], cfg["heads"], cfg["eps"]
    dh = d // heads
    inits: list[onnx.TensorProto] = []

    def const(name: str, value: np.ndarray) -> str:
        inits.append(numpy_helper.from_array(np.asarray(value), name))
        return name

    def lin_t(prefix: str, key: str) -> tuple[str, str]:
        """W^T and b of the linear layer ``key`` (MatMul on the right)."""
        return (const(f"{prefix}_WT", np.ascontiguousarray(w[f"{key}.weight"].T)),
                const(f"{prefix}_b", w[f"{key}.bias"]))

    node = helper.make_node
    nodes = [
        node("Shape", ["input_ids"], ["T"], start=1, end=2),
        node("Gather", [const("word_emb", w["embeddings.word_embeddings.weight"]),
                        "input_ids"], ["e_word"]),
        node("Slice", [const("pos_emb", w["embeddings.position_embeddings.weight"]),
                       const("zero1", np.array([0], np.int64)), "T",
                       const("axis0", np.array([0], np.int64))], ["e_pos"]),
        node("Add", ["e_word", "e_pos"], ["e_wp"]),
        node("Add", ["e_wp", const("type0", w["embeddings.token_type_embeddings.weight"][0])],
             ["e_sum"]),
        node("LayerNormalization", ["e_sum", const("emb_ln_g", w["embeddings.LayerNorm.weight"]),
                                    const("emb_ln_b", w["embeddings.LayerNorm.bias"])],
             ["x0"], axis=-1, epsilon=eps),
        # (1 - mask) * min_float32, [B, 1, 1, T]
        node("Cast", ["attention_mask"], ["mask_f"], to=TensorProto.FLOAT),
        node("Sub", [const("one", np.float32(1.0)), "mask_f"], ["mask_inv"]),
        node("Mul", ["mask_inv", const("minf", np.float32(np.finfo(np.float32).min))],
             ["mask_bias2"]),
        node("Unsqueeze", ["mask_bias2", const("axes12", np.array([1, 2], np.int64))],
             ["mask_bias"]),
    ]
    split = const("split_qkv", np.array([d, d, d], np.int64))
    heads_shape = const("shape_heads", np.array([0, 0, heads, dh], np.int64))
    flat_shape = const("shape_flat", np.array([0, 0, d], np.int64))
    scale = const("scale", np.float32(1.0 / np.sqrt(dh)))
    half, sqrt2 = const("half", np.float32(0.5)), const("sqrt2", np.float32(np.sqrt(2.0)))
    x = "x0"
    for i in range(cfg["layers"]):
        p, key = f"l{i}_", f"encoder.layer.{i}"
        qkv = const(f"{p}qkv_WT", np.ascontiguousarray(np.concatenate(
            [w[f"{key}.attention.self.{n}.weight"] for n in ("query", "key", "value")]).T))
        qkv_b = const(f"{p}qkv_b", np.concatenate(
            [w[f"{key}.attention.self.{n}.bias"] for n in ("query", "key", "value")]))
        wo, bo = lin_t(f"{p}attn_out", f"{key}.attention.output.dense")
        w1, b1 = lin_t(f"{p}ffn_in", f"{key}.intermediate.dense")
        w2, b2 = lin_t(f"{p}ffn_out", f"{key}.output.dense")
        nodes += [
            node("MatMul", [x, qkv], [f"{p}qkv0"]),
            node("Add", [f"{p}qkv0", qkv_b], [f"{p}qkv"]),
            node("Split", [f"{p}qkv", split], [f"{p}q", f"{p}k", f"{p}v"], axis=-1),
            node("Reshape", [f"{p}q", heads_shape], [f"{p}q4"]),
            node("Reshape", [f"{p}k", heads_shape], [f"{p}k4"]),
            node("Reshape", [f"{p}v", heads_shape], [f"{p}v4"]),
            node("Transpose", [f"{p}q4"], [f"{p}qh"], perm=[0, 2, 1, 3]),  # [B, H, T, dh]
            node("Transpose", [f"{p}k4"], [f"{p}kh"], perm=[0, 2, 3, 1]),  # [B, H, dh, T]
            node("Transpose", [f"{p}v4"], [f"{p}vh"], perm=[0, 2, 1, 3]),
            node("MatMul", [f"{p}qh", f"{p}kh"], [f"{p}s0"]),
            node("Mul", [f"{p}s0", scale], [f"{p}s1"]),
            node("Add", [f"{p}s1", "mask_bias"], [f"{p}s"]),
            node("Softmax", [f"{p}s"], [f"{p}a"], axis=-1),
            node("MatMul", [f"{p}a", f"{p}vh"], [f"{p}c4"]),
            node("Transpose", [f"{p}c4"], [f"{p}c3"], perm=[0, 2, 1, 3]),
            node("Reshape", [f"{p}c3", flat_shape], [f"{p}c"]),
            node("MatMul", [f"{p}c", wo], [f"{p}o0"]),
            node("Add", [f"{p}o0", bo], [f"{p}o"]),
            node("Add", [f"{p}o", x], [f"{p}r1"]),
            node("LayerNormalization", [
                f"{p}r1", const(f"{p}ln1_g", w[f"{key}.attention.output.LayerNorm.weight"]),
                const(f"{p}ln1_b", w[f"{key}.attention.output.LayerNorm.bias"])],
                [f"{p}x1"], axis=-1, epsilon=eps),
            node("MatMul", [f"{p}x1", w1], [f"{p}f0"]),
            node("Add", [f"{p}f0", b1], [f"{p}f1"]),
            # GELU(u) = u * (1 + erf(u / sqrt 2)) / 2
            node("Div", [f"{p}f1", sqrt2], [f"{p}g0"]),
            node("Erf", [f"{p}g0"], [f"{p}g1"]),
            node("Add", [f"{p}g1", "one"], [f"{p}g2"]),
            node("Mul", [f"{p}f1", f"{p}g2"], [f"{p}g3"]),
            node("Mul", [f"{p}g3", half], [f"{p}g"]),
            node("MatMul", [f"{p}g", w2], [f"{p}f2"]),
            node("Add", [f"{p}f2", b2], [f"{p}f3"]),
            node("Add", [f"{p}f3", f"{p}x1"], [f"{p}r2"]),
            node("LayerNormalization", [
                f"{p}r2", const(f"{p}ln2_g", w[f"{key}.output.LayerNorm.weight"]),
                const(f"{p}ln2_b", w[f"{key}.output.LayerNorm.bias"])],
                [f"{p}x2"], axis=-1, epsilon=eps),
        ]
        x = f"{p}x2"
    nodes += [
        node("Unsqueeze", ["mask_f", const("axis_last", np.array([-1], np.int64))], ["m3"]),
        node("Mul", [x, "m3"], ["xm"]),
        node("ReduceSum", ["xm", const("axis_t", np.array([1], np.int64))], ["xsum"],
             keepdims=0),
        node("ReduceSum", ["m3", "axis_t"], ["msum"], keepdims=0),
        node("Max", ["msum", const("eps_mean", np.float32(1e-9))], ["mden"]),
        node("Div", ["xsum", "mden"], ["pooled" if cfg["normalize"] else "embedding"]),
    ]
    if cfg["normalize"]:
        nodes += [
            node("ReduceL2", ["pooled"], ["norm"], axes=[-1], keepdims=1),  # axes: attr, opset 17
            node("Max", ["norm", const("eps_norm", np.float32(1e-12))], ["nden"]),
            node("Div", ["pooled", "nden"], ["embedding"]),
        ]
    ids = helper.make_tensor_value_info("input_ids", TensorProto.INT64, ["batch", "tokens"])
    mask = helper.make_tensor_value_info("attention_mask", TensorProto.INT64,
                                         ["batch", "tokens"])
    if projection is not None:
        p = np.ascontiguousarray(projection, np.float32)
        if p.ndim != 2 or p.shape[0] != d:
            raise EncoderExportError(f"a projection of shape {p.shape} does not fit the "
                                     f"encoder's {d}-d embeddings")
        for n in nodes:  # the encoder's own output becomes the projection's input
            outs = ["full" if o == "embedding" else o for o in n.output]
            del n.output[:]
            n.output.extend(outs)
        nodes += [
            node("MatMul", ["full", const("projection", p)], ["projected"]),
            node("ReduceL2", ["projected"], ["pnorm"], axes=[-1], keepdims=1),
            node("Max", ["pnorm", "eps_norm" if cfg["normalize"]
                         else const("eps_norm", np.float32(1e-12))], ["pden"]),
            node("Div", ["projected", "pden"], ["embedding"]),
        ]
        d = int(p.shape[1])
    out = helper.make_tensor_value_info("embedding", TensorProto.FLOAT, ["batch", d])
    graph = helper.make_graph(nodes, "clare_sentence_encoder", [ids, mask], [out], inits)
    m = helper.make_model(graph, producer_name=producer,
                          opset_imports=[helper.make_opsetid("", OPSET)])
    m.ir_version = IR_VERSION
    onnx.checker.check_model(m)
    return m.SerializeToString(), {**cfg, "dim": d}


@dataclass(frozen=True)
class EncoderParity:
    """The exported encoder against the torch one on ``count`` sentences."""

    count: int
    min_cosine: float
    max_abs_diff: float
    tolerance: float
    passed: bool
    seconds: float

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def check(reference: Any, exported: Any, sentences: list[str],
          tolerance: float = 1e-5) -> EncoderParity:
    """Both encoders on ``sentences`` (plus :data:`UNSEEN`), one at a time and as one batch
    (padding): passed when every component is within ``tolerance``."""
    t0 = time.perf_counter()
    texts = list(dict.fromkeys([*sentences, *UNSEEN]))
    want = np.asarray(reference.encode(texts), np.float32)
    got_batch = exported.encode(texts)
    got_one = np.concatenate([exported.encode([t]) for t in texts])
    diff = max(float(np.abs(got_batch - want).max()), float(np.abs(got_one - want).max()))
    cos = min(float((got_batch * want).sum(-1).min()), float((got_one * want).sum(-1).min()))
    return EncoderParity(len(texts), cos, diff, tolerance, diff <= tolerance,
                         time.perf_counter() - t0)
