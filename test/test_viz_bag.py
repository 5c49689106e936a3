"""Reading ground truth from MCAP bags (nerd_herd_ros.viz.bagread) and ``nerd_herd view``.

The bags are written here the way sim_node's topics look on the wire: CDR with
the real Jazzy message definitions (taken from the ``rosbags`` type store)
embedded as ros2msg schemas; one bag is written by rosbags' own rosbag2 writer,
an encoder independent of the reader's decoder.
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mcap_ros2")
rosbags_typesys = pytest.importorskip("rosbags.typesys")

from mcap_ros2.writer import Writer as Ros2Writer  # noqa: E402

from nerd_herd_ros.viz.bagread import BagError, mcap_files, read_ground_truth  # noqa: E402

TS = rosbags_typesys.get_typestore(rosbags_typesys.Stores.ROS2_JAZZY)
W, H = 4.0, 3.0
HOME = (0.0, 0.0, 1.0, 0.8)
OBST = (2.0, 2.0, 2.4, 2.6)
EDGE = (3.5, 0.0, 4.0, 0.5)
L, WID, FORK = 0.30, 0.20, 0.08
N, P, T = 3, 4, 20
DT = 0.5


def msgdef(name: str) -> str:
    return TS.generate_msgdef(name, ros_version=2)[0]


def truth() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Times (T,), poses (T, N, 3), pucks (T, P, 2), carrier (T, P)."""
    t = np.arange(T) * DT
    poses = np.zeros((T, N, 3))
    for i in range(N):
        poses[:, i, 0] = 1.5 + 0.5 * i + 0.04 * np.arange(T)
        poses[:, i, 1] = 1.0 + 0.3 * i + 0.02 * np.arange(T) * (i - 1)
        poses[:, i, 2] = math.atan2(0.02 * (i - 1), 0.04)
    pucks = np.tile(np.array([[3.0, 2.5], [3.1, 2.6], [3.2, 2.4], [0.5, 0.4]]), (T, 1, 1))
    carrier = np.full((T, P), -1)
    carrier[10:, 1] = 2  # robot 2 picks up puck 1 at frame 10
    pucks[10:, 1] = poses[10:, 2, :2] + 0.13 * np.stack([np.cos(poses[10:, 2, 2]), np.sin(poses[10:, 2, 2])], 1)
    return t, poses, pucks, carrier


def _stamp(t: float) -> dict:
    sec = math.floor(t)
    return {"sec": int(sec), "nanosec": int(round((t - sec) * 1e9))}


def _quat(th: float) -> dict:
    return {"x": 0.0, "y": 0.0, "z": math.sin(th / 2), "w": math.cos(th / 2)}


def _cube(ns: str, mid: int, box: tuple, stamp: dict) -> dict:
    x0, y0, x1, y1 = box
    return {"header": {"stamp": stamp, "frame_id": "arena"}, "ns": ns, "id": mid, "type": 1, "action": 0,
            "pose": {"position": {"x": (x0 + x1) / 2, "y": (y0 + y1) / 2, "z": 0.0}, "orientation": _quat(0)},
            "scale": {"x": x1 - x0, "y": y1 - y0, "z": 0.1}, "color": {"r": 0.5, "g": 0.5, "b": 0.5, "a": 1.0}}


