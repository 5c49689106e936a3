"""Fleet speed over real DDS: real-time factor, CPU and recorded-message loss.

For each robot count and each process layout, runs a lockstep fleet (sim_node
plus a behavior_node and a learner_node per robot, task ``learned``) with the
recorder on, for --duration simulated seconds, and prints one row:

    robots  nodes  layout  sim_s  wall_s  real-time  cpu%  ticks  msg/rt  ir_lost  recorded

``real-time`` is simulated seconds per wall second from the first to the last
simulated tick (start-up and the grace period after the run excluded; ``wall_s``
is that interval), ``cpu%`` the CPU time over the wall time (200 % = both cores
busy): for ``one`` of this process over the timed interval, for ``multi`` of
this process and its children over the whole run including start-up.
``msg/rt`` is recorded messages per robot-tick, ``ir_lost`` the number of
(robot, tick) IR messages missing from the bag, ``recorded`` the messages in
the bag.

    python benchmarks/fleet_dds.py [--counts 5 10 20 50] [--layouts one multi] [--duration 30] [--repeats 3]
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import tempfile
import time
from collections import defaultdict
from pathlib import Path

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 101))


def cpu_seconds() -> float:
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def ir_stamps(bag: Path, n: int) -> tuple[dict[int, set[int]], int]:
    """Distinct IR header stamps (ns) per robot, and the bag's message count."""
    from nerd_herd_ros.bag.reader import iter_messages, summarize

    stamps: dict[int, set[int]] = defaultdict(set)
    names = {f"/robot_{i}/ir": i for i in range(n)}
    for msg in iter_messages(bag, topics=names):
        stamps[names[msg.topic]].add(msg.publish_time)
    return stamps, summarize(bag).message_count


def run(n: int, layout: str, duration: float, task: str) -> dict[str, float]:
    from nerd_herd_ros.fleet import load_fleet
    from nerd_herd_ros.ros.fleet import Fleet

    out = Path(tempfile.mkdtemp(prefix="nerd_herd_bench_"))
    bag = out / "bag"
    ff = load_fleet(None, {"robots": n, "task": task, "duration": duration, "processes": layout,
                           "record": str(bag), "learners": "yes", "lockstep_timeout": 5.0})
    c0 = cpu_seconds()
    w0 = time.monotonic()
    result = Fleet(ff, progress=False).run()
    wall_total = time.monotonic() - w0
    cpu = cpu_seconds() - c0
    ticks = int(round(result.sim_time * ff.world_config().sensors.rate))
    stamps, recorded = ir_stamps(bag, n)
    # Every tick 1..ticks (tick 0 may precede discovery) must be in the bag for every robot.
    lost = sum(max(0, ticks - len({s for s in stamps.get(i, set()) if s > 0})) for i in range(n))
    shutil.rmtree(out, ignore_errors=True)
    nodes = 1 + n * (2 if ff.with_learners else 1)
    if layout == "one" and result.timed_wall > 0:
        cpu_pct = 100.0 * result.timed_cpu / result.timed_wall
    else:
        cpu_pct = 100.0 * cpu / wall_total
    return {"robots": n, "nodes": nodes, "sim": result.sim_time, "wall": result.timed_wall or result.wall_time,
            "rtf": result.real_time_factor, "cpu": cpu_pct, "ticks": ticks, "lost": lost,
            "per_rt": recorded / max(1, n * ticks), "recorded": recorded, "failures": len(result.failures)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--counts", type=int, nargs="+", default=[5, 10, 20, 50])
    ap.add_argument("--layouts", nargs="+", default=["one", "multi"], choices=["one", "multi"])
    ap.add_argument("--duration", type=float, default=30.0, help="simulated seconds per run (default 30)")
    ap.add_argument("--task", default="learned")
    ap.add_argument("--repeats", type=int, default=1,
                    help="runs per row; the row is the run with the median real-time factor, followed by the "
                         "range of all runs (the machine may be shared: take medians)")
    args = ap.parse_args()
    print(f"{'robots':>6} {'nodes':>5} {'layout':>6} {'sim_s':>6} {'wall_s':>7} {'real-time':>9} {'cpu%':>5} "
          f"{'ticks':>6} {'msg/rt':>6} {'ir_lost':>7} {'recorded':>8}", flush=True)
    for layout in args.layouts:
        for n in args.counts:
            runs = sorted((run(n, layout, args.duration, args.task) for _ in range(max(1, args.repeats))),
                          key=lambda x: x["rtf"])
            r = runs[len(runs) // 2]
            spread = f"  (runs {runs[0]['rtf']:.2f}x-{runs[-1]['rtf']:.2f}x)" if len(runs) > 1 else ""
            lost = [x["lost"] for x in runs]
            print(f"{r['robots']:>6} {r['nodes']:>5} {layout:>6} {r['sim']:>6.1f} {r['wall']:>7.1f} "
                  f"{r['rtf']:>8.2f}x {r['cpu']:>5.0f} {r['ticks']:>6} {r['per_rt']:>6.2f} {r['lost']:>7} "
                  f"{r['recorded']:>8}"
                  + spread + (f"  (ir_lost per run {lost})" if any(lost) else "")
                  + ("  (node failures!)" if any(x["failures"] for x in runs) else ""), flush=True)


if __name__ == "__main__":
    main()
