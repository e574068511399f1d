"""Exploration labels: sampler properties, dict and PNG round trips, validation errors."""

from __future__ import annotations

import random

import numpy as np
import pytest

from clare.errors import DistillError
from clare.explore.labels import (
    GRID,
    ExploreLabel,
    axis_bin,
    is_compact,
    sample_label,
    sample_labels,
    size_label,
)
from clare.explore.render import read_grid, render_label


def test_sampled_labels_are_compact_patches_of_2_to_20_cells():
    labs = sample_labels(300, seed=3)
    assert {lab.cells for lab in labs} == set(range(2, 21))
    assert all(is_compact(lab.grid) for lab in labs)
    assert {lab.colour for lab in labs} == {"red", "blue", "green", "yellow", "purple"}
    assert {lab.count for lab in labs} == {1, 2, 3, 4, 5}
    assert {lab.confidence for lab in labs} == {"low", "moderate", "high"}


def test_sampler_is_deterministic_per_seed():
    assert sample_labels(20, seed=1) == sample_labels(20, seed=1)
    assert sample_labels(20, seed=1) != sample_labels(20, seed=2)


def test_label_dict_round_trip():
    for lab in sample_labels(50, seed=0):
        assert ExploreLabel.from_dict(lab.to_dict()) == lab


def test_label_png_round_trip(tmp_path):
    for i, lab in enumerate(sample_labels(8, seed=5)):
        path = render_label(lab, tmp_path / f"{i}.png")
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert np.array_equal(read_grid(path), lab.grid)


def test_size_labels_cover_2_to_20_in_order():
    words = [size_label(m) for m in range(2, 21)]
    assert words[0] == "tiny" and words[-1] == "huge"
    assert list(dict.fromkeys(words)) == ["tiny", "small", "medium", "large", "huge"]
    with pytest.raises(DistillError):
        size_label(21)


def test_centroid_and_position_of_a_hand_made_patch():
    g = np.zeros((GRID, GRID), dtype=int)
    g[0, 8] = g[0, 9] = g[1, 9] = 1  # north-east corner
    lab = ExploreLabel.make(g, "red", 2, "high")
    assert lab.centroid == pytest.approx((1 / 3, 26 / 3))
    assert lab.position == (0, 4)
    assert lab.size == "tiny" and lab.percent == 3
    assert [axis_bin(x) for x in (0, 1.49, 1.5, 4.5, 7.49, 9)] == [0, 0, 1, 2, 3, 4]


@pytest.mark.parametrize("mutate, message", [
    (lambda d: d.update(colour="pink"), "unknown colour"),
    (lambda d: d.update(count=6), "count is 1-5"),
    (lambda d: d.update(confidence="total"), "unknown confidence"),
    (lambda d: d.update(size="huge"), "does not match"),
    (lambda d: d.update(roi=["1" * GRID] * GRID), "2-20 cells"),
    (lambda d: d.update(roi=["1000000001"] + ["0" * GRID] * 9), "4-connected"),
    (lambda d: d.update(roi=["10"]), "strings of"),
    (lambda d: d.pop("colour"), "lacks"),
])
def test_bad_label_dicts_are_rejected_with_a_reason(mutate, message):
    d = sample_label(random.Random(0)).to_dict()
    mutate(d)
    with pytest.raises(DistillError, match=message):
        ExploreLabel.from_dict(d)
