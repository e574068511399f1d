"""Exploration labels (thesis 3.2): a region of interest on a 10x10 map and the target's class.

A :class:`ExploreLabel` is the ground truth a sentence describes: the ROI, a compact
(4-connected) patch of ``m`` cells, 2 <= m <= 20, of a ``GRID x GRID`` binary grid; the target
colour (one of :data:`COLOURS`); the target count (1-5); the confidence level (low, moderate,
high); and the size label, a function of ``m`` (:func:`size_label`). Labels are immutable and
round-trip through a JSON dict (:meth:`ExploreLabel.to_dict` / :meth:`ExploreLabel.from_dict`,
the grid as ten strings of ``0``/``1``, row 0 the top row, the north).

:func:`sample_label` draws one from a ``random.Random``: deterministic per seed. The patch grows
from a uniformly drawn cell by adding frontier cells, each weighted by how many of its
neighbours are already in the patch (so patches stay compact, not snake-like).
"""

from __future__ import annotations

import random
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from clare.errors import DistillError

GRID = 10
MIN_CELLS, MAX_CELLS = 2, 20
COLOURS: tuple[str, ...] = ("red", "blue", "green", "yellow", "purple")
COUNTS: tuple[int, ...] = (1, 2, 3, 4, 5)
CONFIDENCES: tuple[str, ...] = ("low", "moderate", "high")
#: Size labels and the largest cell count of each (2-4 tiny, ..., 18-20 huge).
SIZE_LABELS: tuple[tuple[str, int], ...] = (("tiny", 4), ("small", 8), ("medium", 13),
                                            ("large", 17), ("huge", MAX_CELLS))
#: Per-axis position bins of the patch centroid (cell units, 0..9): their upper edges.
#: 0 the top/left edge, 1 upper/left, 2 middle, 3 lower/right, 4 the bottom/right edge.
AXIS_EDGES: tuple[float, ...] = (1.5, 3.5, 5.5, 7.5)


def size_label(cells: int) -> str:
    """The size word of a patch of ``cells`` cells (:data:`SIZE_LABELS`)."""
    if not MIN_CELLS <= cells <= MAX_CELLS:
        raise DistillError(f"a region of interest has {MIN_CELLS}-{MAX_CELLS} cells, got {cells}")
    return next(name for name, top in SIZE_LABELS if cells <= top)


def axis_bin(x: float) -> int:
    """The position bin (0-4) of a centroid coordinate (:data:`AXIS_EDGES`)."""
    return sum(x >= e for e in AXIS_EDGES)


def is_compact(grid: np.ndarray) -> bool:
    """True when the set cells of ``grid`` form one 4-connected patch."""
    cells = {(int(r), int(c)) for r, c in zip(*np.nonzero(grid), strict=True)}
    if not cells:
        return False
    todo, seen = [next(iter(cells))], set()
    while todo:
        r, c = todo.pop()
        if (r, c) in seen:
            continue
        seen.add((r, c))
        todo += [n for n in ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)) if n in cells]
    return seen == cells


