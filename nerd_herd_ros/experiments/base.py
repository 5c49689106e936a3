"""The experiment interface: what one reproducible thesis experiment provides to the runner.

An experiment is a class with

* ``name`` (the ``nerd_herd experiment <name>`` argument), ``title`` and
  ``claim`` -- what the thesis found, in a sentence or two, with its figure or
  table;
* ``protocol`` -- the default :class:`Protocol` (trials per cell, robots,
  sim-seconds per trial, experiment-specific ``options`` that ``--set
  key=value`` may override), following the thesis;
* ``option_ranges`` -- the allowed values of every option (a :class:`Range`
  each, or for a mapping option one per key), declared next to the defaults;
  the runner refuses a value outside them before any trial runs
  (:func:`check_ranges`), and ``nerd_herd experiment list`` shows them;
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


@dataclass(frozen=True)
class Range:
    """The allowed values of an experiment option: a number's interval, a string's choices.

    For a list option it applies to every item (and ``length``, if given, is the
    item count); for a mapping option to every value.  ``note`` alone (no bounds,
    no choices) checks nothing: the option is validated elsewhere (a nested
    config built at trial start, a bool already checked for its type).
    """

    low: float | None = None
    high: float | None = None
    low_open: bool = False  #: ``low`` itself is excluded (``> low``)
    high_open: bool = False  #: ``high`` itself is excluded (``< high``)
    choices: tuple[str, ...] = ()
    length: int | None = None  #: a list option: exactly this many items
    unit: str = ""  #: shown after the bounds (``"m"``, ``"s"``)
    note: str = ""  #: shown instead of the bounds when there are none

    def __str__(self) -> str:
        if self.choices:
            text = "one of " + ", ".join(self.choices)
        elif self.low is not None and self.high is not None:
            text = f"in {'(' if self.low_open else '['}{self.low:g}, {self.high:g}{')' if self.high_open else ']'}"
        elif self.low is not None:
            text = f"{'>' if self.low_open else '>='} {self.low:g}"
        elif self.high is not None:
            text = f"{'<' if self.high_open else '<='} {self.high:g}"
        else:
            return self.note or "any"
        if self.unit:
            text += f" {self.unit}"
        if self.length is not None:
            text = f"{self.length} items, each {text}"
        return text

    def check(self, path: str, value: Any) -> None:
        """Raise ValueError naming ``path``, ``value`` and this range if ``value`` (or an item of it) is outside."""
        if isinstance(value, (list, tuple)):
            if self.length is not None and len(value) != self.length:
                n = len(value)
                raise ValueError(f"{path}: {list(value)!r} has {n} item{'' if n == 1 else 's'} (allowed: {self})")
            each = dataclasses.replace(self, length=None)
            for k, item in enumerate(value):
                each.check(f"{path}[{k}]", item)
            return
        if isinstance(value, Mapping):
            for k, item in value.items():
                self.check(f"{path}.{k}", item)
            return
        if self.choices:
            if value not in self.choices:
                raise ValueError(f"{path}: {value!r} is not allowed (allowed: {self})")
            return
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return  # not a number: its type was checked against the default's (checked_option)
        low, high = self.low, self.high
        if ((low is not None and (value <= low if self.low_open else value < low))
                or (high is not None and (value >= high if self.high_open else value > high))):
            raise ValueError(f"{path}: {value!r} is outside the allowed range ({self})")


#: What an experiment declares per option: one :class:`Range`, or for a mapping option one per key.
OptionRange = Range | Mapping[str, Range]


def positive(unit: str = "") -> Range:
    """``> 0`` (lengths, durations, rates)."""
    return Range(low=0.0, low_open=True, unit=unit)


def at_least(low: float, unit: str = "") -> Range:
    """``>= low`` (counts: 1, or 0 where none makes sense)."""
    return Range(low=low, unit=unit)


def between(low: float, high: float, unit: str = "") -> Range:
    """``[low, high]`` (probabilities: ``between(0, 1)``)."""
    return Range(low=low, high=high, unit=unit)


def one_of(*choices: str) -> Range:
    """A string option's choices."""
    return Range(choices=tuple(choices))


def unchecked(note: str) -> Range:
    """No range here; ``note`` says where the option is validated."""
    return Range(note=note)


#: The side of a square arena (or a rectangle's width / height): the simulator's ArenaConfig limits.
ARENA_SIDE = between(1.0, 500.0, "m")


def check_ranges(options: Mapping[str, Any], ranges: Mapping[str, OptionRange]) -> None:
    """Every option of ``options`` within its declared range (ValueError naming ``option KEY`` otherwise).

    Options without a declared range are not checked here (every registered experiment declares
    one for each of its options; a test holds them to it).
    """
    for key, value in options.items():
        spec = ranges.get(key)
        if spec is None:
            continue
        if isinstance(spec, Range):
            spec.check(f"option {key}", value)
            continue
        for sub, item in value.items():
            if sub not in spec:
                raise ValueError(f"option {key}.{sub}: unknown key (known: {', '.join(spec)})")
            spec[sub].check(f"option {key}.{sub}", item)


def describe_range(spec: OptionRange, default: Any = None) -> str:
    """One option's allowed values as text (``> 0 m``; a list option ``each >= 1``; a mapping option
    ``{key: range, ...}``)."""
    if not isinstance(spec, Range):
        return "{" + ", ".join(f"{k}: {describe_range(v, default.get(k) if isinstance(default, Mapping) else None)}"
                               for k, v in spec.items()) + "}"
    text = str(spec)
    if isinstance(default, (list, tuple)) and spec.length is None and (spec.choices or spec.low is not None
                                                                         or spec.high is not None):
        text = f"each {text}"
    return text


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
    #: The allowed values of every option of ``protocol`` (see :func:`check_ranges`).
    option_ranges: Mapping[str, OptionRange] = {}

    def cells(self, protocol: Protocol) -> list[dict[str, Any]]:
        """The compared conditions; default: one cell."""
        return [{}]

    def trial(self, config: dict[str, Any], seed: int) -> dict[str, Any]:
        """Run one seeded trial of ``config`` (cell values, ``robots``, ``duration`` and the options)."""
        raise NotImplementedError

    def analyse(self, rows: list[dict[str, Any]], protocol: Protocol, out_dir: Path) -> Analysis:
        """Turn all trials' rows (config + metrics, including the detail values) into the result."""
        raise NotImplementedError
