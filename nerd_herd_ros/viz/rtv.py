"""The Real Time Viewer's plot (thesis section 4.2.5, Figure 4-4), drawn from arrays.

The thesis's RTV plots show the robots as black rectangles at the correct
robot/arena scale, aligned with their heading, with their ID numbers at the
back and white arrows pointing to the front; each robot's time trail; the
pucks; the home region; along the bottom the roster of which of the twenty
robots are being run; and in a corner the elapsed time in seconds.  Some plots
mark a robot state with a bounding box.

Everything here works on plain arrays (:class:`ArenaGeometry`, :class:`RunData`)
so the same renderer serves headless simulator runs and recorded bags
(:mod:`nerd_herd_ros.viz.bagread`).  Only matplotlib's Agg canvas is used: import
this module before pyplot is configured, or call ``matplotlib.use("Agg")``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

#: Grey of the time trails, the home shading and the pucks.
TRAIL_GREY = "0.55"
HOME_FACE = "0.86"
PUCK_FACE = "0.45"
#: Smallest on-screen puck diameter, pixels (a 1.5 inch puck in a 5 m arena is about 5 px).
MIN_PUCK_PX = 3.0


def _boxes(values: object) -> np.ndarray:
    a = np.asarray(values if values is not None else [], dtype=float).reshape(-1, 4)
    return a


@dataclass(frozen=True)
class ArenaGeometry:
    """The static world: walled rectangle ``[x0, x0 + width] x [y0, y0 + height]`` and its regions.

    Rectangles are ``(x0, y0, x1, y1)`` rows in metres.
    """

    width: float
    height: float
    home: tuple[float, float, float, float] | None = None
    obstacles: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    edges: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    origin: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        if not (self.width > 0 and self.height > 0):
            raise ValueError(f"arena must have positive width and height, got {self.width} x {self.height}")
        object.__setattr__(self, "obstacles", _boxes(self.obstacles))
        object.__setattr__(self, "edges", _boxes(self.edges))
        if self.home is not None:
            object.__setattr__(self, "home", tuple(float(v) for v in self.home))

    @classmethod
    def from_config(cls, cfg: object) -> ArenaGeometry:
        """From a :class:`~nerd_herd_ros.sim.config.SimConfig` (or anything with ``.arena`` alike)."""
        a = cfg.arena  # type: ignore[attr-defined]
        return cls(width=float(a.width), height=float(a.height), home=tuple(a.home[:4]) if a.home else None,
                   obstacles=_boxes(a.obstacles), edges=_boxes(a.edge))

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        x0, y0 = self.origin
        return (x0, y0, x0 + self.width, y0 + self.height)


@dataclass
class RunData:
    """A run as time series: ``T`` frames of ``n`` robots and ``p`` pucks.

    ``poses`` ``(T, n, 3)`` x, y, heading (NaN where a robot is unknown);
    ``pucks`` ``(T, p, 2)``; ``puck_carried`` ``(T, p)`` bool or None;
    ``times`` ``(T,)`` elapsed seconds; ``robot_ids`` one label per robot.
    The robot rectangle is ``robot_length`` x ``robot_width`` with its centre
    ``center_offset`` metres ahead of the pose point (the simulator's pose is the
    chassis centre, the fork sticks out in front: offset ``fork_length / 2``).
    ``state`` ``(T, n)`` bool draws a bounding box around the robots where true
    (``state_label`` names it in the legend); ``info`` is an optional text per
    frame shown next to the time.
    """

    times: np.ndarray
    poses: np.ndarray
    pucks: np.ndarray | None = None
    puck_carried: np.ndarray | None = None
    robot_ids: Sequence[int | str] | None = None
    robot_length: float = 0.30
    robot_width: float = 0.20
    center_offset: float = 0.0
    puck_radius: float = 0.019
    state: np.ndarray | None = None
    state_label: str = "state"
    info: Sequence[str] | None = None
    roster_size: int = 20

    def __post_init__(self) -> None:
        self.times = np.asarray(self.times, dtype=float).reshape(-1)
        self.poses = np.asarray(self.poses, dtype=float)
        T = self.times.shape[0]
        if self.poses.ndim != 3 or self.poses.shape[2] != 3 or self.poses.shape[0] != T:
            raise ValueError(f"poses must be (T, n, 3) with T = len(times) = {T}, got {self.poses.shape}")
        if T == 0:
            raise ValueError("a run needs at least one frame")
        n = self.poses.shape[1]
        if self.pucks is None:
            self.pucks = np.zeros((T, 0, 2))
        self.pucks = np.asarray(self.pucks, dtype=float)
        if self.pucks.ndim != 3 or self.pucks.shape[0] != T or self.pucks.shape[2] != 2:
            raise ValueError(f"pucks must be (T, p, 2), got {self.pucks.shape}")
        if self.puck_carried is not None:
            self.puck_carried = np.asarray(self.puck_carried, dtype=bool)
            if self.puck_carried.shape != self.pucks.shape[:2]:
                raise ValueError(f"puck_carried must be {self.pucks.shape[:2]}, got {self.puck_carried.shape}")
        if self.state is not None:
            self.state = np.asarray(self.state, dtype=bool)
            if self.state.shape != (T, n):
                raise ValueError(f"state must be (T, n) = {(T, n)}, got {self.state.shape}")
        if self.robot_ids is None:
            self.robot_ids = list(range(n))
        self.robot_ids = list(self.robot_ids)
        if len(self.robot_ids) != n:
            raise ValueError(f"need {n} robot ids, got {len(self.robot_ids)}")
        if self.info is not None and len(self.info) != T:
            raise ValueError(f"info needs one string per frame ({T}), got {len(self.info)}")
        if not (self.robot_length > 0 and self.robot_width > 0):
            raise ValueError("robot_length and robot_width must be positive")

    @property
    def n_frames(self) -> int:
        return int(self.times.shape[0])

    @property
    def n_robots(self) -> int:
        return int(self.poses.shape[1])

    def window(self, start: float | None = None, end: float | None = None) -> RunData:
        """The frames with ``start <= time <= end`` (trails then begin at ``start``)."""
        keep = np.ones(self.n_frames, dtype=bool)
        if start is not None:
            keep &= self.times >= start
        if end is not None:
            keep &= self.times <= end
        if not keep.any():
            raise ValueError(f"no frames between {start} and {end} s (run covers "
                             f"{self.times[0]:.1f} to {self.times[-1]:.1f} s)")
        idx = np.flatnonzero(keep)
        return replace(
            self, times=self.times[idx], poses=self.poses[idx], pucks=self.pucks[idx],
            puck_carried=None if self.puck_carried is None else self.puck_carried[idx],
            state=None if self.state is None else self.state[idx],
            info=None if self.info is None else [self.info[i] for i in idx],
        )

    @classmethod
    def from_ground_truth(cls, frames: Sequence[object], cfg: object, *, state: str | None = "carrying",
                          **kw: object) -> RunData:
        """From a list of :class:`~nerd_herd_ros.sim.simulator.GroundTruth` snapshots and their SimConfig.

        ``state="carrying"`` boxes the robots that carry a puck.
        """
        if not frames:
            raise ValueError("no ground-truth frames")
        r = cfg.robots  # type: ignore[attr-defined]
        poses = np.stack([np.asarray(g.poses, dtype=float) for g in frames])  # type: ignore[attr-defined]
        pucks = np.stack([np.asarray(g.puck_xy, dtype=float).reshape(-1, 2) for g in frames])  # type: ignore[attr-defined]
        carrier = np.stack([np.asarray(g.puck_carrier) for g in frames])  # type: ignore[attr-defined]
        st = carrying_state(carrier, poses.shape[1]) if state == "carrying" else None
        args: dict[str, object] = dict(
            times=np.array([g.t for g in frames], dtype=float),  # type: ignore[attr-defined]
            poses=poses, pucks=pucks, puck_carried=carrier >= 0,
            robot_length=float(r.length), robot_width=float(r.width), center_offset=float(r.fork_length) / 2,
            puck_radius=float(cfg.pucks.radius), state=st,  # type: ignore[attr-defined]
            state_label="carrying a puck" if st is not None else "state",
        )
        args.update(kw)
        return cls(**args)  # type: ignore[arg-type]


def carrying_state(carrier: np.ndarray, n: int) -> np.ndarray:
    """``(T, n)`` bool from per-puck carrier ids ``(T, p)`` (-1 = loose)."""
    carrier = np.asarray(carrier, dtype=np.int64)
    out = np.zeros((carrier.shape[0], n), dtype=bool)
    t, j = np.nonzero((carrier >= 0) & (carrier < n))
    out[t, carrier[t, j]] = True
    return out


def frame_indices(n_frames: int, max_frames: int | None) -> np.ndarray:
    """At most ``max_frames`` frame indices evenly spread over the run, first and last included."""
    if max_frames is None or max_frames >= n_frames:
        return np.arange(n_frames)
    if max_frames < 1:
        raise ValueError("max_frames must be at least 1")
    if max_frames == 1:
        return np.array([n_frames - 1])
    return np.unique(np.round(np.linspace(0, n_frames - 1, max_frames)).astype(int))


# Robot outline, arrow and label in body units (x along the length, y along the width, centred).
_RECT = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]])
_ARROW = np.array([[-0.02, -0.09], [0.2, -0.09], [0.2, -0.3], [0.46, 0.0], [0.2, 0.3], [0.2, 0.09], [-0.02, 0.09]])
_LABEL_X = -0.27
_BOX_MARGIN = 0.06  # metres around the rectangle for the state box


def _robot_polys(pose: np.ndarray, length: float, width: float, offset: float, unit: np.ndarray) -> np.ndarray:
    """World polygons ``(n, k, 2)`` of a body-unit shape for poses ``(n, 3)``."""
    x, y, th = pose[:, 0], pose[:, 1], pose[:, 2]
    c, s = np.cos(th), np.sin(th)
    bx = unit[None, :, 0] * length + offset
    by = unit[None, :, 1] * width
    wx = x[:, None] + c[:, None] * bx - s[:, None] * by
    wy = y[:, None] + s[:, None] * bx + c[:, None] * by
    return np.stack([wx, wy], axis=-1)


def _format_time(t: float) -> str:
    return f"{t:6.1f} s" if t < 1000 else f"{t:6.0f} s"


class RTVFigure:
    """One RTV plot; :meth:`draw` moves it to frame ``k`` (trails up to ``k``).

    ``trail_color`` is ``"grey"`` (as the thesis) or ``"robot"`` (one colour per
    robot); ``trail_seconds`` keeps only that much of each trail (default: all).

    Static parts (walls, home, obstacles, edges, roster) are drawn once; robots,
    trails, pucks and the clock are artists updated in place, so an animation
    costs one canvas draw per frame.
    """

    def __init__(self, arena: ArenaGeometry, run: RunData, *, width_in: float = 6.0, dpi: float = 120,
                 trail_color: str = "grey", title: str | None = None, trails: bool = True,
                 trail_seconds: float | None = None) -> None:
        from matplotlib.collections import EllipseCollection, PolyCollection
        from matplotlib.figure import Figure
        from matplotlib.patches import Rectangle

        self.arena, self.run, self.dpi = arena, run, float(dpi)
        self.trail_seconds = trail_seconds
        x0, y0, x1, y1 = arena.bounds
        pad = 0.02 * max(arena.width, arena.height)
        margin, top = 0.22, 0.36  # inches: sides, clock strip
        bottom = 0.62 if run.state is not None else 0.50  # roster strip (+ the state legend)
        ax_w = width_in - 2 * margin
        aspect = (arena.height + 2 * pad) / (arena.width + 2 * pad)
        ax_h = ax_w * aspect
        if ax_h > 1.6 * width_in:  # very tall arenas: keep the figure readable
            ax_h = 1.6 * width_in
            ax_w = ax_h / aspect
        fig_w = ax_w + 2 * margin
        fig_h = ax_h + top + bottom + margin * 0.5
        # Whole pixels, so the PNG size is exactly what pixel_size says.
        fig_w = round(fig_w * self.dpi) / self.dpi
        fig_h = round(fig_h * self.dpi) / self.dpi
        self.fig = Figure(figsize=(fig_w, fig_h), dpi=self.dpi, facecolor="white")
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        FigureCanvasAgg(self.fig)
        left = (fig_w - ax_w) / 2
        self.ax = self.fig.add_axes((left / fig_w, (bottom + margin * 0.25) / fig_h, ax_w / fig_w, ax_h / fig_h))
        ax = self.ax
        ax.set_xlim(x0 - pad, x1 + pad)
        ax.set_ylim(y0 - pad, y1 + pad)
        ax.set_aspect("equal", adjustable="box")
        ax.set_axis_off()
        self.px_per_m = ax_w * self.dpi / (arena.width + 2 * pad)

        # Static world.
        ax.add_patch(Rectangle((x0, y0), arena.width, arena.height, fill=False, lw=2.0, ec="black", zorder=5))
        if arena.home is not None:
            hx0, hy0, hx1, hy1 = arena.home
            ax.add_patch(Rectangle((hx0, hy0), hx1 - hx0, hy1 - hy0, fc=HOME_FACE, ec="0.5", lw=0.8, zorder=1))
            ax.text(hx0 + 0.03 * (hx1 - hx0), hy1 - 0.03 * (hy1 - hy0), "home", ha="left", va="top",
                    fontsize=7, color="0.35", zorder=1.5)
        for bx0, by0, bx1, by1 in arena.obstacles:
            ax.add_patch(Rectangle((bx0, by0), bx1 - bx0, by1 - by0, fc="0.3", ec="black", lw=0.8, hatch="xx",
                                   zorder=2))
        for bx0, by0, bx1, by1 in arena.edges:
            ax.add_patch(Rectangle((bx0, by0), bx1 - bx0, by1 - by0, fc="white", ec="0.4", lw=0.8, hatch="////",
                                   zorder=1))
            ax.text((bx0 + bx1) / 2, (by0 + by1) / 2, "edge", ha="center", va="center", fontsize=6, color="0.3",
                    zorder=1.5, bbox=dict(fc="white", ec="none", pad=0.5))

        n = run.n_robots
        # Trails.
        self.trails = []
        if trails:
            import matplotlib

            cmap = matplotlib.colormaps["tab20"]
            for i in range(n):
                color = cmap(i % 20) if trail_color == "robot" else TRAIL_GREY
                (line,) = ax.plot([], [], lw=0.6, color=color, zorder=3, solid_capstyle="round")
                self.trails.append(line)
        # Pucks (true scale, at least MIN_PUCK_PX wide), above the robots so a carried puck shows in the fork.
        p = run.pucks.shape[1]
        d = max(2 * run.puck_radius, MIN_PUCK_PX / self.px_per_m)
        self.pucks = EllipseCollection(np.full(p, d), np.full(p, d), np.zeros(p), units="xy",
                                       offsets=np.zeros((p, 2)), offset_transform=ax.transData,
                                       facecolors=PUCK_FACE, edgecolors="black", linewidths=0.3, zorder=7)
        ax.add_collection(self.pucks)
        # Robots: black rectangles, white arrows, white IDs at the back.
        self.bodies = PolyCollection([], facecolors="black", edgecolors="black", linewidths=0.4, zorder=6)
        self.arrows = PolyCollection([], facecolors="white", edgecolors="none", zorder=6.5)
        self.boxes = PolyCollection([], facecolors="none", edgecolors="black", linewidths=0.8,
                                    linestyles="--", zorder=6.2)
        for coll in (self.bodies, self.arrows, self.boxes):
            ax.add_collection(coll)
        size_px = min(run.robot_width, 0.45 * run.robot_length) * self.px_per_m
        fs = 0.8 * size_px * 72.0 / self.dpi
        self.labels_inside = fs >= 4.0
        fs = min(max(fs, 4.0), 9.0)
        self.labels = [ax.text(0, 0, str(rid), ha="center", va="center", fontsize=fs, fontweight="bold",
                               color="white" if self.labels_inside else "black", zorder=8, visible=False)
                       for rid in run.robot_ids]

        # Clock (top right corner), title and per-frame info (top left).
        fy = 1 - (top * 0.5) / fig_h
        self.clock = self.fig.text(1 - margin / fig_w, fy, "", ha="right", va="center", fontsize=11,
                                   family="monospace", bbox=dict(fc="white", ec="black", lw=0.8, pad=2.5))
        self.title = self.fig.text(margin / fig_w, fy, title or "", ha="left", va="center", fontsize=8)
        self.info = self.fig.text(0.5, fy, "", ha="center", va="center", fontsize=8, color="0.25")
        # Roster along the bottom.
        self.roster_ax = self.fig.add_axes((left / fig_w, (margin * 0.15) / fig_h, ax_w / fig_w,
                                            (bottom - margin * 0.25) / fig_h))
        self.roster_texts = self._draw_roster(run)
        if run.state is not None:
            self.roster_ax.text(1.0, 0.0, f"dashed box: {run.state_label}", transform=self.roster_ax.transAxes,
                                ha="right", va="bottom", fontsize=6.5, color="0.3")

    def _draw_roster(self, run: RunData) -> list:
        from matplotlib.patches import Rectangle

        ax = self.roster_ax
        ax.set_axis_off()
        ids = run.robot_ids
        active = [i for i in range(run.n_robots) if np.isfinite(run.poses[:, i, 0]).any()]
        int_ids = all(isinstance(r, (int, np.integer)) or (isinstance(r, str) and r.isdigit()) for r in ids)
        if int_ids and all(0 <= int(r) < run.roster_size for r in ids):
            slots = [str(k) for k in range(run.roster_size)]
            on = {str(int(ids[i])) for i in active}
        else:
            slots = [str(r) for r in ids]
            on = {str(ids[i]) for i in active}
        m = len(slots)
        texts = []
        ax.set_xlim(0, m)
        ax.set_ylim(-0.35 if run.state is not None else 0.0, 1)
        fs = max(4.0, min(8.0, 0.55 * (ax.get_position().width * self.fig.get_figwidth() * 72) / max(m, 1)))
        if m > 80:
            texts.append(ax.text(0.5 * m, 0.5, f"robots in the run: {len(on)} of {m}", ha="center", va="center",
                                 fontsize=8))
            return texts
        for k, label in enumerate(slots):
            running = label in on
            ax.add_patch(Rectangle((k + 0.06, 0.12), 0.88, 0.76, fc="black" if running else "white",
                                   ec="black" if running else "0.7", lw=0.6))
            texts.append(ax.text(k + 0.5, 0.5, label, ha="center", va="center", fontsize=fs,
                                 color="white" if running else "0.6", fontweight="bold" if running else "normal"))
        return texts

    @property
    def pixel_size(self) -> tuple[int, int]:
        """``(width, height)`` of the saved image in pixels."""
        w, h = self.fig.get_size_inches() * self.dpi
        return int(round(w)), int(round(h))

    def draw(self, k: int) -> None:
        """Show frame ``k``: robots and pucks as at ``k``, trails from the first frame to ``k``."""
        run = self.run
        k = int(k) % run.n_frames
        pose = run.poses[k]
        ok = np.isfinite(pose).all(axis=1)
        L, W, off = run.robot_length, run.robot_width, run.center_offset
        self.bodies.set_verts(list(_robot_polys(pose[ok], L, W, off, _RECT)))
        self.arrows.set_verts(list(_robot_polys(pose[ok], L, W, off, _ARROW)))
        if run.state is not None:
            sel = ok & run.state[k]
            box = _robot_polys(pose[sel], L + 2 * _BOX_MARGIN, W + 2 * _BOX_MARGIN, off, _RECT)
            self.boxes.set_verts(list(box))
        lab = _robot_polys(np.where(ok[:, None], pose, 0.0), L, W, off, np.array([[_LABEL_X, 0.0]]))[:, 0]
        if not self.labels_inside:  # too small to write inside: beside the back, in black
            back = np.stack([np.cos(pose[:, 2]), np.sin(pose[:, 2])], axis=1)
            lab = lab - np.nan_to_num(back) * (0.6 * L)
        for i, text in enumerate(self.labels):
            text.set_visible(bool(ok[i]))
            if ok[i]:
                text.set_position((float(lab[i, 0]), float(lab[i, 1])))
        k0 = 0
        if self.trail_seconds is not None:  # only the last trail_seconds of each path
            k0 = int(np.searchsorted(run.times, run.times[k] - self.trail_seconds, side="left"))
        for i, line in enumerate(self.trails):
            line.set_data(run.poses[k0 : k + 1, i, 0], run.poses[k0 : k + 1, i, 1])
        xy = run.pucks[k]
        self.pucks.set_offsets(np.where(np.isfinite(xy), xy, -1e9))
        self.clock.set_text(_format_time(float(run.times[k])))
        if run.info is not None:
            self.info.set_text(run.info[k])
        self.frame = k

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        self.fig.savefig(path, dpi=self.dpi, facecolor="white")
        return path

    def close(self) -> None:
        self.fig.clear()


def render_still(arena: ArenaGeometry, run: RunData, path: str | Path, *, frame: int = -1,
                 **kw: object) -> RTVFigure:
    """Write one PNG of frame ``frame`` (default: the last, with the complete trails). Returns the figure."""
    rtv = RTVFigure(arena, run, **kw)  # type: ignore[arg-type]
    rtv.draw(frame)
    rtv.save(path)
    return rtv


def ffmpeg_available() -> bool:
    from matplotlib.animation import FFMpegWriter

    return bool(FFMpegWriter.isAvailable())


def render_animation(arena: ArenaGeometry, run: RunData, path: str | Path, *, fps: float = 10.0,
                     max_frames: int | None = 120, dpi: float = 80, **kw: object) -> int:
    """Write an animated GIF (pillow) or, for a ``.mp4`` path, an MP4 (needs ffmpeg) of the run.

    At most ``max_frames`` frames evenly spread over the run, shown at ``fps``
    frames per second; the last frame is the still's.  Returns the frame count.
    """
    from matplotlib.animation import FFMpegWriter, PillowWriter

    path = Path(path)
    if fps <= 0:
        raise ValueError("fps must be positive")
    if path.suffix.lower() == ".mp4":
        if not ffmpeg_available():
            raise RuntimeError("MP4 needs ffmpeg, which is not installed (write a .gif instead)")
        writer = FFMpegWriter(fps=fps, codec="libx264", extra_args=["-pix_fmt", "yuv420p"])
    else:
        writer = PillowWriter(fps=fps)
    rtv = RTVFigure(arena, run, dpi=dpi, **kw)  # type: ignore[arg-type]
    idx = frame_indices(run.n_frames, max_frames)
    if path.suffix.lower() == ".mp4":  # libx264 wants even sizes
        w, h = rtv.pixel_size
        rtv.fig.set_size_inches((w + w % 2) / dpi, (h + h % 2) / dpi)
    with writer.saving(rtv.fig, str(path), dpi=dpi):
        for k in idx:
            rtv.draw(int(k))
            writer.grab_frame(facecolor="white")
    rtv.close()
    return int(len(idx))


def robot_rectangles(run: RunData, k: int) -> np.ndarray:
    """World corners ``(n, 4, 2)`` of the robots' rectangles at frame ``k`` (NaN for unknown robots)."""
    return _robot_polys(run.poses[k], run.robot_length, run.robot_width, run.center_offset, _RECT)


__all__ = [
    "ArenaGeometry", "RunData", "RTVFigure", "carrying_state", "frame_indices", "render_still",
    "render_animation", "ffmpeg_available", "robot_rectangles"
]
