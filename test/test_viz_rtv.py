"""The RTV renderer (nerd_herd_ros.viz.rtv) on synthetic arrays: still PNG, GIF, artists, pixels."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.path import Path as MplPath  # noqa: E402
from PIL import Image  # noqa: E402

from nerd_herd_ros.viz.animate import render_run  # noqa: E402
from nerd_herd_ros.viz.rtv import (  # noqa: E402
    ArenaGeometry,
    RTVFigure,
    RunData,
    carrying_state,
    frame_indices,
    render_animation,
    render_still,
    robot_rectangles,
)

ARENA = ArenaGeometry(5.0, 4.0, home=(0.0, 0.0, 1.2, 1.2), obstacles=[[2.5, 3.0, 3.1, 3.3]], edges=[[4.4, 0, 5, 0.6]])


def synthetic_run(T: int = 40, ids: list | None = None) -> RunData:
    n, p = 4, 6
    t = np.arange(T) * 0.5
    poses = np.zeros((T, n, 3))
    for i in range(n):
        a = 0.05 * np.arange(T) + i * math.pi / 2
        poses[:, i, 0] = 2.5 + 1.2 * np.cos(a)
        poses[:, i, 1] = 2.0 + 1.2 * np.sin(a)
        poses[:, i, 2] = a + math.pi / 2
    pucks = np.tile(np.linspace([3.8, 3.2], [4.3, 3.6], p)[None], (T, 1, 1))
    carrier = np.full((T, p), -1)
    carrier[T // 2 :, 0] = 1
    return RunData(times=t, poses=poses, pucks=pucks, puck_carried=carrier >= 0, robot_ids=ids or [3, 7, 11, 19],
                   center_offset=0.04, state=carrying_state(carrier, n), state_label="carrying a puck",
                   info=[f"frame {k}" for k in range(T)])


def _pixels(rtv: RTVFigure, png: Path) -> tuple[np.ndarray, np.ndarray]:
    """Grey image (H, W) in 0..255 and pixel centres' display coordinates (H*W, 2)."""
    img = np.asarray(Image.open(png).convert("L"), dtype=float)
    h, w = img.shape
    yy, xx = np.mgrid[0:h, 0:w]
    centres = np.stack([xx.ravel() + 0.5, (h - yy.ravel()) - 0.5], axis=1)  # display y grows upwards
    return img, centres


def test_still_png_draws_robots_dark_on_light_background(tmp_path: Path) -> None:
    run = synthetic_run()
    png = tmp_path / "still.png"
    rtv = render_still(ARENA, run, png, dpi=100)
    with Image.open(png) as im:
        assert im.size == rtv.pixel_size
    img, centres = _pixels(rtv, png)
    dark = (img < 80).ravel()
    k = run.n_frames - 1
    for rect in robot_rectangles(run, k):
        disp = rtv.ax.transData.transform(rect)
        inside = MplPath(disp).contains_points(centres)
        assert inside.sum() > 100  # a 0.30 x 0.20 m robot at this scale is hundreds of pixels
        assert dark[inside].mean() > 0.6  # black rectangle (less the white arrow and ID)
    # An empty stretch of the arena floor (no robot, trail, puck or region) is white.
    floor = np.array([[1.6, 3.5], [2.2, 3.5], [2.2, 3.8], [1.6, 3.8]])
    inside = MplPath(rtv.ax.transData.transform(floor)).contains_points(centres)
    assert inside.sum() > 100 and dark[inside].mean() < 0.01
    # The home region is shaded (light grey, neither white nor black).
    home = np.array([[0.3, 0.2], [1.0, 0.2], [1.0, 0.9], [0.3, 0.9]])
    g = img.ravel()[MplPath(rtv.ax.transData.transform(home)).contains_points(centres)]
    assert 180 < np.median(g) < 245
    # The front of each robot holds the white arrow head, its back the ID; a front corner is black.
    x, y, th = run.poses[k, 0]
    c, s = math.cos(th), math.sin(th)
    off, L, W = run.center_offset, run.robot_length, run.robot_width

    def world(bx: float, by: float) -> np.ndarray:
        return np.array([[x + c * (bx * L + off) - s * by * W, y + s * (bx * L + off) + c * by * W]])

    def grey_at(bx: float, by: float) -> float:
        px, py = rtv.ax.transData.transform(world(bx, by))[0]
        return float(img[int(img.shape[0] - py), int(px)])

    assert grey_at(0.3, 0.0) > 200  # arrow head: white
    assert grey_at(0.4, 0.42) < 60  # beside the arrow head: black
    lx, ly = rtv.labels[0].get_position()
    np.testing.assert_allclose([lx, ly], world(-0.27, 0.0)[0], atol=1e-9)
    assert rtv.labels[0].get_text() == "3" and rtv.labels[0].get_color() == "white"


