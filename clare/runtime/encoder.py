"""A bundle's sentence encoder (``clare export --encoder``) at run time: the HF ``tokenizers``
package (Rust, no torch) and onnxruntime.

:class:`OnnxSentenceEncoder` has the encoder interface the runtime needs
(``encode(list[str]) -> float32 [N, d]``, unit rows): it tokenises as sentence-transformers does
for a BERT model (each text stripped of surrounding whitespace, the tokenizer's own
normaliser and ``[CLS] ... [SEP]`` template, truncated to ``max_seq_length``, a batch padded to
its longest text) and runs the graph of :mod:`clare.export.encoder_graph` (mean pooling and
normalisation inside). The session is made on the first sentence, not at load: a robot that
runs a cached instruction never pays for it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from clare.runtime.manifest import BundleError


class OnnxSentenceEncoder:
    """The exported sentence encoder (module docstring)."""

    def __init__(self, graph: bytes, tokenizer: bytes, config: dict[str, Any],
                 threads: int = 1) -> None:
        self._graph, self._tok_json = graph, tokenizer
        self.config = config
        self.threads = max(1, threads)
        self._session = None
        self._tokenizer = None

    @property
    def id(self) -> str:
        return str(self.config.get("id", "bundle-encoder"))

    @property
    def dim(self) -> int:
        return int(self.config["dim"])

    def _load(self) -> tuple[Any, Any]:
        if self._session is None:
            try:
                import onnxruntime as ort
                from tokenizers import Tokenizer
            except ImportError as err:
                raise BundleError(
                    f"the bundle's sentence encoder needs onnxruntime and tokenizers ({err})",
                    hint="pip install onnxruntime tokenizers") from None
            tok = Tokenizer.from_str(self._tok_json.decode("utf-8"))
            tok.no_padding()
            tok.enable_truncation(max_length=int(self.config["max_seq_length"]))
            so = ort.SessionOptions()
            so.intra_op_num_threads = self.threads
            so.inter_op_num_threads = 1
            so.log_severity_level = 3
            try:
                self._session = ort.InferenceSession(self._graph, so,
                                                     providers=["CPUExecutionProvider"])
            except Exception as err:  # onnxruntime raises its own untyped errors
                raise BundleError(f"onnxruntime cannot load the bundle's encoder: {err}") \
                    from None
            self._tokenizer = tok
        return self._tokenizer, self._session

    def tokenize(self, texts: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
        """(input_ids, attention_mask), int64 ``[N, T]``, padded with 0 to the longest."""
        tok, _ = self._load()
        encs = tok.encode_batch([str(t).strip() for t in texts])
        n = max(len(e.ids) for e in encs)
        ids = np.zeros((len(encs), n), np.int64)
        mask = np.zeros((len(encs), n), np.int64)
        for i, e in enumerate(encs):
            ids[i, : len(e.ids)] = e.ids
            mask[i, : len(e.ids)] = 1
        return ids, mask

    def encode(self, texts: Sequence[str]) -> np.ndarray:
        texts = list(texts)
        if not texts:
            return np.zeros((0, self.dim), np.float32)
        _, session = self._load()
        ids, mask = self.tokenize(texts)
        return session.run(None, {"input_ids": ids, "attention_mask": mask})[0]
