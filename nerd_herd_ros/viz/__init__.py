"""The Real Time Viewer (thesis section 4.2.5, Figure 4-4): RTV-style plots and animations of runs.

:mod:`~nerd_herd_ros.viz.rtv` draws from arrays (headless simulator runs and bags alike),
:mod:`~nerd_herd_ros.viz.bagread` reads the ground truth of a recorded bag without ROS,
:mod:`~nerd_herd_ros.viz.animate` ties them together.  Importing this package loads only numpy;
matplotlib and mcap are imported when something is drawn or read.
"""

from nerd_herd_ros.viz.rtv import (
    ArenaGeometry,
    RTVFigure,
    RunData,
    carrying_state,
    frame_indices,
    render_animation,
    render_still,
)

__all__ = [
    "ArenaGeometry", "RTVFigure", "RunData", "carrying_state", "frame_indices", "render_animation",
    "render_still",
]