def test_roster_clock_info_and_state_artists(tmp_path: Path) -> None:
    run = synthetic_run()
    rtv = RTVFigure(ARENA, run, title="demo")
    rtv.draw(7)
    assert rtv.clock.get_text().strip() == "3.5 s"
    assert rtv.info.get_text() == "frame 7" and rtv.title.get_text() == "demo"
    labels = [t.get_text() for t in rtv.roster_texts]
    assert labels == [str(k) for k in range(20)]  # "which of the twenty robots are being run"
    running = {t.get_text() for t in rtv.roster_texts if t.get_color() == "white"}
    assert running == {"3", "7", "11", "19"}
    assert len(rtv.bodies.get_paths()) == 4 and len(rtv.arrows.get_paths()) == 4
    assert len(rtv.boxes.get_paths()) == 0  # nobody carries a puck yet
    rtv.draw(run.n_frames - 1)
    assert len(rtv.boxes.get_paths()) == 1  # robot index 1 carries puck 0
    assert len(rtv.trails) == 4 and len(rtv.trails[0].get_xdata()) == run.n_frames
    assert rtv.clock.get_text().strip() == f"{run.times[-1]:.1f} s"
    short = RTVFigure(ARENA, run, trail_seconds=2.0)
    short.draw(run.n_frames - 1)
    assert len(short.trails[0].get_xdata()) == 5  # 0.5 s frames: the last 2 s
    short.close()
    # A robot with an unknown pose is not drawn.
    run.poses[5, 2] = np.nan
    rtv.draw(5)
    assert len(rtv.bodies.get_paths()) == 3 and not rtv.labels[2].get_visible()
    # Ids that are not 0..19: the roster lists the run's robots.
    rtv2 = RTVFigure(ARENA, synthetic_run(ids=["a", "b", "c", "d"]))
    assert [t.get_text() for t in rtv2.roster_texts] == ["a", "b", "c", "d"]
    rtv.close()
    rtv2.close()


def test_gif_frame_count_and_window(tmp_path: Path) -> None:
    run = synthetic_run(T=60)
    gif = tmp_path / "run.gif"
    k = render_animation(ARENA, run, gif, fps=10, max_frames=12, dpi=50)
    assert k == 12
    with Image.open(gif) as im:
        assert im.n_frames == 12
        assert im.info["duration"] == 100  # ms per frame (GIF stores centiseconds)
    assert frame_indices(60, 12)[0] == 0 and frame_indices(60, 12)[-1] == 59
    assert len(frame_indices(5, 100)) == 5 and list(frame_indices(9, 1)) == [8]
    win = run.window(5.0, 10.0)
    np.testing.assert_allclose(win.times[[0, -1]], [5.0, 10.0])
    assert win.state.shape == (11, 4) and len(win.info) == 11
    with pytest.raises(ValueError):
        run.window(100.0, 200.0)
    out = render_run(ARENA, win, tmp_path / "sub" / "w", gif=True, fps=4, max_frames=50, dpi=40)
    assert out.png.is_file() and out.gif_frames == 11
    with Image.open(out.gif) as im:
        assert im.n_frames == 11


def test_bad_input_is_rejected() -> None:
    with pytest.raises(ValueError):
        RunData(times=np.arange(3), poses=np.zeros((4, 2, 3)))
    with pytest.raises(ValueError):
        RunData(times=np.arange(3), poses=np.zeros((3, 2, 2)))
    with pytest.raises(ValueError):
        RunData(times=np.arange(3), poses=np.zeros((3, 2, 3)), robot_ids=[1])
    with pytest.raises(ValueError):
        RunData(times=np.arange(3), poses=np.zeros((3, 2, 3)), state=np.zeros((3, 3), bool))
    with pytest.raises(ValueError):
        ArenaGeometry(0.0, 3.0)


def test_tiny_robots_in_a_large_arena_get_labels_beside_them(tmp_path: Path) -> None:
    big = ArenaGeometry(60.0, 60.0, home=(0, 0, 10, 10))
    run = RunData(times=[0.0, 1.0], poses=np.array([[[30.0, 30.0, 0.0]], [[31.0, 30.0, 0.0]]]))
    rtv = render_still(big, run, tmp_path / "big.png", dpi=60)
    assert not rtv.labels_inside and rtv.labels[0].get_color() == "black"
    x, _ = rtv.labels[0].get_position()
    assert x < 31.0 - run.robot_length / 2  # behind the robot, which faces +x


def test_headless_simulator_run(tmp_path: Path) -> None:
    """The renderer takes a simulator's ground truth directly (no bag)."""
    from nerd_herd_ros.contract import Command
    from nerd_herd_ros.radio import PACKET_LEN
    from nerd_herd_ros.sim.config import SimConfig
    from nerd_herd_ros.sim.simulator import Simulator

    cfg = SimConfig()
    sim = Simulator(cfg)
    sim.reset(seed=3)
    cmd = Command.zeros(sim.n, PACKET_LEN)
    cmd.v[:] = 0.1
    cmd.w[:] = 0.3
    frames = [sim.ground_truth()]
    for tick in range(40):
        sim.step(cmd)
        if tick % 4 == 3:
            frames.append(sim.ground_truth())
    run = RunData.from_ground_truth(frames, cfg)
    assert run.poses.shape == (11, cfg.robots.count, 3)
    assert run.center_offset == pytest.approx(cfg.robots.fork_length / 2)
    rtv = render_still(ArenaGeometry.from_config(cfg), run, tmp_path / "sim.png", dpi=60)
    assert (tmp_path / "sim.png").is_file() and rtv.arena.home == tuple(cfg.arena.home)
