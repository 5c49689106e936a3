"""``nerd_herd view``: the Real Time Viewer (thesis section 4.2.5, Figure 4-4) for a recorded bag."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from nerd_herd_ros.commands.argtypes import finite_float, float_at_least, positive_float, positive_int

#: The smallest sizes that draw: below MIN_DPI the 4 pt labels are under one pixel (FreeType refuses them),
#: below MIN_WIDTH the fixed margins leave the arena no room (matplotlib's ValueError), below MIN_FPS a GIF
#: frame would show longer than the format's 655.35 s (Pillow's OverflowError).
MIN_DPI, MIN_WIDTH, MIN_FPS = 30.0, 2.0, 0.1


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "view", help="draw a bag's run in the thesis's Real Time Viewer style (PNG, GIF)",
        description="Read the ground truth of a bag (rosbag2 directory or .mcap, also a crash-truncated one) "
                    "and draw the run as the thesis's RTV plots: robots as scaled black rectangles along their "
                    "heading with their IDs at the back and white front arrows, time trails, pucks, the home "
                    "region, the roster of robots in the run and the elapsed time. Writes OUT.png (the whole "
                    "run: final state, complete trails) and with --gif/--mp4 an animation. Needs no ROS.")
    p.add_argument("bag", help="bag directory (metadata.yaml + .mcap) or an .mcap file")
    p.add_argument("-o", "--out", metavar="OUT_PREFIX",
                   help="output path without extension (default: BAG_rtv beside the bag)")
    p.add_argument("--gif", action="store_true", help="also write OUT.gif, an animation of the run")
    p.add_argument("--mp4", action="store_true", help="also write OUT.mp4 (skipped when ffmpeg is missing)")
    p.add_argument("--fps", type=float_at_least(MIN_FPS), default=10.0,
                   help=f"animation frames per second, at least {MIN_FPS:g} (default 10)")
    p.add_argument("--max-frames", type=positive_int, default=120,
                   help="at most this many animation frames, evenly spread over the run (default 120)")
    p.add_argument("--start", type=finite_float, default=None, metavar="S", help="first second of the run to draw")
    p.add_argument("--end", type=finite_float, default=None, metavar="S", help="last second of the run to draw")
    p.add_argument("--dpi", type=float_at_least(MIN_DPI), default=120.0,
                   help=f"PNG resolution, at least {MIN_DPI:g} (default 120; animations use 2/3, at least 40)")
    p.add_argument("--width", type=float_at_least(MIN_WIDTH), default=6.0,
                   help=f"figure width in inches, at least {MIN_WIDTH:g} (default 6)")
    p.add_argument("--trail-color", choices=("grey", "robot"), default="grey",
                   help="time trails in grey (as the thesis) or one colour per robot")
    p.add_argument("--trail", type=positive_float, default=None, metavar="S",
                   help="keep only the last S seconds of each time trail (default: the whole run)")
    p.add_argument("--no-state", action="store_true", help="no bounding box around robots carrying a puck")
    p.add_argument("--title", default=None, help="text at the top left (default: the bag's name)")
    p.set_defaults(func=run)


def _default_prefix(bag: Path) -> Path:
    bag = bag.resolve()
    stem = bag.stem if bag.is_file() else bag.name
    return bag.parent / f"{stem}_rtv"


#: The widest picture drawn, in pixels (--width times --dpi): beyond it matplotlib fails or memory runs out.
MAX_PIXELS = 16384


def run(args: argparse.Namespace) -> int:
    if args.width * args.dpi > MAX_PIXELS:
        print(f"nerd_herd view: --width {args.width:g} in at --dpi {args.dpi:g} is {args.width * args.dpi:.0f} px "
              f"wide; at most {MAX_PIXELS} px", file=sys.stderr)
        return 2
    import matplotlib

    matplotlib.use("Agg")
    from nerd_herd_ros.viz.animate import render_run
    from nerd_herd_ros.viz.bagread import BagError, read_ground_truth

    try:
        import mcap_ros2.decoder  # noqa: F401
    except ImportError:
        print("nerd_herd view: reading bags needs the mcap-ros2-support package (pip install mcap-ros2-support)",
              file=sys.stderr)
        return 1
    bag = Path(args.bag)
    try:
        gt = read_ground_truth(bag, start=args.start, end=args.end, state=None if args.no_state else "carrying")
    except (BagError, ValueError, OSError) as exc:
        print(f"nerd_herd view: {exc}", file=sys.stderr)
        return 1
    for note in gt.notes:
        print(f"nerd_herd view: note: {note}", file=sys.stderr)
    prefix = Path(args.out) if args.out else _default_prefix(bag)
    if prefix.suffix.lower() in (".png", ".gif", ".mp4"):
        prefix = prefix.with_suffix("")
    run_ = gt.run
    title = args.title if args.title is not None else (bag.resolve().stem if bag.is_file() else bag.resolve().name)
    kw = dict(width_in=args.width, trail_color=args.trail_color, title=title, trail_seconds=args.trail)
    span = f"{run_.times[0]:.1f}-{run_.times[-1]:.1f} s"
    trunc = " (bag truncated: read up to the last complete chunk)" if gt.truncated else ""
    out = render_run(gt.arena, run_, prefix, gif=args.gif, mp4=args.mp4, fps=args.fps,
                     max_frames=args.max_frames, dpi=args.dpi, **kw)
    w, h = out.png_size
    print(f"wrote {out.png} ({w}x{h} px, {run_.n_robots} robots, {run_.pucks.shape[1]} pucks, "
          f"{run_.n_frames} frames, {span}){trunc}")
    for path, k in ((out.gif, out.gif_frames), (out.mp4, out.mp4_frames)):
        if path is not None:
            print(f"wrote {path} ({k} frames at {args.fps:g} fps)")
    for why in out.skipped:
        print(f"nerd_herd view: skipped the {why}", file=sys.stderr)
    return 0
