"""Still + animation of one run in one call (what ``nerd_herd view`` and the README figures use)."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from nerd_herd_ros.viz.rtv import ArenaGeometry, RunData, ffmpeg_available, render_animation, render_still


@contextlib.contextmanager
def replacing(path: str | Path) -> Iterator[Path]:
    """A new temporary file beside ``path`` to write instead, renamed to ``path`` when the block ends normally.

    When it does not (Ctrl-C half-way through an animation, a full disk), the temporary file is removed and
    an earlier ``path`` is left as it was: matplotlib's movie writers save what they have on the way out,
    so writing ``path`` itself left a cut-short or empty file in place of a good one.  The temporary name
    keeps the suffix (matplotlib and Pillow choose the format by it); the file gets the usual
    ``0o666 & ~umask`` permissions.  An ``OSError`` names ``path``, not the temporary file.  A ``path``
    that is a symbolic link has its target replaced (as a saved learner table does), not the link.
    """
    named = Path(path)
    path = Path(os.path.realpath(named))
    try:
        fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=path.suffix)
    except OSError as exc:
        raise _naming(exc, named) from None
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        try:
            os.chmod(tmp, 0o666 & ~_umask())
            os.replace(tmp, path)
        except OSError as exc:
            raise _naming(exc, named) from None
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def _naming(exc: OSError, path: Path) -> OSError:
    return type(exc)(exc.errno, exc.strerror, str(path)) if exc.errno is not None else exc


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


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
    Animations default to two thirds of the still's resolution.  Each file is written beside its
    final name and renamed into place when complete (:func:`replacing`).
    """
    prefix = Path(prefix)
    prefix.parent.mkdir(parents=True, exist_ok=True)
    png = Path(f"{prefix}.png")
    with replacing(png) as tmp:
        fig = render_still(arena, run, tmp, dpi=dpi, **kw)
        size = fig.pixel_size
        fig.close()
    out = Rendered(png=png, png_size=size)
    adpi = anim_dpi if anim_dpi is not None else max(40.0, dpi * 2 / 3)
    if gif:
        with replacing(f"{prefix}.gif") as tmp:
            frames = render_animation(arena, run, tmp, fps=fps, max_frames=max_frames, dpi=adpi, **kw)
        out.gif, out.gif_frames = Path(f"{prefix}.gif"), frames
    if mp4:
        if ffmpeg_available():
            with replacing(f"{prefix}.mp4") as tmp:
                frames = render_animation(arena, run, tmp, fps=fps, max_frames=max_frames, dpi=adpi, **kw)
            out.mp4, out.mp4_frames = Path(f"{prefix}.mp4"), frames
        else:
            out.skipped.append("mp4: ffmpeg is not installed")
    return out


__all__ = ["Rendered", "render_run", "replacing"]
