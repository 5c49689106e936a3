"""``nerd_herd view`` (and the pictures of ``demo``/``fleet``) on bad input: one line or a counted skip, no traceback.

The bags are built here: good ground truth with :func:`test_viz_bag.write_bag`, bad messages with the
plain ``mcap`` writer (the ros2msg schemas from the ``rosbags`` type store, CDR from its serializer).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mcap_ros2")
pytest.importorskip("rosbags.typesys")

from mcap.writer import Writer as McapWriter  # noqa: E402
from test_viz_bag import TS, T, msgdef, truth, write_bag  # noqa: E402

from nerd_herd_ros.viz.bagread import BagError, read_ground_truth  # noqa: E402

POSES = "/ground_truth/poses"
POSE_ARRAY = "geometry_msgs/msg/PoseArray"


def _main(argv: list[str]) -> int:
    from nerd_herd_ros.cli import main

    try:
        return main(argv)
    except SystemExit as exc:  # argparse's errors
        return int(exc.code)


def pose_array_cdr(k: int, frame_id: str = "arena") -> bytes:
    """Frame ``k`` of :func:`test_viz_bag.truth` as the CDR of a PoseArray."""
    t, poses, _pucks, _carrier = truth()
    types = TS.types
    sec = math.floor(t[k])
    msg = types[POSE_ARRAY](
        header=types["std_msgs/msg/Header"](
            stamp=types["builtin_interfaces/msg/Time"](sec=int(sec), nanosec=int(round((t[k] - sec) * 1e9))),
            frame_id=frame_id),
        poses=[types["geometry_msgs/msg/Pose"](
            position=types["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
            orientation=types["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(th / 2), w=math.cos(th / 2)))
            for x, y, th in poses[k]])
    return bytes(TS.serialize_cdr(msg, POSE_ARRAY))


def raw_bag(path: Path, payloads: list[bytes], *, type_name: str = POSE_ARRAY, schema: bytes | None = None,
            topic: str = POSES) -> Path:
    """One ``.mcap`` with ``payloads`` on ``topic`` as they are, under a ros2msg schema ``type_name``."""
    with open(path, "wb") as fh:
        w = McapWriter(fh)
        w.start(profile="ros2", library="test")
        sid = w.register_schema(type_name, "ros2msg", msgdef(type_name).encode() if schema is None else schema)
        cid = w.register_channel(topic, "cdr", sid)
        for i, data in enumerate(payloads):
            w.add_message(cid, log_time=i * 500_000_000, publish_time=i * 500_000_000, data=data)
        w.finish()
    return path


# -- 1. messages that cannot be decoded ---------------------------------------------------------------------
def _string_cdr(text: str) -> bytes:
    return bytes(TS.serialize_cdr(TS.types["std_msgs/msg/String"](data=text), "std_msgs/msg/String"))


BAD_POSES = {
    "truncated CDR": dict(payloads=[b"\x00\x01\x00\x00"] * 3),
    "empty CDR": dict(payloads=[b""] * 3),
    "std_msgs/String on the poses topic": dict(payloads=[_string_cdr("hi")] * 3, type_name="std_msgs/msg/String"),
    "a package no one knows": dict(payloads=[b"\x00\x01\x00\x00\x01\x00\x00\x00"] * 3,
                                   type_name="foo_msgs/msg/Thing", schema=b"int32 a\n"),
    "a schema that does not parse": dict(payloads=[b"\x00\x01\x00\x00" + b"\x00" * 40] * 3,
                                         schema=b"this is not ( a msg def\n@@@"),
}


@pytest.mark.parametrize("case", list(BAD_POSES))
def test_view_of_undecodable_poses_is_one_line_exit_1(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                     case: str) -> None:
    """struct.error, AttributeError, InvalidResourceName tracebacks before."""
    bag = raw_bag(tmp_path / "bad.mcap", **BAD_POSES[case])
    with pytest.raises(BagError, match="none of the 3 /ground_truth/poses"):
        read_ground_truth(bag)
    code = _main(["view", str(bag), "-o", str(tmp_path / "out")])
    captured = capsys.readouterr()
    assert code == 1, captured.err
    assert captured.err.count("\n") == 1 and POSES in captured.err and "Traceback" not in captured.err
    assert captured.out == ""
    assert not (tmp_path / "out.png").exists()


def test_one_garbled_message_among_many_is_skipped_counted_and_named(tmp_path: Path,
                                                                    capsys: pytest.CaptureFixture[str]) -> None:
    """One bad message aborted the picture with "'utf-8' codec can't decode byte 0xff", naming no topic."""
    bad = 7
    payloads = [pose_array_cdr(k) for k in range(T)]
    payloads[bad] = pose_array_cdr(bad, frame_id="\u00e9" * 3).replace("\u00e9".encode() * 3, b"\xff" * 6)
    bag = raw_bag(tmp_path / "onebad.mcap", payloads)
    gt = read_ground_truth(bag)
    t, poses, _pucks, _carrier = truth()
    keep = [k for k in range(T) if k != bad]
    assert gt.skipped == {POSES: 1} and gt.counts[POSES] == T
    np.testing.assert_allclose(gt.run.times, t[keep])
    np.testing.assert_allclose(gt.run.poses[:, :, :2], poses[keep, :, :2], atol=1e-12)
    assert any(n.startswith(f"{POSES}: skipped 1 of {T} message(s)") for n in gt.notes)
    assert _main(["view", str(bag), "-o", str(tmp_path / "out"), "--dpi", "40"]) == 0
    captured = capsys.readouterr()
    lines = [ln for ln in captured.err.splitlines() if POSES in ln]
    assert len(lines) == 1 and "skipped 1 of 20" in lines[0] and "Traceback" not in captured.err
    assert f"{T - 1} frames" in captured.out and (tmp_path / "out.png").is_file()


def test_a_wrong_type_on_another_ground_truth_topic_is_skipped(tmp_path: Path) -> None:
    """A String on /ground_truth/status does not stop the poses from being drawn."""
    bag = write_bag(tmp_path / "run")
    raw_bag(bag / "run_1.mcap", [_string_cdr("x")] * 2, type_name="std_msgs/msg/String", topic="/ground_truth/status")
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information:\n  relative_file_paths:\n"
                                       "    - run_0.mcap\n    - run_1.mcap\n")
    gt = read_ground_truth(bag)
    assert gt.run.n_frames == T and gt.skipped == {"/ground_truth/status": 2}
    assert any("/ground_truth/status: skipped 2" in n and "std_msgs/msg/String" in n for n in gt.notes)


# -- 2. the picture of a demo/fleet run with nothing to draw -------------------------------------------------
def test_draw_picture_of_a_bag_without_poses_says_so_in_one_line(tmp_path: Path,
                                                                capsys: pytest.CaptureFixture[str]) -> None:
    """viz.bagread.BagError (not the writer's BagError that cli.main catches) escaped as a traceback."""
    from nerd_herd_ros.commands.fleet import draw_picture

    bag = write_bag(tmp_path / "short", frames=range(0))  # a run shorter than the first pose (0.5 s)
    picture = tmp_path / "run.png"
    assert draw_picture(str(bag), str(picture)) is False
    err = capsys.readouterr().err
    assert err.startswith("picture: not drawn:") and err.count("\n") == 1 and POSES in err
    assert not picture.exists() and bag.is_dir()
    assert draw_picture(str(write_bag(tmp_path / "long")), str(picture)) is True and picture.is_file()


@pytest.mark.ros
@pytest.mark.slow
def test_a_demo_shorter_than_the_first_pose_keeps_its_bag_and_exits_0(tmp_path: Path) -> None:
    import subprocess
    import sys

    pytest.importorskip("rclpy")
    out = tmp_path / "demo"
    proc = subprocess.run([sys.executable, "-m", "nerd_herd_ros.cli", "demo", "--duration", "0.4", "--robots", "2",
                           "--quiet", "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr and "picture: not drawn:" in proc.stderr
    assert (out / "bag" / "metadata.yaml").is_file() and not (out / "run.png").exists()


# -- 3. a named pipe called *.mcap -------------------------------------------------------------------------
def _view_subprocess(argv: list[str], timeout: float = 30) -> tuple[int, str]:
    """``nerd_herd view ...`` in a process of its own: a test of a hang must not hang the tests."""
    import subprocess
    import sys

    try:
        proc = subprocess.run([sys.executable, "-m", "nerd_herd_ros.cli", "view", *argv], capture_output=True,
                              text=True, timeout=timeout, stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        pytest.fail(f"nerd_herd view {' '.join(argv)} still running after {timeout:g} s")
    return proc.returncode, proc.stderr


@pytest.mark.parametrize("beside", [False, True], ids=["fifo alone", "fifo beside a good file"])
def test_view_does_not_hang_on_a_fifo_named_mcap(tmp_path: Path, beside: bool) -> None:
    """viz.bagread.mcap_files globbed *.mcap without is_file(): open() blocked for a writer that never came."""
    import os

    if beside:
        bag = write_bag(tmp_path / "bag")
        (bag / "metadata.yaml").unlink()
    else:
        bag = tmp_path / "bag"
        bag.mkdir()
    os.mkfifo(bag / "zz.mcap")
    code, err = _view_subprocess([str(bag), "-o", str(tmp_path / "out"), "--dpi", "40"])
    assert "Traceback" not in err
    if beside:
        assert code == 0, err
    else:
        assert code == 1 and err.count("\n") == 1 and "zz.mcap is a named pipe" in err
    code, err = _view_subprocess([str(bag / "zz.mcap"), "-o", str(tmp_path / "out2")])
    assert code == 1 and err.count("\n") == 1 and "a named pipe, not a bag" in err


# -- 4. sizes too small to draw ----------------------------------------------------------------------------
TOO_SMALL = [
    (["--dpi", "0.001"], "--dpi"),  # ZeroDivisionError
    (["--dpi", "0.5"], "--dpi"),  # a 3x3 px PNG, "wrote" as if all was well
    (["--dpi", "1"], "--dpi"),  # FreeType: invalid ppem
    (["--dpi", "5"], "--dpi"),
    (["--width", "0.1"], "--width"),  # matplotlib: width and height must be non-negative
    (["--gif", "--fps", "0.001"], "--fps"),  # Pillow: a GIF frame delay above 655.35 s, OverflowError
]


@pytest.mark.parametrize(("extra", "flag"), TOO_SMALL, ids=[" ".join(e) for e, _ in TOO_SMALL])
def test_view_refuses_sizes_too_small_to_draw(tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str],
                                              flag: str) -> None:
    bag = write_bag(tmp_path / "run")
    code = _main(["view", str(bag), "-o", str(tmp_path / "out"), "--max-frames", "2", *extra])
    err = capsys.readouterr().err
    assert code == 2, err
    assert f"argument {flag}: expected a number >=" in err and "Traceback" not in err
    assert not (tmp_path / "out.png").exists()


def test_the_smallest_sizes_allowed_draw_and_help_names_them(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                                             ) -> None:
    from PIL import Image

    from nerd_herd_ros.commands.view import MIN_DPI, MIN_FPS, MIN_WIDTH

    bag = write_bag(tmp_path / "run")
    out = tmp_path / "out"
    assert _main(["view", str(bag), "-o", str(out), "--gif", "--max-frames", "2", "--dpi", f"{MIN_DPI:g}",
                  "--width", f"{MIN_WIDTH:g}", "--fps", f"{MIN_FPS:g}"]) == 0
    with Image.open(f"{out}.png") as im:
        assert im.size[0] == round(MIN_DPI * MIN_WIDTH)
    with Image.open(f"{out}.gif") as im:
        assert im.n_frames == 2
    capsys.readouterr()
    assert _main(["view", "--help"]) == 0
    helptext = " ".join(capsys.readouterr().out.split())
    for what in (f"at least {MIN_DPI:g}", f"at least {MIN_WIDTH:g}", f"at least {MIN_FPS:g}"):
        assert what in helptext


# -- 5. an interrupted write leaves the earlier file whole ----------------------------------------------------
def _interrupt_while_grabbing(monkeypatch: pytest.MonkeyPatch) -> None:
    """Ctrl-C at the second frame: matplotlib's saving() still calls finish(), which writes what it has."""
    from matplotlib.animation import PillowWriter

    grab = PillowWriter.grab_frame
    calls = []

    def interrupted(self, **kw):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return grab(self, **kw)

    monkeypatch.setattr(PillowWriter, "grab_frame", interrupted)


def _interrupt_while_saving(monkeypatch: pytest.MonkeyPatch) -> None:
    """Ctrl-C inside Pillow's save: the file is opened (emptied) and never written."""
    from PIL import Image

    def interrupted(self, fp, *a, **kw):
        if str(fp).endswith(".gif"):
            open(fp, "wb").close()
            raise KeyboardInterrupt
        return save(self, fp, *a, **kw)

    save = Image.Image.save
    monkeypatch.setattr(Image.Image, "save", interrupted)


@pytest.mark.parametrize("interrupt", [_interrupt_while_grabbing, _interrupt_while_saving],
                         ids=["while grabbing frames", "while saving"])
def test_an_interrupted_gif_leaves_the_earlier_one_and_no_temporary_file(tmp_path: Path,
                                                                        monkeypatch: pytest.MonkeyPatch,
                                                                        capsys: pytest.CaptureFixture[str],
                                                                        interrupt) -> None:
    bag = write_bag(tmp_path / "run")
    figs = tmp_path / "figs"
    argv = ["view", str(bag), "-o", str(figs / "rtv"), "--gif", "--max-frames", "4", "--dpi", "40"]
    assert _main(argv) == 0
    before = {p.name: p.read_bytes() for p in figs.iterdir()}
    assert set(before) == {"rtv.png", "rtv.gif"} and all(before.values())
    interrupt(monkeypatch)
    assert _main(argv) == 130
    assert "interrupted" in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in figs.iterdir()} == before


def test_written_files_get_the_usual_permissions(tmp_path: Path) -> None:
    import os
    import stat

    from nerd_herd_ros.commands.fleet import draw_picture

    bag = write_bag(tmp_path / "run")
    mask = os.umask(0o027)
    try:
        assert _main(["view", str(bag), "-o", str(tmp_path / "figs" / "rtv"), "--gif", "--max-frames", "2",
                      "--dpi", "40"]) == 0
        assert draw_picture(str(bag), str(tmp_path / "figs" / "run.png"))
    finally:
        os.umask(mask)
    names = sorted(p.name for p in (tmp_path / "figs").iterdir())
    assert names == ["rtv.gif", "rtv.png", "run.png"]
    for name in names:
        assert stat.S_IMODE((tmp_path / "figs" / name).stat().st_mode) == 0o640


# -- 6. the robot markers' offset, measured at a stamp that has poses ----------------------------------------
@pytest.mark.parametrize("markers_first", [False, True], ids=["poses first", "markers first"])
def test_robot_offset_from_later_markers_when_the_first_has_no_poses(tmp_path: Path, markers_first: bool) -> None:
    """sim_node's first MarkerArray is at stamp 0, its first poses at 0.5 s: "robot rectangle centred on the
    pose point (no poses at the markers' stamp)" was noted for every demo bag, the offset left at 0."""
    from mcap_ros2.writer import Writer as Ros2Writer
    from test_viz_bag import FORK, _quat, _stamp, markers_msg

    t, poses, pucks, _carrier = truth()
    path = tmp_path / "sim.mcap"
    with open(path, "wb") as fh:
        w = Ros2Writer(fh)
        s_pa = w.register_msgdef(POSE_ARRAY, msgdef(POSE_ARRAY))
        s_ma = w.register_msgdef("visualization_msgs/msg/MarkerArray", msgdef("visualization_msgs/msg/MarkerArray"))
        w.write_message("/ground_truth/markers", s_ma, markers_msg(0.0, poses[0], pucks[0]), log_time=0)
        for k in range(1, T):
            ns = int(round(t[k] * 1e9))
            pose = {"header": {"stamp": _stamp(t[k]), "frame_id": "arena"},
                    "poses": [{"position": {"x": x, "y": y, "z": 0.0}, "orientation": _quat(th)}
                              for x, y, th in poses[k]]}
            writes = [(POSES, s_pa, pose), ("/ground_truth/markers", s_ma, markers_msg(t[k], poses[k], pucks[k]))]
            for topic, sid, msg in writes[::-1] if markers_first else writes:
                w.write_message(topic, sid, msg, log_time=ns)
        w.finish()
    gt = read_ground_truth(path)
    assert gt.notes == []
    assert gt.run.center_offset == pytest.approx(FORK / 2)
    assert gt.run.n_frames == T - 1 and gt.arena.home is not None


# -- poses with no finite position and no arena markers ------------------------------------------------------
@pytest.mark.parametrize("position", [(float("nan"), float("nan")), None], ids=["NaN positions", "empty PoseArrays"])
def test_poses_with_nothing_finite_to_draw_around_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                              position: tuple[float, float] | None) -> None:
    """numpy's "zero-size array to reduction operation minimum which has no identity" before."""
    types = TS.types
    payloads = []
    for k in range(3):
        poses = [] if position is None else [types["geometry_msgs/msg/Pose"](
            position=types["geometry_msgs/msg/Point"](x=position[0], y=position[1], z=0.0),
            orientation=types["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0))] * 2
        msg = types[POSE_ARRAY](header=types["std_msgs/msg/Header"](
            stamp=types["builtin_interfaces/msg/Time"](sec=k, nanosec=0), frame_id="arena"), poses=poses)
        payloads.append(bytes(TS.serialize_cdr(msg, POSE_ARRAY)))
    bag = raw_bag(tmp_path / "nothing.mcap", payloads)
    with pytest.raises(BagError, match="no finite robot position"):
        read_ground_truth(bag)
    assert _main(["view", str(bag), "-o", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no finite robot position in the 3 /ground_truth/poses" in err


def test_a_picture_written_through_a_symlink_replaces_its_target(tmp_path: Path) -> None:
    """The temporary-file-and-rename replaced a symlinked output with a regular file, leaving the target stale."""
    from nerd_herd_ros.viz.animate import replacing

    target = tmp_path / "pictures" / "run.png"
    target.parent.mkdir()
    target.write_bytes(b"old")
    link = tmp_path / "run.png"
    link.symlink_to(target)
    with replacing(link) as tmp:
        assert tmp.parent == target.parent
        tmp.write_bytes(b"new")
    assert link.is_symlink() and target.read_bytes() == b"new"
    assert sorted(p.name for p in target.parent.iterdir()) == ["run.png"]  # no temporary file left
