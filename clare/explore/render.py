"""The label's grid as a PNG image (thesis 3.2, step 1: the map with the ROI highlighted).

Pillow (a dependency of matplotlib) draws it: white cells, the ROI in the target's colour,
grid lines, a compass rose letter on each side so a vision model can tell north from south.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from clare.explore.labels import GRID, ExploreLabel

#: RGB of each target colour in the image.
RGB: dict[str, tuple[int, int, int]] = {"red": (214, 39, 40), "blue": (31, 119, 180),
                                        "green": (44, 160, 44), "yellow": (230, 190, 20),
                                        "purple": (148, 103, 189)}


def grid_image(grid: np.ndarray, colour: str = "red", cell: int = 32,
               probabilities: bool = False):
    """A PIL image of a ``GRID x GRID`` grid; with ``probabilities`` the cells are shaded by
    their value in [0, 1] (a decoder's prediction) instead of set or not."""
    from PIL import Image, ImageDraw

    g = np.asarray(grid, dtype=np.float64)
    margin = cell // 2 + 4
    size = GRID * cell + 2 * margin
    img = Image.new("RGB", (size, size), (255, 255, 255))
    draw = ImageDraw.Draw(img)
    rgb = np.array(RGB.get(colour, RGB["red"]), dtype=np.float64)
    for r in range(GRID):
        for c in range(GRID):
            v = float(np.clip(g[r, c], 0.0, 1.0)) if probabilities else float(g[r, c] > 0)
            fill = tuple(int(x) for x in 255 - v * (255 - rgb))
            x0, y0 = margin + c * cell, margin + r * cell
            draw.rectangle([x0, y0, x0 + cell, y0 + cell], fill=fill, outline=(160, 160, 160))
    mid = size // 2
    for text, xy in (("N", (mid - 4, 2)), ("S", (mid - 4, size - margin + 4)),
                     ("W", (2, mid - 6)), ("E", (size - margin + 6, mid - 6))):
        draw.text(xy, text, fill=(0, 0, 0))
    return img


def render_label(label: ExploreLabel, path: str | Path, cell: int = 32) -> Path:
    """Write the label's ROI as a PNG; the path."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    grid_image(label.grid, label.colour, cell).save(p, format="PNG")
    return p


def read_grid(path: str | Path, cell: int = 32) -> np.ndarray:
    """The binary grid back from a PNG written by :func:`render_label` (round-trip check)."""
    from PIL import Image

    img = np.asarray(Image.open(path).convert("RGB"), dtype=np.int64)
    margin = cell // 2 + 4
    out = np.zeros((GRID, GRID), dtype=np.uint8)
    for r in range(GRID):
        for c in range(GRID):
            px = img[margin + r * cell + cell // 2, margin + c * cell + cell // 2]
            out[r, c] = int(px.min() < 200)
    return out
