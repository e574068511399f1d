"""Headless rendering of one environment's episode to GIF or MP4, robots labelled by sub-task.

VMAS's own renderer draws through pyglet and needs a display (or a virtual one), which a
headless machine or CI does not have. clare instead records, per step, what the scenario says
is on the map (:class:`~clare.policy.scenarios.base.RenderItem`) and each robot's position and
current sub-task, and draws the frames with matplotlib's Agg backend; imageio writes the file
(GIF through Pillow; MP4 through the ``imageio-ffmpeg`` dependency, which ships ffmpeg).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from clare.errors import SimulationError, UsageError

ROBOT_RGB = (0.45, 0.7, 0.95)


def _draw(ax, frame, semidims, title: str, radius: float) -> None:
    from matplotlib.patches import Circle, Rectangle

    hx, hy = semidims
    ax.clear()
    ax.set_xlim(-hx, hx)
    ax.set_ylim(-hy, hy)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    for it in frame.items:
        if it.kind == "circle":
            ax.add_patch(Circle((it.x, it.y), it.size, color=it.color, fill=it.filled,
                                alpha=0.6 if it.filled else 1.0, lw=1.5))
        else:
            w, h = it.size
            ax.add_patch(Rectangle((it.x - w / 2, it.y - h / 2), w, h, color=it.color))
        if it.label:
            ax.text(it.x, it.y - 0.02, it.label, fontsize=6, ha="center", va="top")
    for i, j in getattr(frame, "links", ()):  # communication links (thesis figure 4.2)
        (xi, yi, _), (xj, yj, _) = frame.robots[i], frame.robots[j]
        ax.plot([xi, xj], [yi, yj], color=(0.2, 0.7, 0.3), lw=1.0, zorder=1)
    for i, (x, y, state) in enumerate(frame.robots):
        ax.add_patch(Circle((x, y), radius, color=ROBOT_RGB, ec="k", lw=0.8))
        ax.text(x, y + radius + 0.01, f"{i}:{state}", fontsize=6, ha="center", va="bottom")
    ax.set_title(f"{title}  t={frame.t}", fontsize=8)


def render_frames(frames, semidims: tuple[float, float], path: str | Path, title: str = "",
                  fps: int = 15, robot_radius: float = 0.05, every: int = 1) -> Path:
    """Write ``frames`` (from :func:`clare.policy.runner.simulate` with ``render=True``) to a
    ``.gif`` or ``.mp4`` file."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise UsageError(f"cannot render to {path.name!r}", hint="use a .gif or .mp4 file name")
    if not frames:
        raise SimulationError("nothing to render (no frames were recorded)")
    if suffix == ".mp4":
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError as err:
            raise SimulationError("writing MP4 needs the imageio-ffmpeg package",
                                  hint="pip install imageio-ffmpeg, or render to .gif") from err
    import imageio.v2 as imageio
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    hx, hy = semidims
    fig, ax = plt.subplots(figsize=(4.0 * hx / max(hx, hy) * 1.2, 4.0 * hy / max(hx, hy) * 1.2),
                           dpi=100)
    images = []
    try:
        for frame in frames[::max(1, every)]:
            _draw(ax, frame, semidims, title, robot_radius)
            fig.canvas.draw()
            buf = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
            images.append(buf)
    finally:
        plt.close(fig)
    path.parent.mkdir(parents=True, exist_ok=True)
    if suffix == ".gif":
        imageio.mimsave(path, images, duration=1000 / fps, loop=0)
    else:
        imageio.mimsave(path, images, fps=fps)
    return path