def markers_msg(t: float, pose: np.ndarray, pucks: np.ndarray) -> dict:
    """Like nerd_herd_ros.ros.markers.world_markers (walls, home, obstacles, edges, robots, ids, pucks)."""
    st = _stamp(t)
    walls = {"header": {"stamp": st, "frame_id": "arena"}, "ns": "walls", "id": 0, "type": 4, "action": 0,
             "pose": {"orientation": _quat(0)}, "scale": {"x": 0.03},
             "points": [{"x": x, "y": y, "z": 0.0} for x, y in ((0, 0), (W, 0), (W, H), (0, H), (0, 0))]}
    ms = [walls, _cube("home", 0, HOME, st), _cube("obstacles", 0, OBST, st), _cube("edges", 0, EDGE, st)]
    for i, (x, y, th) in enumerate(pose):
        cx, cy = x + math.cos(th) * FORK / 2, y + math.sin(th) * FORK / 2
        ms.append({"header": {"stamp": st, "frame_id": "arena"}, "ns": "robots", "id": i, "type": 1, "action": 0,
                   "pose": {"position": {"x": cx, "y": cy, "z": 0.05}, "orientation": _quat(th)},
                   "scale": {"x": L, "y": WID, "z": 0.1}})
        ms.append({"header": {"stamp": st, "frame_id": "arena"}, "ns": "robot_ids", "id": i, "type": 9,
                   "action": 0, "pose": {"position": {"x": x, "y": y}, "orientation": _quat(0)},
                   "scale": {"z": 0.12}, "text": str(i)})
    ms.append({"header": {"stamp": st, "frame_id": "arena"}, "ns": "pucks", "id": 0, "type": 8, "action": 0,
               "pose": {"orientation": _quat(0)}, "scale": {"x": 0.038, "y": 0.038, "z": 0.038},
               "points": [{"x": float(px), "y": float(py), "z": 0.019} for px, py in pucks]})
    return {"markers": ms}


