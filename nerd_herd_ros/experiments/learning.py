"""The learning experiment of thesis chapter 8: Figure 8-10, Tables 8.3 and 8.4, sections 8.5.2 and 8.5.3.

Set-up (section 8.2, Figures 8-4 to 8-8)
    A small walled arena with a home region in one corner and a pile of pucks
    in the opposite one.  The thesis gives no dimensions, only that "the
    workspace is small enough to result in frequent interaction and
    interference between the robots" (Figure 8-4); the sizes used are
    :data:`DEFAULT_OPTIONS` and every one is written to ``config.json`` and the
    CSV.  Robots start "either in the home region or in random positions"
    (Figure 8-6): each trial draws one of the two from its seed.

One trial
    ``robots`` learning robots run the ``learned`` task for ``duration``
    simulated seconds (thesis: 4 robots, 15 minutes).  Every tick::

        cmd = controller.step(obs)             # executes the behaviors selected last tick
        b = learner.observe(t, condition, controller.events, intruder_distance, home_distance)
        controller.select(b)
        obs = sim.step(cmd)

    The learner sees only what the behavior layer reports (the robots'
    own condition estimates, events and distance estimates), as on the real
    robots.  The behavior layer's home region is the world's; its day/night
    clock (the only one: the learner sees night-time? and the clock's events)
    runs ``day`` / ``night`` seconds.

Measures
    * percent of the correct policy (section 8.5): the share of the 16
      conditions whose strict top-ranked behavior in the robot's A(c, b) is
      Table 8.1's; also over the conditions the robot visited.  A trial's
      value is the mean over its robots; "best" and "worst" (Figure 8-10's
      error bars) are over the 20 trials, and also reported over robots;
    * the table every 30 s ("collected twice per minute", section 8.5) for the
      learning curve, and every second for the per-condition analysis of
      section 8.5.2: trials (selections of a behavior in the condition) until
      the top-ranked behavior stopped changing, correctness, and stability
      (how often the top-ranked behavior changed);
    * from the simulator's ground truth: pucks delivered and grasped, pucks at
      home, robot-robot collisions, the share of time robots truly were near
      another robot (interference), and how often each robot's condition
      estimate matched the true condition.

With ``--set 'policies=[table_8_1, ...]'`` a further cell runs Table 8.1 and
alternatives as fixed policies on each trial's world (section 8.4's test of
the desired policy; :mod:`.learning_policies`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from .base import (
    ARENA_SIDE,
    DIFFERS,
    FIGDIR,
    PARTLY,
    REPRODUCED,
    Analysis,
    Experiment,
    OptionRange,
    Protocol,
    at_least,
    between,
    one_of,
    positive,
    unchecked,
)

STRATEGIES: tuple[str, ...] = ("q_learning", "heterogeneous", "progress")
STRATEGY_LABELS: dict[str, str] = {
    "q_learning": "Q-learning (R_Egd)",
    "heterogeneous": "heterogeneous R_E",
    "progress": "R_E + progress estimators",
}
#: Table 8.3's qualitative figures, percent of the policy.
THESIS_FIGURES: dict[str, str] = {
    "q_learning": "at most 1/3",
    "heterogeneous": "at least 1/2 (about 60 % on average, section 8.5.1)",
    "progress": "at least 2/3",
}
TARGET_PROGRESS = 100.0 * 2.0 / 3.0

#: Every option of the experiment (``--set key=value``) with its default.
DEFAULT_OPTIONS: dict[str, Any] = {
    "arena": 3.6,  # square arena side, m
    "home": 1.2,  # side of the square home region in the corner at the origin, m
    "pucks": 24,  # pucks in the pile
    "pile_radius": 0.3,  # m, the pile's centre is `home` away from the far corner
    "start": "either",  # home, random or either (per trial, drawn from the seed; Figure 8-6)
    "day": 120.0,  # day-time, s (the behavior layer's default clock)
    "night": 30.0,  # night-time, s
    "rate": 10.0,  # control and sensor rate, Hz
    "intruder_radius": 0.9,  # near-intruder?: another robot within this, m (behavior default)
    "scaling": 3,  # robots in the scaling comparison (section 8.5.3); 0: none
    "sample": 1.0,  # seconds between table samples for the per-condition analysis
    "learner": {},  # LearnerParams overrides, e.g. --set 'learner={credit: run}' (ablations)
    "behavior": {},  # BehaviorParams overrides, e.g. --set 'behavior={conditions.intruder_hysteresis: 0.2}'
    "world": {},  # SimConfig overrides, e.g. --set 'world={radio.position_noise: 0.0}' (diagnostics, robustness)
    "policies": [],  # fixed policies run on each trial's world (section 8.4), e.g. --set 'policies=[table_8_1]'
}

#: The allowed values of every option (the runner refuses others before any trial; ``experiment list`` shows them).
OPTION_RANGES: dict[str, OptionRange] = {
    "arena": ARENA_SIDE,
    "home": positive("m"),
    "pucks": at_least(1),
    "pile_radius": positive("m"),
    "start": one_of("home", "random", "either"),
    "day": positive("s"),
    "night": at_least(0.0, "s"),  # 0: no night (ClockParams.night_length)
    "rate": between(1.0, 100.0, "Hz"),  # the simulator's sensors.rate limits
    "intruder_radius": at_least(0.0, "m"),
    "scaling": at_least(0),  # 0: no scaling comparison
    "sample": positive("s"),
    "learner": unchecked("LearnerParams overrides, checked by LearnerParams at trial start"),
    "behavior": unchecked("BehaviorParams overrides, checked by BehaviorParams at trial start"),
    "world": unchecked("SimConfig overrides, checked by SimConfig at trial start"),
    "policies": unchecked("known policy names, each once"),
}


def world_config(config: dict[str, Any], start: str) -> dict[str, Any]:
    """The nested SimConfig mapping of one trial.

    ``config["world"]``, if present, is a (nested or dotted) SimConfig mapping
    merged on top: the hook other experiments (robustness sweeps of radio loss
    and sensor noise) use to run this trial in a changed world.
    """
    from nerd_herd_ros.params import merge_overrides

    side = float(config["arena"])
    home = float(config["home"])
    r = float(config["pile_radius"])
    pile = side - home
    out = {
        "arena": {"width": side, "height": side, "home": [0.0, 0.0, home, home]},
        "robots": {"count": int(config["robots"]), "start": start},
        "pucks": {"count": int(config["pucks"]), "pile": [pile, pile, r]},
        "sensors": {"rate": float(config["rate"])},
    }
    extra = config.get("world")
    return merge_overrides(out, extra) if extra else out


def behavior_config(config: dict[str, Any]) -> dict[str, Any]:
    """The BehaviorParams mapping: home region and clock agree with the world and the learner.

    ``config["behavior"]``, if present, is a (nested or dotted) BehaviorParams
    mapping merged on top.
    """
    from nerd_herd_ros.params import merge_overrides

    home = float(config["home"])
    out = {
        "home": {"region": [0.0, 0.0, home, home]},
        "clock": {"day_length": float(config["day"]), "night_length": float(config["night"])},
        "conditions": {"intruder_radius": float(config["intruder_radius"])},
    }
    extra = config.get("behavior")
    return merge_overrides(out, extra) if extra else out


def learner_config(config: dict[str, Any]) -> dict[str, Any]:
    """The LearnerParams mapping of one trial: its strategy.

    ``config["learner"]``, if present, is a (nested or dotted) LearnerParams
    mapping merged on top, e.g. ``{"credit": "pair"}`` for the ablation of
    run credit.
    """
    from nerd_herd_ros.params import merge_overrides

    out = {"strategy": str(config["strategy"])}
    extra = config.get("learner")
    return merge_overrides(out, extra) if extra else out


def _start_mode(config: dict[str, Any], seed: int) -> str:
    start = str(config["start"])
    if start == "either":
        g = np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(7919,)))
        return "home" if g.random() < 0.5 else "random"
    if start not in ("home", "random"):
        raise ValueError(f"start: expected home, random or either, got {start!r}")
    return start


def true_conditions(gt: Any, clock_night: np.ndarray, home: float, margin: float, radius: float) -> np.ndarray:
    """The condition index each robot is truly in (ground truth), ``(n,)``."""
    xy = gt.poses[:, :2]
    n = xy.shape[0]
    if n > 1:
        d = np.hypot(xy[:, None, 0] - xy[None, :, 0], xy[:, None, 1] - xy[None, :, 1])
        d[np.arange(n), np.arange(n)] = np.inf
        near = d.min(axis=1) <= radius
    else:
        near = np.zeros(n, dtype=bool)
    have = np.zeros(n, dtype=bool)
    carried = gt.puck_carrier[gt.puck_carrier >= 0]
    have[carried] = True
    at_home = (xy[:, 0] >= margin) & (xy[:, 0] <= home - margin) & (xy[:, 1] >= margin) & (xy[:, 1] <= home - margin)
    return near * 8 + have * 4 + at_home * 2 + clock_night.astype(np.int64)


def _settling(tops: np.ndarray, sels: np.ndarray, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per robot and condition: when the top-ranked behavior last changed, the selections by then, the changes.

    ``tops`` ``(k, n, 16)`` top-ranked behavior at each sample (-1 tied),
    ``sels`` ``(k, n, 16)`` selections so far in the condition.  Returns
    ``settle_time`` (s; nan if the condition ends tied, 0 if it never changed
    from its first ordering), ``settle_trials`` (selections made in the
    condition up to that moment) and ``changes`` (changes of the top-ranked
    behavior, counting the first ordering out of the all-equal start).
    """
    k, n, c = tops.shape
    changed = np.zeros((k, n, c), dtype=bool)
    changed[1:] = tops[1:] != tops[:-1]
    changed[0] = tops[0] >= 0
    changes = changed.sum(axis=0)
    # index of the last change; the final ordering holds from there on
    idx = np.where(changed.any(axis=0), k - 1 - np.argmax(changed[::-1], axis=0), 0)
    final_tied = tops[-1] < 0
    settle_time = np.where(final_tied, np.nan, times[idx])
    settle_trials = np.where(final_tied, np.nan, np.take_along_axis(sels, idx[None], axis=0)[0].astype(float))
    return settle_time, settle_trials, changes


