"""The registered experiments: name -> "module:Class".

Registering a new experiment is one line below (keep the thesis order:
chapters 4, 5, then 8).  Modules are imported only when an experiment is
used, so ``nerd_herd experiment list`` stays fast and one broken experiment
does not take the others down.
"""

from __future__ import annotations

import importlib

from .base import Experiment

#: ``nerd_herd experiment <name>`` -> the class implementing it.
EXPERIMENTS: dict[str, str] = {
    "following": "nerd_herd_ros.experiments.following:FollowingExperiment",
    "dispersion": "nerd_herd_ros.experiments.dispersion:DispersionExperiment",
    "aggregation": "nerd_herd_ros.experiments.aggregation:AggregationExperiment",
    "homing": "nerd_herd_ros.experiments.homing:HomingExperiment",
    "flocking": "nerd_herd_ros.experiments.flocking:FlockingExperiment",
    "foraging": "nerd_herd_ros.experiments.foraging:ForagingExperiment",
    "docking": "nerd_herd_ros.experiments.docking:DockingExperiment",
    "learning": "nerd_herd_ros.experiments.learning:LearningExperiment",
    "density": "nerd_herd_ros.experiments.density:DensityExperiment",
    "robustness": "nerd_herd_ros.experiments.robustness:RobustnessExperiment",
}


def names() -> list[str]:
    """Registered experiment names, in registry order."""
    return list(EXPERIMENTS)


def get(name: str) -> Experiment:
    """A fresh instance of the experiment registered as ``name``."""
    try:
        target = EXPERIMENTS[name]
    except KeyError:
        raise ValueError(f"unknown experiment {name!r} (known: {', '.join(EXPERIMENTS)})") from None
    module, _, cls = target.partition(":")
    exp = getattr(importlib.import_module(module), cls)()
    if not isinstance(exp, Experiment) or exp.name != name:
        raise TypeError(f"{target} is not an Experiment named {name!r}")
    return exp
