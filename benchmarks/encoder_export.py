"""Benchmark: the default sentence encoder (all-MiniLM-L6-v2) written as ONNX by
clare.export.encoder_graph, checked against sentence-transformers (clare.export.encoder_graph.check:
two family sentences + its five unseen ones, one at a time and as a padded batch).

    .venv/bin/python benchmarks/encoder_export.py
"""

from __future__ import annotations

import os
import time

from clare.distill.encoders import sentence_transformer
from clare.export.encoder_graph import build, check
from clare.runtime.encoder import OnnxSentenceEncoder


def main() -> None:
    t0 = time.time()
    ref = sentence_transformer("all-MiniLM-L6-v2")
    data, cfg = build(ref.path, "benchmark")
    print(f"build {time.time() - t0:.1f} s, {len(data) / 1e6:.2f} MB, {cfg}")
    enc = OnnxSentenceEncoder(data, (ref.path / "tokenizer.json").read_bytes(), cfg)
    t0 = time.time()
    r = check(ref, enc, ["Find the flag and bring it home.", "Defend the flag."])
    print(r, f"{time.time() - t0:.1f} s (sentence-transformers' import included); load "
          f"{os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