class LearningExperiment(Experiment):
    name = "learning"
    title = "learning to forage with heterogeneous rewards and progress estimators (Figure 8-10, Table 8.3)"
    claim = (
        "Four robots learning for 15 minutes, 20 trials per strategy (section 8.5, Figure 8-10, Table 8.3): "
        "Q-learning with a single impulse reward for dropping a puck at home converges for at most 1/3 of the "
        "policy of Table 8.1; heterogeneous reward functions summed into A(c, b) for at least 1/2 (\"around 60 % "
        "... on the average\"); heterogeneous rewards plus the progress estimators R_I and R_H for at least 2/3. "
        "Conditions with progress estimators (carrying a puck, intruders) converge fastest, the puck-finding "
        "conditions slowly and with oscillation, rare conditions stay unlearned (section 8.5.2); more robots "
        "learning at once slow every strategy down, Q-learning most (section 8.5.3)."
    )
    protocol = Protocol(trials=20, robots=4, duration=900.0, options=dict(DEFAULT_OPTIONS))
    option_ranges = OPTION_RANGES

    # ------------------------------------------------------------------ cells
    def cells(self, protocol: Protocol) -> list[dict[str, Any]]:
        from .learning_policies import check_names

        cells: list[dict[str, Any]] = [{"strategy": s} for s in STRATEGIES]
        k = int(protocol.options.get("scaling", 0) or 0)
        if k > 0 and k != protocol.robots:
            cells += [{"strategy": s, "robots": k} for s in STRATEGIES]
        if check_names(protocol.options.get("policies") or []):
            cells.append({"strategy": "fixed"})
        return cells

    # ------------------------------------------------------------------ trial
    @staticmethod
    def _world(config: dict[str, Any], seed: int) -> tuple[str, Any, Any]:
        """The trial's start mode, SimConfig and BehaviorParams (every cell of a seed shares them)."""
        from nerd_herd_ros.behaviors.params import BehaviorParams
        from nerd_herd_ros.params import build
        from nerd_herd_ros.sim.config import SimConfig

        start = _start_mode(config, seed)
        return start, build(SimConfig, world_config(config, start)), build(BehaviorParams, behavior_config(config))

    @staticmethod
    def _start(cfg: Any, bparams: Any, n: int, seed: int) -> tuple[dict[str, Any], Any, Any, Any]:
        """A fresh seeded run: the random streams, the simulator, its first observation and the controllers."""
        from nerd_herd_ros import rng as rngmod
        from nerd_herd_ros.behaviors.controller import make_controller
        from nerd_herd_ros.sim.simulator import Simulator

        streams = rngmod.streams(seed)
        sim = Simulator(cfg)
        obs = sim.reset(seed)
        return streams, sim, obs, make_controller("learned", n, params=bparams, rng=streams["controllers"])

    def trial(self, config: dict[str, Any], seed: int) -> dict[str, Any]:
        from nerd_herd_ros.learning import Learner, LearnerParams
        from nerd_herd_ros.learning.policy import OPTIMAL_POLICY, correct_conditions, top_ranked
        from nerd_herd_ros.params import build

        if config["strategy"] == "fixed":
            return self._fixed_policies(config, seed)
        n = int(config["robots"])
        start, cfg, bparams = self._world(config, seed)
        lparams = build(LearnerParams, learner_config(config))
        streams, sim, obs, ctl = self._start(cfg, bparams, n, seed)
        learner = Learner(n, lparams, streams["learners"])

        dt = cfg.dt
        ticks = int(round(float(config["duration"]) / dt))
        sample_every = max(1, int(round(float(config["sample"]) / dt)))
        curve_every = max(1, int(round(30.0 / dt)))
        home = float(config["home"])
        margin = bparams.home.margin
        radius = bparams.conditions.intruder_radius

        tops, sels, times, curve, curve_t = [], [], [], [], []
        matched = 0
        near_true = 0
        samples = 0
        for k in range(ticks):
            cmd = ctl.step(obs)
            c = ctl.learning_condition
            behavior = learner.observe(obs.t, c, ctl.events, ctl.intruder_distance, ctl.home_distance)
            ctl.select(behavior)
            if k % sample_every == 0:
                tops.append(top_ranked(learner.table()))
                sels.append(learner.selections().sum(axis=2))
                times.append(obs.t)
                truth = true_conditions(sim.ground_truth(), ctl.state.night, home, margin, radius)
                matched += int((truth == c).sum())
                near_true += int((truth >= 8).sum())
                samples += n
            if k % curve_every == 0:
                curve.append(float(learner.percent_correct().mean()))
                curve_t.append(obs.t)
            obs = sim.step(cmd)

        gt = sim.ground_truth()
        table = learner.table()
        visits = learner.visits()
        pc = learner.percent_correct()
        pcv = learner.percent_correct(visited_only=True)
        curve.append(float(pc.mean()))
        curve_t.append(sim.t)
        tops.append(top_ranked(table))
        sels.append(learner.selections().sum(axis=2))
        times.append(sim.t)
        settle_t, settle_n, changes = _settling(np.array(tops), np.array(sels), np.array(times))
        correct = correct_conditions(table)
        final_top = top_ranked(table)
        return {
            "start_mode": start,
            "percent_correct": float(pc.mean()),
            "percent_correct_min": float(pc.min()) if n else math.nan,
            "percent_correct_max": float(pc.max()) if n else math.nan,
            "percent_correct_visited": float(np.nanmean(pcv)) if np.isfinite(pcv).any() else math.nan,
            "conditions_visited": float((visits > 0).sum(axis=1).mean()),
            "delivered": int(gt.delivered.sum()),
            "grasps": int(gt.grasps.sum()),
            "pucks_home": int(gt.puck_in_home.sum()),
            "robot_collisions": int(gt.robot_collisions),
            "near_intruder_share": near_true / max(samples, 1),
            "condition_accuracy": matched / max(samples, 1),
            # detail (trials.jsonl): per robot
            "robot_percent": pc.tolist(),
            "robot_percent_visited": [None if not math.isfinite(v) else float(v) for v in pcv],
            "tables": np.round(table, 3).tolist(),
            "top": final_top.tolist(),
            "correct": correct.astype(int).tolist(),
            "visits": (visits * dt).round(1).tolist(),  # seconds in each condition
            "selections": learner.selections().sum(axis=2).tolist(),
            "settle_time": [[None if not math.isfinite(v) else round(float(v), 1) for v in r] for r in settle_t],
            "settle_trials": [[None if not math.isfinite(v) else int(v) for v in r] for r in settle_n],
            "changes": changes.tolist(),
            "curve_t": curve_t,
            "curve": curve,
            "optimal": OPTIMAL_POLICY.tolist(),
        }

    def _fixed_policies(self, config: dict[str, Any], seed: int) -> dict[str, Any]:
        """Every policy of ``config["policies"]`` in turn on this trial's world (:mod:`.learning_policies`)."""
        from .learning_policies import check_names, policy_table, run_policy

        n = int(config["robots"])
        start, cfg, bparams = self._world(config, seed)
        ticks = int(round(float(config["duration"]) / cfg.dt))
        every = max(1, int(round(float(config["sample"]) / cfg.dt)))
        out: dict[str, Any] = {"start_mode": start}
        for name in check_names(config["policies"]):
            _, sim, obs, ctl = self._start(cfg, bparams, n, seed)
            metrics = run_policy(sim, ctl, obs, policy_table(name), ticks, every, float(config["home"]),
                                 bparams.home.margin, bparams.conditions.intruder_radius)
            out.update({f"{name}_{k}": v for k, v in metrics.items()})
        return out

    # ---------------------------------------------------------------- analyse
    def analyse(self, rows: list[dict[str, Any]], protocol: Protocol, out_dir: Path) -> Analysis:
        from .learning_report import analyse

        return analyse(self, rows, protocol, out_dir)


__all__ = ["DEFAULT_OPTIONS", "OPTION_RANGES", "FIGDIR", "LearningExperiment", "STRATEGIES", "DIFFERS", "PARTLY",
           "REPRODUCED"]