@dataclass(frozen=True)
class ExploreLabel:
    """One exploration label: the ROI (row-major tuple of ``GRID*GRID`` 0/1), colour, count,
    confidence; ``size`` is derived from the ROI and checked."""

    roi: tuple[int, ...]
    colour: str
    count: int
    confidence: str
    size: str

    def __post_init__(self) -> None:
        if len(self.roi) != GRID * GRID or any(v not in (0, 1) for v in self.roi):
            raise DistillError(f"an ROI is {GRID * GRID} cells of 0 or 1")
        if self.colour not in COLOURS:
            raise DistillError(f"unknown colour {self.colour!r}",
                               hint=f"one of {', '.join(COLOURS)}")
        if self.count not in COUNTS:
            raise DistillError(f"the target count is 1-5, got {self.count!r}")
        if self.confidence not in CONFIDENCES:
            raise DistillError(f"unknown confidence {self.confidence!r}",
                               hint=f"one of {', '.join(CONFIDENCES)}")
        if self.size != size_label(self.cells):
            raise DistillError(f"size label {self.size!r} does not match an ROI of "
                               f"{self.cells} cells (expected {size_label(self.cells)!r})")
        if not is_compact(self.grid):
            raise DistillError("the ROI is not one 4-connected patch")

    @classmethod
    def make(cls, grid: np.ndarray | Iterable[Iterable[int]], colour: str, count: int,
             confidence: str) -> ExploreLabel:
        """A label from a ``GRID x GRID`` array (the size label derived)."""
        g = np.asarray(grid, dtype=np.int64)
        if g.shape != (GRID, GRID):
            raise DistillError(f"an ROI grid is {GRID}x{GRID}, got shape {g.shape}")
        roi = tuple(int(v) for v in g.reshape(-1))
        m = sum(roi)
        if not MIN_CELLS <= m <= MAX_CELLS:
            raise DistillError(f"a region of interest has {MIN_CELLS}-{MAX_CELLS} cells, got {m}")
        return cls(roi, colour, count, confidence, size_label(m))

    @property
    def grid(self) -> np.ndarray:
        """The ROI as a ``GRID x GRID`` uint8 array (row 0 the north)."""
        return np.asarray(self.roi, dtype=np.uint8).reshape(GRID, GRID)

    @property
    def cells(self) -> int:
        return sum(self.roi)

    @property
    def percent(self) -> int:
        """The share of the map the ROI covers, in percent."""
        return round(100 * self.cells / (GRID * GRID))

    @property
    def centroid(self) -> tuple[float, float]:
        """(row, column) of the ROI's centre of mass, in cells."""
        rows, cols = np.nonzero(self.grid)
        return float(rows.mean()), float(cols.mean())

    @property
    def position(self) -> tuple[int, int]:
        """(vertical, horizontal) position bins of the centroid, each 0-4 (:func:`axis_bin`)."""
        r, c = self.centroid
        return axis_bin(r), axis_bin(c)

    @property
    def key(self) -> str:
        """A compact identifier (the sentence engine's ``state``)."""
        bits = "".join(map(str, self.roi))
        return f"roi={int(bits, 2):025x};{self.colour};{self.count};{self.confidence}"

    def to_dict(self) -> dict:
        return {"roi": ["".join(str(v) for v in row) for row in self.grid.tolist()],
                "colour": self.colour, "count": self.count, "confidence": self.confidence,
                "size": self.size, "cells": self.cells}

    @classmethod
    def from_dict(cls, d: object) -> ExploreLabel:
        """The inverse of :meth:`to_dict` (DistillError naming what is wrong)."""
        if not isinstance(d, dict):
            raise DistillError("an exploration label is a JSON object")
        try:
            rows = d["roi"]
            if (not isinstance(rows, list) or len(rows) != GRID
                    or any(not isinstance(r, str) or len(r) != GRID or set(r) - {"0", "1"}
                           for r in rows)):
                raise DistillError(f"'roi' is {GRID} strings of {GRID} characters 0/1")
            grid = [[int(ch) for ch in r] for r in rows]
            lab = cls.make(grid, str(d["colour"]), int(d["count"]), str(d["confidence"]))
        except KeyError as err:
            raise DistillError(f"an exploration label lacks {err}",
                               hint="keys: roi, colour, count, confidence") from None
        except (TypeError, ValueError) as err:
            raise DistillError(f"not an exploration label: {err}") from None
        if "size" in d and d["size"] != lab.size:
            raise DistillError(f"size label {d['size']!r} does not match an ROI of "
                               f"{lab.cells} cells (expected {lab.size!r})")
        return lab


def sample_patch(rng: random.Random, cells: int) -> np.ndarray:
    """A compact patch of ``cells`` cells: grown from a uniform start cell, each frontier cell
    weighted by (its neighbours in the patch)^2."""
    if not MIN_CELLS <= cells <= MAX_CELLS:
        raise DistillError(f"a region of interest has {MIN_CELLS}-{MAX_CELLS} cells, got {cells}")
    grid = np.zeros((GRID, GRID), dtype=np.uint8)
    r, c = rng.randrange(GRID), rng.randrange(GRID)
    grid[r, c] = 1
    for _ in range(cells - 1):
        frontier, weights = [], []
        for rr in range(GRID):
            for cc in range(GRID):
                if grid[rr, cc]:
                    continue
                k = sum(grid[y, x] for y, x in ((rr - 1, cc), (rr + 1, cc), (rr, cc - 1),
                                                (rr, cc + 1)) if 0 <= y < GRID and 0 <= x < GRID)
                if k:
                    frontier.append((rr, cc))
                    weights.append(k * k)
        rr, cc = rng.choices(frontier, weights)[0]
        grid[rr, cc] = 1
    return grid


def sample_label(rng: random.Random) -> ExploreLabel:
    """One label, every field uniform (cells uniform in 2-20)."""
    cells = rng.randint(MIN_CELLS, MAX_CELLS)
    grid = sample_patch(rng, cells)
    return ExploreLabel.make(grid, rng.choice(COLOURS), rng.choice(COUNTS),
                             rng.choice(CONFIDENCES))


def sample_labels(n: int, seed: int = 0) -> list[ExploreLabel]:
    """``n`` labels, deterministic in ``seed``."""
    if n < 0:
        raise DistillError("the number of labels cannot be negative")
    rng = random.Random(f"explore-labels/{seed}")
    return [sample_label(rng) for _ in range(n)]
