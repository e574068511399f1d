"""Exploration pairs as arrays for D_phi: embeddings ``[N, d]`` and the four targets.

Targets (thesis 3.5.1): ``roi`` float32 ``[N, 100]`` (the grid cells, row-major), and class
indices ``confidence`` (of :data:`~clare.explore.labels.CONFIDENCES`), ``colour`` (of
:data:`~clare.explore.labels.COLOURS`) and ``count`` (count - 1). Embeddings come from a
:mod:`clare.distill.encoders` encoder, cached on disk (:class:`~clare.distill.encoders.
CachedEncoder`), so a second run of the same sentences encodes nothing.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from clare.errors import DistillError
from clare.explore.describe import ExploreSentence, load_jsonl
from clare.explore.labels import COLOURS, CONFIDENCES, GRID, ExploreLabel


@dataclass(frozen=True)
class Targets:
    """The ground truth of N pairs."""

    roi: np.ndarray
    confidence: np.ndarray
    colour: np.ndarray
    count: np.ndarray

    def __len__(self) -> int:
        return int(self.roi.shape[0])

    def take(self, idx: np.ndarray) -> Targets:
        return Targets(self.roi[idx], self.confidence[idx], self.colour[idx], self.count[idx])


@dataclass(frozen=True)
class Pairs:
    """N sentences, their embeddings and their targets."""

    texts: tuple[str, ...]
    embeddings: np.ndarray
    targets: Targets

    def __len__(self) -> int:
        return len(self.texts)

    def take(self, idx: np.ndarray) -> Pairs:
        return Pairs(tuple(self.texts[i] for i in idx), self.embeddings[idx],
                     self.targets.take(idx))


def targets(labels: Sequence[ExploreLabel]) -> Targets:
    """The target arrays of ``labels``."""
    if not labels:
        raise DistillError("no labels")
    return Targets(
        np.asarray([lab.roi for lab in labels], dtype=np.float32).reshape(-1, GRID * GRID),
        np.asarray([CONFIDENCES.index(lab.confidence) for lab in labels], dtype=np.int64),
        np.asarray([COLOURS.index(lab.colour) for lab in labels], dtype=np.int64),
        np.asarray([lab.count - 1 for lab in labels], dtype=np.int64))


def make_pairs(records: Sequence[ExploreSentence], encoder) -> Pairs:
    """Embed the records' sentences with ``encoder`` and collect their targets."""
    if not records:
        raise DistillError("no exploration pairs to use")
    texts = tuple(r.text for r in records)
    emb = np.asarray(encoder.encode(list(texts)), dtype=np.float32)
    return Pairs(texts, emb, targets([r.explore_label for r in records]))


def split_records(records: Sequence[ExploreSentence]) -> tuple[list[ExploreSentence],
                                                                list[ExploreSentence]]:
    """(training records, held-out records) by their ``split`` field."""
    train = [r for r in records if r.split == "train"]
    held = [r for r in records if r.split == "heldout"]
    return train, held


def validation_records(records: Sequence[ExploreSentence]) -> list[ExploreSentence]:
    """The validation records (``split`` = ``"val"``: ``clare sentences --explore --val-n``)."""
    return [r for r in records if r.split == "val"]


def load(path: str | Path) -> list[ExploreSentence]:
    """Exploration pairs from a JSONL file (``clare sentences --explore``)."""
    return load_jsonl(path)


def digest(records: Sequence[ExploreSentence]) -> str:
    """A content hash of the training texts and labels (goes into the model's metadata)."""
    h = hashlib.sha256()
    for r in records:
        h.update(r.text.encode())
        h.update(b"\x1f")
        h.update(r.state.encode())
        h.update(b"\x1e")
    return h.hexdigest()[:16]
