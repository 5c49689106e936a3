"""rosbag2-compatible MCAP bags, without ROS.

Everything here reads and writes files only (the ``mcap`` and ``yaml``
packages, no rclpy, no message packages), so bags can be written by the
recorder (:mod:`nerd_herd_ros.ros.recorder`) and inspected, recovered and
summarised on machines without ROS.

* :class:`~nerd_herd_ros.bag.writer.BagWriter` -- a bag directory with one
  chunked, crash-tolerant ``.mcap`` file and ``metadata.yaml``, as rosbag2's
  MCAP storage plugin writes them on Jazzy.
* :mod:`~nerd_herd_ros.bag.reader` -- open a bag (directory or bare ``.mcap``),
  summarise it, iterate its messages, recover a truncated file.
* :mod:`~nerd_herd_ros.bag.msgdefs` -- full ``ros2msg`` definition text of a
  message type from the installed ``share/<pkg>/msg/*.msg`` files.
"""

from __future__ import annotations

from nerd_herd_ros.bag.writer import BagError, BagWriter

__all__ = ["BagError", "BagWriter"]
