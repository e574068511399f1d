"""The ROI as a spatial prior for spawning the instructed targets (thesis 3.3).

A target of the instructed class spawns in a cell drawn from
``p(cell) = (1 - w) * ROI(cell) / m + w / G^2``: uniformly on the ROI's ``m`` cells, mixed with
the uniform map by a weight ``w`` that grows as confidence falls (:data:`BROADEN`: high 0,
moderate 0.2, low 0.5), so low-confidence sentences put targets outside the ROI more often.
Targets of other classes spawn uniformly. :func:`spawn_cells` samples; :func:`cell_to_xy` maps
a cell to a point of a square arena of side ``side`` centred on the origin (row 0 the north,
``+y``).
"""

from __future__ import annotations

import numpy as np

from clare.errors import SimulationError

#: Confidence -> weight of the uniform map in the spawn distribution.
BROADEN: dict[str, float] = {"high": 0.0, "moderate": 0.2, "low": 0.5}


def spawn_distribution(roi: np.ndarray, confidence: str,
                       broaden: dict[str, float] | None = None) -> np.ndarray:
    """``p`` over the cells (same shape as ``roi``, sums to 1)."""
    table = BROADEN if broaden is None else broaden
    if confidence not in table:
        raise SimulationError(f"unknown confidence {confidence!r}")
    w = float(table[confidence])
    mask = np.asarray(roi, dtype=np.float64) > 0
    m = mask.sum()
    if m == 0:
        return np.full(mask.shape, 1.0 / mask.size)
    return (1.0 - w) * mask / m + w / mask.size


def spawn_cells(roi: np.ndarray, confidence: str, n: int, rng: np.random.Generator,
                broaden: dict[str, float] | None = None) -> np.ndarray:
    """``n`` cell indices (row-major) drawn from :func:`spawn_distribution`."""
    p = spawn_distribution(roi, confidence, broaden).reshape(-1)
    return rng.choice(p.size, size=n, p=p)


def cell_to_xy(cells: np.ndarray, grid: int, side: float,
               rng: np.random.Generator) -> np.ndarray:
    """Uniform points inside the given cells of a ``grid x grid`` map on a square arena of side
    ``side`` centred on the origin; ``[n, 2]`` (x east, y north)."""
    cells = np.asarray(cells)
    r, c = np.divmod(cells, grid)
    size = side / grid
    u = rng.random((cells.size, 2))
    x = -side / 2 + (c + u[:, 0]) * size
    y = side / 2 - (r + u[:, 1]) * size
    return np.stack([x, y], axis=1)
