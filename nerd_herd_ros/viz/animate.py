"""Still + animation of one run in one call (what ``nerd_herd view`` and the README figures use)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from nerd_herd_ros.viz.rtv import ArenaGeometry, RunData, ffmpeg_available, render_animation, render_still


@dataclass
class Rendered:
    """The files :func:`render_run` wrote."""

    png: Path
    png_size: tuple[int, int]
    gif: Path | None = None
    gif_frames: int = 0
    mp4: Path | None = None
    mp4_frames: int = 0
    skipped: list[str] = field(default_factory=list)


def render_run(arena: ArenaGeometry, run: RunData, prefix: str | Path, *, gif: bool = False, mp4: bool = False,
               fps: float = 10.0, max_frames: int | None = 120, dpi: float = 120.0, anim_dpi: float | None = None,
               **kw: object) -> Rendered:
    """Write ``prefix.png`` (last frame, complete trails) and optionally ``prefix.gif`` / ``prefix.mp4``.

    The MP4 is skipped (noted in ``skipped``) when ffmpeg is missing.  ``kw`` goes
    to :class:`~nerd_herd_ros.viz.rtv.RTVFigure` (``width_in``, ``trail_color``, ``title``, ``trails``).
    Animations default to two thirds of the still's resolution.
    """
    prefix = Path(prefix)
    prefix.parent.mkdir(parents=True, exist_ok=True)
    png = Path(f"{prefix}.png")
    fig = render_still(arena, run, png, dpi=dpi, **kw)
    out = Rendered(png=png, png_size=fig.pixel_size)
    fig.close()
    adpi = anim_dpi if anim_dpi is not None else max(40.0, dpi * 2 / 3)
    if gif:
        out.gif = Path(f"{prefix}.gif")
        out.gif_frames = render_animation(arena, run, out.gif, fps=fps, max_frames=max_frames, dpi=adpi, **kw)
    if mp4:
        if ffmpeg_available():
            out.mp4 = Path(f"{prefix}.mp4")
            out.mp4_frames = render_animation(arena, run, out.mp4, fps=fps, max_frames=max_frames, dpi=adpi, **kw)
        else:
            out.skipped.append("mp4: ffmpeg is not installed")
    return out


__all__ = ["Rendered", "render_run"]
