"""Conversions between the core's arrays and the contract's standard messages.

Shared by every adapter: the simulator writes these messages, the behavior
node (and a real robot's driver) reads them with the matching functions.
"""

from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseWithCovarianceStamped, TwistStamped
from sensor_msgs.msg import LaserScan
from std_msgs.msg import MultiArrayDimension, UInt8MultiArray

from nerd_herd_ros.contract import IR_LEFT, IR_RIGHT, SWITCH_NAMES

#: Labels of the switches message: the ten switches and the gripper's holding flag.
SWITCH_LABELS: tuple[str, ...] = (*SWITCH_NAMES, "holding")
SWITCH_LAYOUT_LABEL = ",".join(SWITCH_LABELS)


def ir_scan(stamp: Time, frame: str, ranges: np.ndarray, half_angle: float, range_max: float) -> LaserScan:
    """The two forward IRs ``[left, right]`` as a 2-beam LaserScan (beam 0 = right, as scans go CCW)."""
    msg = LaserScan()
    msg.header.stamp = stamp
    msg.header.frame_id = frame
    msg.angle_min = -float(half_angle)
    msg.angle_max = float(half_angle)
    msg.angle_increment = 2.0 * float(half_angle) if half_angle > 0 else 0.0
    msg.range_min = 0.0
    msg.range_max = float(range_max)
    msg.ranges = [float(ranges[IR_RIGHT]), float(ranges[IR_LEFT])]
    return msg


def range_limits_ok(lo: float, hi: float) -> bool:
    """A scan's ``0 <= range_min <= range_max`` (False for NaN): otherwise every return would read as nothing."""
    return 0.0 <= lo <= hi


def ir_from_scan(msg: LaserScan) -> np.ndarray:
    """``[left, right]`` ranges from a 2-beam IR scan, read as REP 117 defines them, leaning to safety.

    ``+inf`` and returns beyond ``range_max`` read as nothing (``inf``).
    ``-inf`` ("too close", REP 117) and finite returns below ``range_min``
    read as an obstacle at ``range_min``: REP 117 would discard the latter,
    but for a proximity sensor a return nearer than it measures is an
    obstacle, not free space.  ValueError (the scan is dropped and counted)
    for a scan without 2 beams, for NaN, negative or inverted range limits,
    and for a NaN ("erroneous measurement") or negative range: either would
    otherwise read as free space.
    """
    ranges = msg.ranges
    if len(ranges) != 2:
        raise ValueError(f"IR scan must have 2 beams, got {len(ranges)}")
    lo, hi = msg.range_min, msg.range_max
    if not range_limits_ok(lo, hi):
        raise ValueError(f"IR scan range_min {lo} / range_max {hi}: need 0 <= range_min <= range_max, not NaN")
    right, left = float(ranges[0]), float(ranges[1])
    # Plain floats, not numpy: two values per message, once per control tick and robot.
    for name, r in (("right", right), ("left", left)):
        if math.isnan(r) or (r < 0.0 and r != -math.inf):
            raise ValueError(f"IR scan {name} range {r}: an erroneous or negative measurement")
    return np.array([_ir_range(left, lo, hi), _ir_range(right, lo, hi)])


def _ir_range(r: float, lo: float, hi: float) -> float:
    if r < lo:  # -inf (too close) or a finite return nearer than range_min
        return float(lo)
    return r if r <= hi else math.inf


def switches_msg(row: np.ndarray) -> UInt8MultiArray:
    msg = UInt8MultiArray()
    k = len(SWITCH_LABELS)
    msg.layout.dim = [MultiArrayDimension(label=SWITCH_LAYOUT_LABEL, size=k, stride=k)]
    msg.data = np.asarray(row, dtype=np.uint8).tobytes()
    return msg


def switches_from_msg(msg: UInt8MultiArray) -> np.ndarray:
    """The ``(11,)`` bool switch vector; raises ValueError on a wrong layout."""
    data = np.frombuffer(msg.data, dtype=np.uint8)
    if data.shape[0] != len(SWITCH_LABELS):
        raise ValueError(f"switches message must have {len(SWITCH_LABELS)} elements, got {data.shape[0]}")
    if msg.layout.dim and msg.layout.dim[0].label != SWITCH_LAYOUT_LABEL:
        raise ValueError(f"switches layout label {msg.layout.dim[0].label!r} does not match {SWITCH_LAYOUT_LABEL!r}")
    if data.max(initial=0) > 1:
        bad = int(np.flatnonzero(data > 1)[0])
        raise ValueError(f"switches element {bad} ({SWITCH_LABELS[bad]}) is {int(data[bad])}: each must be 0 or 1")
    return data.astype(bool)


def pose_msg(
    stamp: Time, frame: str, pose: np.ndarray, sigma_xy: float, sigma_theta: float
) -> PoseWithCovarianceStamped:
    msg = PoseWithCovarianceStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = frame
    msg.pose.pose.position.x = float(pose[0])
    msg.pose.pose.position.y = float(pose[1])
    half = 0.5 * float(pose[2])
    msg.pose.pose.orientation.z = math.sin(half)
    msg.pose.pose.orientation.w = math.cos(half)
    cov = [0.0] * 36
    cov[0] = cov[7] = sigma_xy**2
    cov[14] = cov[21] = cov[28] = 1e6  # z, roll, pitch: not estimated
    cov[35] = sigma_theta**2
    msg.pose.covariance = cov
    return msg


def pose_from_msg(msg: PoseWithCovarianceStamped) -> np.ndarray:
    """``(3,)`` x, y, yaw from a pose estimate (yaw from the quaternion)."""
    p = msg.pose.pose.position
    q = msg.pose.pose.orientation
    yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
    return np.array([p.x, p.y, yaw], dtype=float)


def bytes_msg(data: bytes) -> UInt8MultiArray:
    msg = UInt8MultiArray()
    msg.layout.dim = [MultiArrayDimension(label="bytes", size=len(data), stride=len(data))]
    msg.data = data
    return msg


def twist_stamped(stamp: Time, frame: str, v: float, w: float) -> TwistStamped:
    msg = TwistStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = frame
    msg.twist.linear.x = float(v)
    msg.twist.angular.z = float(w)
    return msg
