"""Would int8 weights bring one robot's tracker step under 20 us? The product that dominates it,
side by side: numpy float32, onnxruntime float32 and onnxruntime int8 (dynamic quantisation of
the weights, ``onnxruntime.quantization.quantize_dynamic``), one thread each, batch 1.

The shape is the default tracker's (issue 16): W_h (d x 3d) and the decoder's first layer
(d x 256) fused into one (d + 1) x (3d + 256) product, d = 384 (all-MiniLM-L6-v2). Random
weights: timing only; the relative error printed is of these random weights, not of a model.
Prints medians and the ratios::

    OMP_NUM_THREADS=1 python benchmarks/runtime_int8.py --repeats 3000
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np


def median_us(fn, repeats: int) -> float:
    for _ in range(200):
        fn()
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return float(np.median(times) * 1e6)


def main() -> None:
    import onnx
    import onnxruntime as ort
    from onnx import TensorProto, helper, numpy_helper
    from onnxruntime.quantization import QuantType, quantize_dynamic

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dim", type=int, default=384)
    parser.add_argument("--decoder-hidden", type=int, default=256)
    parser.add_argument("--repeats", type=int, default=3000)
    args = parser.parse_args()
    k, n = args.dim + 1, 3 * args.dim + args.decoder_hidden
    rng = np.random.default_rng(0)
    w = (rng.standard_normal((k, n)) * k**-0.5).astype(np.float32)
    x = rng.standard_normal((1, k)).astype(np.float32)

    graph = helper.make_graph(
        [helper.make_node("MatMul", ["x", "W"], ["y"])], "step",
        [helper.make_tensor_value_info("x", TensorProto.FLOAT, [1, k])],
        [helper.make_tensor_value_info("y", TensorProto.FLOAT, [1, n])],
        [numpy_helper.from_array(w, "W")])
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    options = ort.SessionOptions()
    options.intra_op_num_threads = options.inter_op_num_threads = 1
    with tempfile.TemporaryDirectory() as tmp:
        fp32, int8 = Path(tmp) / "fp32.onnx", Path(tmp) / "int8.onnx"
        onnx.save(model, fp32)
        quantize_dynamic(str(fp32), str(int8), weight_type=QuantType.QInt8)
        s32 = ort.InferenceSession(str(fp32), options, providers=["CPUExecutionProvider"])
        s8 = ort.InferenceSession(str(int8), options, providers=["CPUExecutionProvider"])
        feed = {"x": x}
        t_np = median_us(lambda: x @ w, args.repeats)
        t32 = median_us(lambda: s32.run(None, feed), args.repeats)
        t8 = median_us(lambda: s8.run(None, feed), args.repeats)
        y, y8 = s32.run(None, feed)[0], s8.run(None, feed)[0]
    print(f"product {k} x {n} (float32 {k * n * 4 / 2**20:.2f} MiB, int8 {k * n / 2**20:.2f} MiB), "
          f"threads 1, load {os.getloadavg()[0]:.1f}")
    print(f"numpy float32        {t_np:7.1f} us")
    print(f"onnxruntime float32  {t32:7.1f} us")
    print(f"onnxruntime int8     {t8:7.1f} us   ({t32 / t8:.2f}x faster than float32)")
    print(f"int8 max |error| / max |y| = {np.abs(y - y8).max() / np.abs(y).max():.3g} "
          "(random weights)")


if __name__ == "__main__":
    main()
