"""Headless rendering to GIF, robots labelled with their sub-task."""

from __future__ import annotations

import imageio.v2 as imageio
import pytest
from handmade import hit_the_switch

from clare.errors import UsageError
from clare.policy.render import render_frames
from clare.policy.runner import SimConfig, simulate
from clare.policy.scenarios import scenario_class


def test_render_gif(tmp_path):
    res = simulate(hit_the_switch(), SimConfig("hit_the_switch", robots=2, episodes=1,
                                               horizon=3), render=True)
    assert len(res.frames) == 4  # the reset state and 3 steps
    assert {r[2] for r in res.frames[0].robots} == {"find_switch"}
    assert all(0 <= i < j < 2 for f in res.frames for i, j in f.links)
    out = render_frames(res.frames, scenario_class("hit_the_switch").SEMIDIMS,
                        tmp_path / "ep.gif")
    frames = imageio.mimread(out)
    assert len(frames) == 4 and frames[0].ndim == 3


def test_render_rejects_other_formats(tmp_path):
    with pytest.raises(UsageError):
        render_frames([object()], (1.0, 1.0), tmp_path / "ep.png")


def test_mp4_without_imageio_ffmpeg_is_a_clear_error(tmp_path, monkeypatch):
    import sys

    from clare.errors import SimulationError

    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # import fails
    res = simulate(hit_the_switch(), SimConfig("hit_the_switch", robots=1, episodes=1,
                                               horizon=1), render=True)
    with pytest.raises(SimulationError, match="imageio-ffmpeg"):
        render_frames(res.frames, (1.5, 1.0), tmp_path / "ep.mp4")


def test_render_mp4_with_the_bundled_ffmpeg(tmp_path):
    """imageio-ffmpeg is a dependency: MP4 needs nothing but pip (issue 15, item 7)."""
    res = simulate(hit_the_switch(), SimConfig("hit_the_switch", robots=2, episodes=1,
                                               horizon=3), render=True)
    out = render_frames(res.frames, scenario_class("hit_the_switch").SEMIDIMS,
                        tmp_path / "ep.mp4")
    reader = imageio.get_reader(out)
    assert sum(1 for _ in reader) == 4
