"""``nerd_herd demo``: the main job -- a foraging fleet over ROS 2, recorded, drawn and summarised."""

from __future__ import annotations

import argparse
import importlib.util
import sys
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "demo", help="run a foraging fleet of 7 robots over DDS, record a bag, draw it, print a summary",
        description="The demo fleet on the embedded default config: sim_node and one behavior_node per robot in "
        "one process (lockstep), foraging for --duration simulated seconds, recorded to OUT/bag and drawn to "
        "OUT/run.png in the style of the thesis's Real Time Viewer. --headless runs the same controllers "
        "without ROS.")
    p.add_argument("--robots", type=int, default=7, help="number of robots (default 7)")
    p.add_argument("--duration", type=float, default=180.0, help="simulated seconds (default 180)")
    p.add_argument("--task", default="forage", help="task of every robot (default forage)")
    p.add_argument("--seed", type=int, default=0, help="seed of the run (default 0)")
    p.add_argument("--out", default="nerd_herd_demo",
                   help="output directory of the bag and the picture (default ./nerd_herd_demo; --headless "
                   "writes neither)")
    p.add_argument("--no-record", action="store_true", help="do not record a bag (and draw no picture)")
    p.add_argument("--headless", action="store_true", help="no ROS: simulator and controllers in one loop")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    out = Path(args.out)
    if args.headless:
        return _headless(args, out)
    if importlib.util.find_spec("rclpy") is None:
        print("nerd_herd demo: rclpy is not installed; running headless instead", file=sys.stderr)
        return _headless(args, out)
    from nerd_herd_ros.fleet import load_fleet
    from nerd_herd_ros.ros.fleet import Fleet

    record = "" if args.no_record else str(out / "bag")
    picture = "" if args.no_record else str(out / "run.png")
    ff = load_fleet(None, {"robots": args.robots, "duration": args.duration, "task": args.task, "seed": args.seed,
                           "record": record, "picture": picture})  # checks the flags before anything moves
    if record:
        _fresh_dir(Path(record))
    print(f"nerd_herd demo: {args.robots} robots, task {args.task}, {args.duration:.0f} s simulated, over DDS "
          f"(ROS_DOMAIN_ID={_domain()}), one process, lockstep", flush=True)
    result = Fleet(ff, progress=not args.quiet).run()
    print(result.text())
    if picture and result.bag and not result.stopped_by:  # stopped (even after the run's end): no picture
        from nerd_herd_ros.commands.fleet import draw_picture

        draw_picture(result.bag, picture)
    from nerd_herd_ros.commands.fleet import exit_code

    return exit_code(result)


def _headless(args: argparse.Namespace, out: Path) -> int:
    from nerd_herd_ros.fleet import load_fleet
    from nerd_herd_ros.headless import run_headless

    # the same FleetConfig checks as the ROS path (robots, task, duration, seed), ConfigError otherwise
    ff = load_fleet(None, {"robots": args.robots, "duration": args.duration, "task": args.task, "seed": args.seed})
    fc = ff.fleet
    print(f"nerd_herd demo: {fc.robots} robots, task {fc.task}, {fc.duration:.0f} s simulated, headless: "
          f"no bag or picture is written (nothing goes to {out}; they need the ROS run, without --headless)")
    from nerd_herd_ros.behaviors.params import BehaviorParams
    from nerd_herd_ros.learning import LearnerParams
    from nerd_herd_ros.params import build

    # the overrides the DDS fleet gives its behavior and learner nodes
    behavior = build(BehaviorParams, ff.behavior)
    learner = build(LearnerParams, {**ff.learner, "strategy": fc.learning_strategy})
    result = run_headless(ff.world_config(), fc.task, fc.duration, behavior=behavior, learner=learner,
                          progress=not args.quiet)
    print(result.text())
    return 0


def _fresh_dir(bag: Path) -> None:
    """A bag directory must not exist yet: move an old demo bag aside rather than overwrite it."""
    if bag.exists():
        k = 1
        while bag.with_name(f"{bag.name}.old{k}").exists():
            k += 1
        bag.rename(bag.with_name(f"{bag.name}.old{k}"))
        print(f"nerd_herd demo: moved the previous bag to {bag.name}.old{k}", file=sys.stderr)
    bag.parent.mkdir(parents=True, exist_ok=True)


def _domain() -> str:
    import os

    return os.environ.get("ROS_DOMAIN_ID", "0")
