"""``nerd_herd fleet``: bring up sim_node plus a behavior_node (and learner_node) per robot over DDS."""

from __future__ import annotations

import argparse

from nerd_herd_ros.fleet import FleetConfig, load_fleet
from nerd_herd_ros.params import leaf_specs


def add_fleet_flags(p: argparse.ArgumentParser) -> None:
    """One flag per FleetConfig field (``--robots``, ``--task``, ...), default: the fleet file's value."""
    p.add_argument("--config", help="fleet YAML (sections fleet, world, behavior, learner); default: the built-in "
                   "defaults, written out in config/fleet.yaml")
    for spec in leaf_specs(FleetConfig):
        flag = "--" + spec.name.replace("_", "-")
        kind = spec.kind if spec.kind in (int, float) else str
        p.add_argument(flag, dest=spec.name, type=kind, default=None, choices=spec.choices,
                       help=f"{spec.description} (default {spec.default!r})")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("fleet", help="run a simulated fleet over ROS 2 (sim_node + behavior/learner nodes)",
                       description="Bring up sim_node and one behavior_node (and learner_node) per robot, "
                       "run for --duration simulated seconds, optionally record a bag, print a summary.")
    add_fleet_flags(p)
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def exit_code(result: object) -> int:
    """1 if a node failed; 143 if SIGTERM stopped the run early, 130 if Ctrl-C did; else 0."""
    if getattr(result, "failures", None):
        return 1
    # a signal during the shutdown, after a complete run, is still the user's stop (no picture is drawn)
    if getattr(result, "interrupted", False) or getattr(result, "stopped_by", ""):
        return 143 if getattr(result, "stopped_by", "") == "SIGTERM" else 130
    return 0


def run(args: argparse.Namespace) -> int:
    from nerd_herd_ros.ros.fleet import Fleet

    overrides = {spec.name: getattr(args, spec.name) for spec in leaf_specs(FleetConfig)}
    ff = load_fleet(args.config, overrides)
    result = Fleet(ff, progress=not args.quiet).run()
    print(result.text())
    if ff.fleet.picture and result.bag and not result.stopped_by:
        draw_picture(result.bag, ff.fleet.picture)
    return exit_code(result)


def draw_picture(bag: str, picture: str) -> bool:
    """Render the recorded run ``bag`` to the PNG ``picture`` (fleet.picture); False if it could not be drawn.

    A bag without ground truth to draw (a run shorter than the first pose message, every pose undecodable)
    is no failure of the run: the picture is skipped with one line on stderr saying why, and the bag kept.
    """
    import sys

    from nerd_herd_ros.viz.animate import replacing
    from nerd_herd_ros.viz.bagread import BagError, read_ground_truth
    from nerd_herd_ros.viz.rtv import render_still

    try:
        gt = read_ground_truth(bag)
    except (BagError, ValueError) as exc:
        print(f"picture: not drawn: {exc}", file=sys.stderr)
        return False
    with replacing(picture) as tmp:  # an earlier picture stays whole if this one is cut short
        render_still(gt.arena, gt.run, tmp).close()
    print(f"picture: {picture} (Real Time Viewer style; `nerd_herd view {bag} --gif` animates it)")
    return True
