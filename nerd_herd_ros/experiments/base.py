"""The experiment interface: what one reproducible thesis experiment provides to the runner.

An experiment is a class with

* ``name`` (the ``nerd_herd experiment <name>`` argument), ``title`` and
  ``claim`` -- what the thesis found, in a sentence or two, with its figure or
  table;
* ``protocol`` -- the default :class:`Protocol` (trials per cell, robots,
  sim-seconds per trial, experiment-specific ``options`` that ``--set
  key=value`` may override), following the thesis;
* :meth:`Experiment.cells` -- the conditions compared (one ``dict`` each, e.g.
  ``{"strategy": "progress"}``); every cell runs ``protocol.trials`` trials
  unless it says ``"trials": k`` itself;
* :meth:`Experiment.trial` -- one headless, seeded trial of one cell
  returning its metrics.  Metrics describing the world must come from the
  simulator's ground truth (:meth:`Simulator.ground_truth`), never from what
  the controllers believe.  Scalar values go to ``results.csv``; lists and
  dicts (per-robot or per-condition detail) go to ``trials.jsonl``;
* :meth:`Experiment.analyse` -- all rows in, an :class:`Analysis` out: the
  headline figures (``summary.json``), a verdict, the figures it wrote and the
  markdown body of its report section.

Trials run in worker processes, so an experiment must be importable at module
level and picklable (plain attributes only); :meth:`trial` must depend only on
``(config, seed)``.  Adding one to ``nerd_herd experiment`` is one line in
:mod:`nerd_herd_ros.experiments.registry`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

#: Verdict words used in sections and REPORT.md.
REPRODUCED = "reproduced"
PARTLY = "partly reproduced"
DIFFERS = "differs"

#: Placeholder in :attr:`Analysis.section` for the folder of the experiment's figures; the runner
#: replaces it with ``""`` in ``section.md`` and with ``"<name>/"`` in ``REPORT.md``.
FIGDIR = "{figdir}"


@dataclass
class Protocol:
    """How many trials of what an experiment runs (the thesis's protocol by default)."""

    trials: int  #: trials per cell (thesis: at least 20 per condition)
    robots: int  #: robots per trial (cells may override)
    duration: float  #: simulated seconds per trial
    options: dict[str, Any] = field(default_factory=dict)  #: experiment-specific, ``--set key=value``

    def replaced(self, trials: int | None = None, robots: int | None = None, duration: float | None = None,
                 options: Mapping[str, Any] | None = None) -> Protocol:
        """A copy with the given values overriding.

        Unknown option names are an error, and so is a value not of its default's kind
        (:func:`checked_option`); ``duration`` must be finite and positive.
        """
        opts = dict(self.options)
        for key, value in (options or {}).items():
            if key not in opts:
                known = ", ".join(sorted(opts)) or "none"
                raise ValueError(f"unknown option {key!r} (this experiment's options: {known})")
            opts[key] = checked_option(f"option {key}", value, opts[key])
        for name, value in (("trials", trials), ("robots", robots)):
            if value is not None and (isinstance(value, bool) or int(value) < 1):
                raise ValueError(f"{name} must be a positive integer, got {value!r}")
        if duration is not None and not (0 < float(duration) < math.inf):
            raise ValueError(f"duration must be finite positive seconds, got {duration!r}")
        return dataclasses.replace(
            self,
            trials=self.trials if trials is None else int(trials),
            robots=self.robots if robots is None else int(robots),
            duration=self.duration if duration is None else float(duration),
            options=opts,
        )

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def checked_option(path: str, value: Any, default: Any) -> Any:
    """``value`` checked against the kind of ``default`` (raises ValueError naming ``path``).

    A bool stands only for a bool; a number for a number (an integer option takes an
    integral value), finite; a string for a string; a list for a list whose items are of
    the kind of the default's first item; a mapping for a mapping whose values are of the
    kind of the default's value of the same key.  Numbers anywhere must be finite.
    """
    from nerd_herd_ros.params import convert_value

    if default is None:
        return _finite(path, value)
    if isinstance(default, (bool, int, float, str)):  # ConfigError is a ValueError
        return convert_value(path, value, type(default), {})
    if isinstance(default, (list, tuple)):
        if not isinstance(value, (list, tuple)):
            raise ValueError(f"{path}: expected a list like {list(default)!r}, got {value!r}")
        item = default[0] if default else None
        return [checked_option(f"{path}[{k}]", v, item) for k, v in enumerate(value)]
    if isinstance(default, Mapping):
        if not isinstance(value, Mapping):
            raise ValueError(f"{path}: expected a mapping like {dict(default)!r}, got {value!r}")
        return {k: checked_option(f"{path}.{k}", v, default.get(k)) for k, v in value.items()}
    return _finite(path, value)


def _finite(path: str, value: Any) -> Any:
    """``value`` unchanged if no float in it is NaN or infinite."""
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"{path}: expected a finite number, got {value!r}")
    if isinstance(value, (list, tuple)):
        for k, v in enumerate(value):
            _finite(f"{path}[{k}]", v)
    elif isinstance(value, Mapping):
        for k, v in value.items():
            _finite(f"{path}.{k}", v)
    return value


@dataclass
class Analysis:
    """What :meth:`Experiment.analyse` returns."""

    headline: dict[str, Any]  #: the headline figures (summary.json)
    verdict: str  #: REPRODUCED, PARTLY or DIFFERS
    section: str  #: markdown body: measured result with its spread, why the verdict (may use FIGDIR)
    figures: list[str] = field(default_factory=list)  #: file names written into the output folder
    printed: str = ""  #: plain-text result table printed on stdout
    files: list[str] = field(default_factory=list)  #: further files written (tables, ...)


class Experiment:
    """Base class of a thesis experiment (see the module docstring)."""

    name: str = ""
    title: str = ""
    claim: str = ""
    protocol: Protocol = Protocol(trials=20, robots=4, duration=900.0)

    def cells(self, protocol: Protocol) -> list[dict[str, Any]]:
        """The compared conditions; default: one cell."""
        return [{}]

    def trial(self, config: dict[str, Any], seed: int) -> dict[str, Any]:
        """Run one seeded trial of ``config`` (cell values, ``robots``, ``duration`` and the options)."""
        raise NotImplementedError

    def analyse(self, rows: list[dict[str, Any]], protocol: Protocol, out_dir: Path) -> Analysis:
        """Turn all trials' rows (config + metrics, including the detail values) into the result."""
        raise NotImplementedError
