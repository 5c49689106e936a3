"""visualization_msgs markers of the world for RViz / Foxglove."""

from __future__ import annotations

import math

from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from nerd_herd_ros.sim.body import BodyGeometry
from nerd_herd_ros.sim.config import SimConfig
from nerd_herd_ros.sim.geometry import boxes_array
from nerd_herd_ros.sim.simulator import GroundTruth


def _color(r: float, g: float, b: float, a: float = 1.0) -> ColorRGBA:
    return ColorRGBA(r=r, g=g, b=b, a=a)


def _box(ns: str, mid: int, frame: str, x0: float, y0: float, x1: float, y1: float, h: float,
         color: ColorRGBA) -> Marker:
    m = Marker()
    m.header.frame_id = frame
    m.ns, m.id, m.type, m.action = ns, mid, Marker.CUBE, Marker.ADD
    m.pose.position.x, m.pose.position.y, m.pose.position.z = (x0 + x1) / 2, (y0 + y1) / 2, h / 2
    m.pose.orientation.w = 1.0
    m.scale.x, m.scale.y, m.scale.z = x1 - x0, y1 - y0, h
    m.color = color
    return m


def arena_markers(cfg: SimConfig, frame: str) -> list[Marker]:
    """The static part: walls, home, obstacles, drop-off edges."""
    a = cfg.arena
    walls = Marker()
    walls.header.frame_id = frame
    walls.ns, walls.id, walls.type, walls.action = "walls", 0, Marker.LINE_STRIP, Marker.ADD
    walls.pose.orientation.w = 1.0
    walls.scale.x = 0.03
    walls.color = _color(0.1, 0.1, 0.1)
    walls.points = [Point(x=x, y=y) for x, y in ((0, 0), (a.width, 0), (a.width, a.height), (0, a.height), (0, 0))]
    out = [walls]
    x0, y0, x1, y1 = a.home
    out.append(_box("home", 0, frame, x0, y0, x1, y1, 0.005, _color(0.6, 0.6, 0.6, 0.5)))
    for k, (bx0, by0, bx1, by1) in enumerate(boxes_array(a.obstacles)):
        out.append(_box("obstacles", k, frame, bx0, by0, bx1, by1, 0.3, _color(0.3, 0.3, 0.3)))
    for k, (bx0, by0, bx1, by1) in enumerate(boxes_array(a.edge)):
        out.append(_box("edges", k, frame, bx0, by0, bx1, by1, 0.002, _color(0.9, 0.2, 0.2, 0.4)))
    return out


def world_markers(static: list[Marker], geom: BodyGeometry, gt: GroundTruth, frame: str, stamp: object) -> MarkerArray:
    arr = MarkerArray()
    markers = list(static)
    length = geom.chassis_length + geom.fork_length
    for i, (x, y, th) in enumerate(gt.poses):
        m = Marker()
        m.header.frame_id = frame
        m.ns, m.id, m.type, m.action = "robots", i, Marker.CUBE, Marker.ADD
        cx = x + math.cos(th) * geom.fork_length / 2
        cy = y + math.sin(th) * geom.fork_length / 2
        m.pose.position.x, m.pose.position.y, m.pose.position.z = float(cx), float(cy), 0.05
        m.pose.orientation.z, m.pose.orientation.w = math.sin(th / 2), math.cos(th / 2)
        m.scale.x, m.scale.y, m.scale.z = length, geom.width, 0.1
        m.color = _color(0.9, 0.3, 0.1) if gt.fallen[i] else _color(0.05, 0.05, 0.05)
        markers.append(m)
        label = Marker()
        label.header.frame_id = frame
        label.ns, label.id, label.type, label.action = "robot_ids", i, Marker.TEXT_VIEW_FACING, Marker.ADD
        label.pose.position.x, label.pose.position.y, label.pose.position.z = float(x), float(y), 0.25
        label.pose.orientation.w = 1.0
        label.scale.z = 0.12
        label.color = _color(1.0, 1.0, 1.0)
        label.text = str(i)
        markers.append(label)
    pucks = Marker()
    pucks.header.frame_id = frame
    pucks.ns, pucks.id, pucks.type, pucks.action = "pucks", 0, Marker.SPHERE_LIST, Marker.ADD
    pucks.pose.orientation.w = 1.0
    d = 2 * geom.puck_radius
    pucks.scale.x = pucks.scale.y = pucks.scale.z = d
    pucks.color = _color(0.8, 0.6, 0.0)
    pucks.points = [Point(x=float(px), y=float(py), z=d / 2) for px, py in gt.puck_xy]
    markers.append(pucks)
    for m in markers:
        m.header.stamp = stamp
    arr.markers = markers
    return arr