def write_bag(directory: Path, *, chunk_size: int = 1 << 20, with_markers: bool = True,
              frames: range = range(T), index: int = 0, reverse_schemas: bool = False) -> Path:
    """A rosbag2-style directory with ground truth at 2 Hz, status at 1 Hz and a noise topic.

    ``frames``/``index`` write part of the run as file ``<name>_<index>.mcap`` of a split bag;
    ``reverse_schemas`` registers the message types in the opposite order (other schema ids).
    """
    t, poses, pucks, carrier = truth()
    directory.mkdir(parents=True, exist_ok=index > 0)
    path = directory / f"{directory.name}_{index}.mcap"
    types = ["geometry_msgs/msg/PoseArray", "visualization_msgs/msg/MarkerArray",
             "diagnostic_msgs/msg/DiagnosticArray", "rosgraph_msgs/msg/Clock"]
    with open(path, "wb") as fh:
        w = Ros2Writer(fh, chunk_size=chunk_size)
        ids = {name: w.register_msgdef(name, msgdef(name)) for name in (types[::-1] if reverse_schemas else types)}
        s_pa, s_ma, s_da, s_ck = (ids[name] for name in types)
        for k in frames:
            ns = int(round(t[k] * 1e9))
            st = _stamp(t[k])
            w.write_message("/clock", s_ck, {"clock": st}, log_time=ns)
            w.write_message("/ground_truth/poses", s_pa, {
                "header": {"stamp": st, "frame_id": "arena"},
                "poses": [{"position": {"x": x, "y": y, "z": 0.0}, "orientation": _quat(th)} for x, y, th in poses[k]],
            }, log_time=ns)
            w.write_message("/ground_truth/pucks", s_pa, {
                "header": {"stamp": st, "frame_id": "arena"},
                "poses": [{"position": {"x": x, "y": y, "z": float(c + 1) if c >= 0 else 0.0},
                           "orientation": _quat(0)} for (x, y), c in zip(pucks[k], carrier[k], strict=True)],
            }, log_time=ns)
            if with_markers:
                w.write_message("/ground_truth/markers", s_ma, markers_msg(t[k], poses[k], pucks[k]), log_time=ns)
            if k % 2 == 0:
                w.write_message("/ground_truth/status", s_da, {
                    "header": {"stamp": st},
                    "status": [{"name": "nerd_herd_sim", "message": "running",
                                "values": [{"key": "sim_time", "value": f"{t[k]:.3f}"},
                                           {"key": "pucks_delivered", "value": str(k // 10)}]}],
                }, log_time=ns)
        w.finish()
    names = "".join(f"    - {directory.name}_{i}.mcap\n" for i in range(index + 1))
    (directory / "metadata.yaml").write_text(
        "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n"
        f"  relative_file_paths:\n{names}"
    )
    return directory


def test_a_split_bag_whose_files_number_their_schemas_differently(tmp_path: Path) -> None:
    half = T // 2
    write_bag(tmp_path / "split", frames=range(half))
    bag = write_bag(tmp_path / "split", frames=range(half, T), index=1, reverse_schemas=True)
    gt = read_ground_truth(bag)
    t, poses, _pucks, _carrier = truth()
    assert len(gt.files) == 2 and not gt.truncated
    np.testing.assert_allclose(gt.run.times, t)
    np.testing.assert_allclose(gt.run.poses[:, :, :2], poses[:, :, :2])
    times, delivered = gt.status_series("pucks_delivered")
    assert delivered == [str(k // 10) for k in range(0, T, 2)]


def test_reads_the_arrays_back(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "run1")
    t, poses, pucks, carrier = truth()
    gt = read_ground_truth(bag)
    run = gt.run
    assert not gt.truncated and gt.notes == []
    assert gt.counts["/ground_truth/poses"] == T and gt.counts["/ground_truth/markers"] == T
    np.testing.assert_allclose(run.times, t)
    np.testing.assert_allclose(run.poses, poses, atol=1e-12)
    np.testing.assert_allclose(run.pucks, pucks, atol=1e-12)
    np.testing.assert_array_equal(run.puck_carried, carrier >= 0)
    assert run.state is not None and run.state[:10].sum() == 0 and run.state[10:, 2].all()
    assert run.state[10:, :2].sum() == 0
    assert run.robot_ids == [0, 1, 2]
    assert run.robot_length == pytest.approx(L) and run.robot_width == pytest.approx(WID)
    assert run.center_offset == pytest.approx(FORK / 2)
    assert run.puck_radius == pytest.approx(0.019)
    a = gt.arena
    assert (a.width, a.height, a.origin) == (pytest.approx(W), pytest.approx(H), (0.0, 0.0))
    np.testing.assert_allclose(a.home, HOME)
    np.testing.assert_allclose(a.obstacles, [OBST])
    np.testing.assert_allclose(a.edges, [EDGE])
    assert len(gt.status) == T // 2 and gt.status[-1]["pucks_delivered"] == "1"
    assert run.info[0] == "pucks delivered: 0" and run.info[-1] == "pucks delivered: 1"
    # A bare .mcap works as well as the directory; a time window keeps its frames.
    assert mcap_files(bag) == [bag / "run1_0.mcap"]
    win = read_ground_truth(bag / "run1_0.mcap", start=2.0, end=4.0, state=None)
    np.testing.assert_allclose(win.run.times, [2.0, 2.5, 3.0, 3.5, 4.0])
    assert win.run.state is None


def test_truncated_bag_is_read_up_to_the_cut(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "crashed", chunk_size=4000)
    f = bag / "crashed_0.mcap"
    data = f.read_bytes()
    f.write_bytes(data[: int(len(data) * 0.6)])
    (bag / "metadata.yaml").unlink()  # a killed recorder may not have written it
    gt = read_ground_truth(bag)
    assert gt.truncated and any("cut-off" in n or "footer" in n for n in gt.notes)
    k = gt.run.n_frames
    assert 3 <= k < T
    np.testing.assert_allclose(gt.run.poses, truth()[1][:k], atol=1e-12)
    assert gt.arena.width == pytest.approx(W)


def test_bag_without_markers_or_poses(tmp_path: Path) -> None:
    gt = read_ground_truth(write_bag(tmp_path / "nomarkers", with_markers=False))
    assert gt.arena.home is None and gt.notes  # arena guessed from the paths, and said so
    assert gt.run.robot_length == pytest.approx(0.30) and gt.run.center_offset == 0.0
    fin = gt.run.poses[..., :2].reshape(-1, 2)
    x0, y0, x1, y1 = gt.arena.bounds
    assert (fin[:, 0] >= x0).all() and (fin[:, 0] <= x1).all() and (fin[:, 1] >= y0).all() and (fin[:, 1] <= y1).all()
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(BagError):
        read_ground_truth(empty)
    with pytest.raises(BagError):
        read_ground_truth(tmp_path / "missing")


def test_rosbags_written_bag(tmp_path: Path) -> None:
    """A bag from rosbags' rosbag2 writer (MCAP storage, its own CDR encoder) reads the same."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    t, poses, _pucks, _carrier = truth()
    PoseArray = TS.types["geometry_msgs/msg/PoseArray"]
    Header = TS.types["std_msgs/msg/Header"]
    Time = TS.types["builtin_interfaces/msg/Time"]
    Pose = TS.types["geometry_msgs/msg/Pose"]
    Point = TS.types["geometry_msgs/msg/Point"]
    Quaternion = TS.types["geometry_msgs/msg/Quaternion"]
    bag = tmp_path / "rb"
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection("/ground_truth/poses", "geometry_msgs/msg/PoseArray", typestore=TS)
        for k in range(T):
            st = _stamp(t[k])
            msg = PoseArray(header=Header(stamp=Time(**st), frame_id="arena"), poses=[
                Pose(position=Point(x=x, y=y, z=0.0), orientation=Quaternion(**_quat(th))) for x, y, th in poses[k]])
            w.write(conn, int(t[k] * 1e9), TS.serialize_cdr(msg, "geometry_msgs/msg/PoseArray"))
    gt = read_ground_truth(bag)
    assert not gt.truncated
    np.testing.assert_allclose(gt.run.poses, poses, atol=1e-12)
    assert gt.run.pucks.shape == (T, 0, 2)


def test_view_command_writes_png_and_gif(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from PIL import Image

    from nerd_herd_ros.cli import main

    bag = write_bag(tmp_path / "run2")
    out = tmp_path / "figs" / "rtv"
    rc = main(["view", str(bag), "-o", str(out), "--gif", "--fps", "5", "--max-frames", "7", "--dpi", "60"])
    assert rc == 0
    printed = capsys.readouterr().out
    assert f"wrote {out}.png" in printed and f"wrote {out}.gif (7 frames" in printed
    with Image.open(f"{out}.gif") as im:
        assert im.n_frames == 7
    with Image.open(f"{out}.png") as im:
        assert im.size[0] == 360
    # Default output prefix: beside the bag.
    assert main(["view", str(bag), "--end", "3"]) == 0
    assert (tmp_path / "run2_rtv.png").is_file()
    shutil.rmtree(bag)
    assert main(["view", str(bag)]) == 1


@pytest.mark.parametrize("where", [0.0, 0.05, 0.5, 0.95, 1.0])
def test_a_corrupt_chunk_is_skipped_and_said_so_not_decoded(tmp_path: Path, where: float) -> None:
    from mcap.reader import make_reader

    bag = write_bag(tmp_path / "dmg", chunk_size=4000)
    f = bag / "dmg_0.mcap"
    with open(f, "rb") as fh:
        chunks = make_reader(fh).get_summary().chunk_indexes
    ci = chunks[int(where * (len(chunks) - 1))]
    data = bytearray(f.read_bytes())
    for i in range(ci.chunk_start_offset + ci.chunk_length // 2, ci.chunk_start_offset + ci.chunk_length // 2 + 10):
        data[i] ^= 0xFF
    f.write_bytes(bytes(data))
    try:
        gt = read_ground_truth(bag)
    except BagError as exc:  # the damage hit what everything else needs: the error says where
        assert f"damaged chunk at byte offset {ci.chunk_start_offset}" in str(exc)
        return
    assert any(f"skipped a damaged chunk at byte offset {ci.chunk_start_offset}" in n for n in gt.notes)
    assert gt.run.n_frames <= T  # (a chunk may hold no poses)


@pytest.mark.parametrize("out", ["/proc/nope/x", "/proc/x"])
def test_view_into_an_unwritable_place_is_one_line_exit_1(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                         out: str) -> None:
    from nerd_herd_ros.cli import main

    bag = write_bag(tmp_path / "run3")
    assert main(["view", str(bag), "-o", out, "--max-frames", "1", "--dpi", "30"]) == 1
    err = capsys.readouterr().err
    assert "/proc/" in err and err.count("\n") == 1
