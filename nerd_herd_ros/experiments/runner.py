"""Running an experiment: seeded trials spread over worker processes, results and report files.

``run(experiment, out=..., seed=..., jobs=..., trials=..., robots=..., duration=..., options=...)``

1. derives the protocol (the experiment's defaults with the overrides);
2. enumerates the tasks, one per (cell, trial), each with its own seed from
   one ``SeedSequence(seed, spawn_key=(cell, trial))`` -- so a trial's
   result depends only on the seed, its cell and its number, never on how
   many workers ran or in which order they finished;
3. runs them in a ``ProcessPoolExecutor`` with ``jobs`` workers (``jobs 1``:
   in this process), with a progress bar on stderr;
4. writes under ``out/<name>/``: ``results.csv`` (one row per trial: cell,
   trial, seed, the config used and every scalar metric), ``trials.jsonl``
   (the same rows with the non-scalar detail), ``config.json`` (protocol,
   seed, cells), whatever figures and tables :meth:`Experiment.analyse`
   writes, ``section.md`` and ``summary.json`` (headline figures, verdict,
   timing).  A run whose trials or analysis fail leaves a finished
   ``out/<name>/`` as it was; if the trials finished but the analysis
   failed, they are kept in ``out/<name>.unanalysed`` (for ``--reanalyse``).

:func:`run_many` runs several experiments and writes ``out/REPORT.md``;
:func:`refresh_report` rebuilds an existing ``out/REPORT.md`` from its
experiments' directories after one of them was run (or reanalysed) alone.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import csv
import json
import math
import multiprocessing
import os
import re
import shutil
import signal
import sys
import threading
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from nerd_herd_ros.params import ConfigError

from .base import FIGDIR, Analysis, Experiment, Protocol, check_ranges
from .progress import ProgressBar, clock

DEFAULT_JOBS = 2
#: Row key of a trial's wall-clock seconds: given to ``analyse``, kept out of results.csv and trials.jsonl
#: (which depend on the seed alone).
WALL = "_wall_s"
CPU = "_cpu_s"  #: the same for the trial's CPU seconds (less sensitive to other load on the machine)
_SCALAR = (bool, int, float, str, type(None), np.bool_, np.integer, np.floating)


def trial_seed(seed: int, cell: int, trial: int) -> int:
    """The seed of trial ``trial`` of cell ``cell`` in a run seeded ``seed`` (a 63-bit integer)."""
    ss = np.random.SeedSequence(int(seed), spawn_key=(int(cell), int(trial)))
    return int(ss.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))


@dataclass
class Task:
    cell: int
    trial: int
    seed: int
    config: dict[str, Any]


@dataclass
class RunResult:
    """What one experiment run produced."""

    name: str
    out_dir: Path
    protocol: Protocol
    rows: list[dict[str, Any]]
    analysis: Analysis
    elapsed: float  #: wall-clock seconds, trials and analysis
    trials_elapsed: float  #: wall-clock seconds of the trials alone
    jobs: int
    section: str = ""  #: the full markdown section (heading, claim, body, verdict)
    files: list[str] = field(default_factory=list)


def tasks_for(experiment: Experiment, protocol: Protocol, seed: int) -> list[Task]:
    """Every (cell, trial) of the protocol with its config and seed."""
    out: list[Task] = []
    for c, cell in enumerate(experiment.cells(protocol)):
        cell = dict(cell)
        trials = int(cell.pop("trials", protocol.trials))
        config = {"robots": protocol.robots, "duration": protocol.duration, **protocol.options, **cell}
        for k in range(trials):
            out.append(Task(c, k, trial_seed(seed, c, k), dict(config)))
    return out


def check(experiment: Experiment, seed: int = 0, trials: int | None = None, robots: int | None = None,
          duration: float | None = None, options: Mapping[str, Any] | None = None) -> tuple[Protocol, list[Task]]:
    """The protocol and tasks of a run, or a ValueError naming the bad override (before any trial runs).

    Overrides are checked for their kind (:meth:`Protocol.replaced`), then every option against
    the experiment's declared ranges (:func:`~.base.check_ranges`), then by the experiment's cells.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    try:
        protocol = experiment.protocol.replaced(trials, robots, duration, options)
        check_ranges(protocol.options, experiment.option_ranges)
    except ValueError as exc:
        raise ValueError(f"{experiment.name}: {exc}") from exc
    try:
        tasks = tasks_for(experiment, protocol, seed)
    except (ValueError, TypeError, KeyError, IndexError) as exc:
        given = ", ".join(f"{k}={v!r}" for k, v in (options or {}).items())
        raise ValueError(f"{experiment.name}: no protocol for these overrides"
                         + (f" (options {given})" if given else "") + f": {exc}") from exc
    if not tasks:
        raise ValueError(f"{experiment.name}: the overrides leave no trial to run")
    return protocol, tasks


def _run_task(experiment: Experiment, task: Task) -> tuple[int, int, dict[str, Any], tuple[float, float]]:
    start = time.perf_counter()
    cpu = time.process_time()
    try:
        metrics = experiment.trial(dict(task.config), task.seed)
    except ConfigError as exc:  # an option the trial's world or controllers refuse: a user error, not a crash
        raise ConfigError(f"{experiment.name}: trial {task.trial} of cell {task.cell} refused its configuration "
                          f"(check the --set options): {exc}") from exc
    except Exception as exc:  # name the trial: the traceback alone does not say which one failed
        raise RuntimeError(f"{experiment.name}: trial {task.trial} of cell {task.cell} "
                           f"(config {task.config}, seed {task.seed}) failed: {exc!r}") from exc
    return task.cell, task.trial, metrics, (time.perf_counter() - start, time.process_time() - cpu)


def _is_scalar(value: Any) -> bool:
    return isinstance(value, _SCALAR)


def _plain(value: Any) -> Any:
    """JSON-serialisable copy (numpy scalars and arrays to Python, non-finite floats to None)."""
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, (np.floating, float)):
        f = float(value)
        return f if math.isfinite(f) else None
    return value


def _csv_value(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    if isinstance(value, (float, np.floating)):
        return repr(float(value))  # shortest round-trip text: deterministic
    return str(value)


def write_rows(rows: Sequence[Mapping[str, Any]], out_dir: Path) -> list[str]:
    """``results.csv`` (scalar columns) and ``trials.jsonl`` (everything); returns the file names."""
    rows = [{k: v for k, v in row.items() if not k.startswith("_")} for row in rows]
    columns: list[str] = []
    for row in rows:
        for key, value in row.items():
            if key not in columns and _is_scalar(value):
                columns.append(key)
    with open(out_dir / "results.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(columns)
        for row in rows:
            w.writerow([_csv_value(row.get(k)) if _is_scalar(row.get(k)) else "" for k in columns])
    with open(out_dir / "trials.jsonl", "w") as fh:
        for row in rows:
            fh.write(json.dumps(_plain(row), sort_keys=False, allow_nan=False) + "\n")
    return ["results.csv", "trials.jsonl"]


def write_timing(rows: Sequence[Mapping[str, Any]], out_dir: Path) -> str:
    """``timing.csv``: wall-clock and CPU seconds per trial (apart from the seed-determined results)."""
    with open(out_dir / "timing.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["cell", "trial", "wall_s", "cpu_s"])
        for row in rows:
            w.writerow([row["cell"], row["trial"], row.get(WALL, ""), row.get(CPU, "")])
    return "timing.csv"


class ResultsError(ValueError):
    """A results directory is missing, damaged or inconsistent (the message names the file and line)."""


def _read_text(path: Path) -> str:
    """A finished run's file, or a :class:`ResultsError` naming it."""
    if not path.is_file():
        raise ResultsError(f"{path}: missing (not the directory of a finished run?)")
    try:
        return path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise ResultsError(f"{path}: cannot read ({exc})") from exc


def _read_json(path: Path) -> Any:
    text = _read_text(path)
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise ResultsError(f"{path}:{exc.lineno}: not valid JSON ({exc.msg})") from exc


def load_rows(out_dir: Path) -> list[dict[str, Any]]:
    """The rows of a finished run (``trials.jsonl``, with ``timing.csv`` merged back in if present).

    Raises :class:`ResultsError` naming the file and line of a damaged row.
    """
    path = out_dir / "trials.jsonl"
    text = _read_text(path)
    rows: list[dict[str, Any]] = []
    seen: set[tuple[int, int]] = set()
    for lineno, line in enumerate(text.splitlines(), 1):
        if not line.strip():
            continue
        try:
            row = json.loads(line)
        except json.JSONDecodeError as exc:
            raise ResultsError(f"{path}:{lineno}: not a JSON row ({exc.msg}; cut short?)") from exc
        if not isinstance(row, dict) or not all(isinstance(row.get(k), int) for k in ("cell", "trial")):
            raise ResultsError(f"{path}:{lineno}: not a trial row (a JSON object with integer cell and trial)")
        key = (row["cell"], row["trial"])
        if key in seen:
            raise ResultsError(f"{path}:{lineno}: trial {key[1]} of cell {key[0]} appears twice")
        seen.add(key)
        rows.append(row)
    timing = out_dir / "timing.csv"
    if timing.is_file():
        times: dict[tuple[int, int], dict[str, str]] = {}
        try:
            with open(timing, newline="") as fh:
                reader = csv.DictReader(fh)
                for r in reader:
                    try:
                        times[(int(r["cell"]), int(r["trial"]))] = r
                        if r["wall_s"] != "":
                            float(r["wall_s"]), float(r["cpu_s"] or 0.0)
                    except (KeyError, TypeError, ValueError) as exc:
                        raise ResultsError(f"{timing}:{reader.line_num}: not a timing row "
                                           f"(cell,trial,wall_s,cpu_s): {exc}") from exc
        except (OSError, UnicodeDecodeError, csv.Error) as exc:
            raise ResultsError(f"{timing}: cannot read ({exc})") from exc
        for row in rows:
            t = times.get((int(row["cell"]), int(row["trial"])))
            if t is not None and t["wall_s"] != "":
                row[WALL], row[CPU] = float(t["wall_s"]), float(t["cpu_s"] or 0.0)
    return rows


def write_json(path: Path, data: Any) -> None:
    path.write_text(json.dumps(_plain(data), indent=2, allow_nan=False) + "\n")


class Terminated(KeyboardInterrupt):
    """A stop was requested (SIGTERM, :func:`request_stop`): unwinds like Ctrl-C, exit status 143."""

    exit_code = 143


class WorkerDied(RuntimeError):
    """A trial worker process ended without a result (killed from outside, out of memory)."""


_STOP = threading.Event()
_WAITING_ON_POOL = threading.Event()  # execute() runs the trials in worker processes (not in this thread)


def request_stop(now: bool = True) -> None:
    """Ask the running :func:`execute` to stop: at once if a trial runs in this thread, else within 0.25 s.

    Meant for a signal handler.  While the trials run in worker processes the handler only sets a
    flag the waiting loop checks: an exception raised inside the executor's machinery (its locks, a
    fork) could be swallowed or leave it unable to shut down.  ``now=False`` only sets the flag (the
    next trial does not start; the caller raises later).
    """
    _STOP.set()
    if now and not _WAITING_ON_POOL.is_set():
        raise Terminated()


def clear_stop() -> None:
    _STOP.clear()


def _check_stop() -> None:
    if _STOP.is_set():
        raise Terminated()


#: Seconds a worker is given to die after SIGTERM before it is killed; and for the pool's manager thread to end.
WORKER_GRACE = 5.0


def _worker_init() -> None:
    """Trial workers ignore SIGINT and die at once of SIGTERM, with no Python handler of either.

    Ctrl-C at a terminal reaches the whole process group, and only the parent decides what stops (a
    KeyboardInterrupt inside a worker would break the pool's queues); SIGTERM (the parent's stop, or the
    group's) kills a worker even inside a long C call, such as numba compiling a kernel.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _pool(jobs: int) -> cf.ProcessPoolExecutor:
    # fork where the platform has it: workers start at once and experiments defined in a script
    # (no ``if __name__ == "__main__"`` guard) work; spawn elsewhere
    method = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
    return cf.ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context(method),
                                  initializer=_worker_init)


@contextlib.contextmanager
def sigint_ignored() -> Iterator[None]:
    """Ignore SIGINT while the body runs (in the main thread; elsewhere signals cannot be set): a clean-up
    that a second Ctrl-C interrupted left worker processes or a partial directory behind."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _stop_pool(pool: cf.ProcessPoolExecutor) -> None:
    """Stop a pool whose run is abandoned: cancel what has not started, end the workers, reap them.

    ``shutdown(wait=True)`` would wait for the running trials; interrupted there by a second Ctrl-C, it
    left the workers without their sentinels and the interpreter's exit hook waited for them forever.
    """
    with sigint_ignored():
        procs = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for proc in procs:
            with contextlib.suppress(Exception):
                proc.terminate()
        for proc in procs:
            with contextlib.suppress(Exception):
                proc.join(WORKER_GRACE)
                if proc.is_alive():
                    proc.kill()
                    proc.join(WORKER_GRACE)
        manager = getattr(pool, "_executor_manager_thread", None)
        if manager is not None:
            manager.join(WORKER_GRACE)


def _result(fut: cf.Future) -> tuple[int, int, dict[str, Any], tuple[float, float]]:
    """A finished trial's result; a pool broken by a stop is the stop, one broken otherwise a one-line error."""
    try:
        return fut.result()
    except cf.BrokenExecutor as exc:
        # SIGTERM to the process group kills the workers too, maybe before this process's handler has run
        if _STOP.wait(0.5):
            raise Terminated() from None
        raise WorkerDied("a trial worker process died abruptly (killed, or out of memory?); no results were "
                         "kept") from exc


def execute(experiment: Experiment, tasks: Sequence[Task], jobs: int = DEFAULT_JOBS,
            progress: bool = True) -> tuple[list[dict[str, Any]], float]:
    """Run ``tasks``; rows in (cell, trial) order and the wall-clock seconds the trials took."""
    start = time.perf_counter()
    bar = ProgressBar(len(tasks), label=experiment.name, enabled=progress)
    results: dict[tuple[int, int], tuple[dict[str, Any], tuple[float, float]]] = {}
    jobs = max(1, min(int(jobs), len(tasks) or 1))
    try:
        if jobs == 1:
            for task in tasks:
                _check_stop()
                c, k, metrics, dt = _run_task(experiment, task)
                results[(c, k)] = (metrics, dt)
                bar.advance()
        else:
            _WAITING_ON_POOL.set()  # from before the workers fork (a signal during a fork must not raise)
            pool = _pool(jobs)
            try:
                futures = [pool.submit(_run_task, experiment, task) for task in tasks]
                pending = set(futures)
                while pending:
                    _check_stop()
                    done, pending = cf.wait(pending, timeout=0.25, return_when=cf.FIRST_COMPLETED)
                    for fut in done:
                        c, k, metrics, dt = _result(fut)
                        results[(c, k)] = (metrics, dt)
                        bar.advance()
            except BaseException:
                _stop_pool(pool)
                raise
            pool.shutdown(wait=True)
    finally:
        _WAITING_ON_POOL.clear()
        bar.close()
    rows = []
    for task in tasks:
        metrics, (wall, cpu) = results[(task.cell, task.trial)]
        clash = set(metrics) & ({"cell", "trial", "seed"} | set(task.config))
        if clash:
            raise ValueError(f"{experiment.name}: metrics reuse config column names {sorted(clash)}")
        rows.append({"cell": task.cell, "trial": task.trial, "seed": task.seed, **task.config, **metrics,
                     WALL: round(wall, 3), CPU: round(cpu, 3)})
    return rows, time.perf_counter() - start


def _cell_times(rows: Sequence[Mapping[str, Any]], key: str = WALL) -> dict[str, float]:
    out: dict[str, float] = {}
    for row in rows:
        cell = str(row["cell"])
        out[cell] = round(out.get(cell, 0.0) + float(row.get(key, 0.0)), 2)
    return out


def section_markdown(experiment: Experiment, protocol: Protocol, analysis: Analysis, seed: int,
                     trials_elapsed: float, jobs: int, n_trials: int,
                     rows: Sequence[Mapping[str, Any]] = ()) -> str:
    """The experiment's report section: heading, thesis claim, protocol and time, body, verdict.

    Where the cells set the group size (``rows`` have a ``robots`` column that varies), the protocol line
    names the sizes run: ``--robots`` then only capped them.
    """
    opts = ", ".join(f"{k} {v}" for k, v in protocol.options.items())
    sizes = sorted({int(r["robots"]) for r in rows if "robots" in r})
    if len(sizes) > 1:
        robots = f"{', '.join(map(str, sizes[:-1]))} or {sizes[-1]} robots (by cell; at most {protocol.robots})"
    else:
        robots = f"{sizes[0] if sizes else protocol.robots} robots"
    lines = [
        f"## {experiment.name}: {experiment.title}",
        "",
        f"**Thesis.** {experiment.claim}",
        "",
        f"**Protocol.** {n_trials} trials ({protocol.trials} per cell), {robots}, "
        f"{protocol.duration:g} simulated s per trial" + (f"; options: {opts}" if opts else "") + f"; seed {seed}. "
        f"Wall-clock time of the trials: {trials_elapsed:.1f} s with {jobs} worker(s).",
        "",
        analysis.section.rstrip(),
        "",
        f"**Verdict: {analysis.verdict}.**",
        "",
    ]
    return "\n".join(lines)


def run(experiment: Experiment, out: str | Path = "results", seed: int = 0, jobs: int = DEFAULT_JOBS,
        trials: int | None = None, robots: int | None = None, duration: float | None = None,
        options: Mapping[str, Any] | None = None, progress: bool = True, echo: bool = True) -> RunResult:
    """Run one experiment and write its files under ``out/<name>/`` (see the module docstring)."""
    start = time.perf_counter()
    protocol, tasks = check(experiment, seed, trials, robots, duration, options)
    out_dir = Path(out) / experiment.name
    # Write into a sibling directory and put it in place only once the trials and the analysis
    # succeeded: a failing rerun must not leave a finished OUT/<name>/ half rewritten.
    work = Path(out) / f".{experiment.name}.partial-{os.getpid()}"
    if work.exists():
        shutil.rmtree(work)
    work.mkdir(parents=True)
    used_jobs = max(1, min(int(jobs), len(tasks) or 1))
    rows_written = False
    try:
        write_json(work / "config.json", {
            "experiment": experiment.name,
            "title": experiment.title,
            "seed": int(seed),
            "protocol": protocol.as_dict(),
            "cells": experiment.cells(protocol),
            "trials": len(tasks),
            "command": " ".join(sys.argv) if sys.argv and sys.argv[0] else "",
        })
        rows, trials_elapsed = execute(experiment, tasks, jobs=jobs, progress=progress)
        files = write_rows(rows, work) + [write_timing(rows, work)]
        rows_written = True
        analysis, section = _finish(experiment, protocol, rows, seed, work, trials_elapsed, used_jobs, start)
        _replace_dir(work, out_dir)
    except BaseException as exc:
        with sigint_ignored():  # a second Ctrl-C must not leave the partial directory behind
            if rows_written and work.is_dir():  # the trials finished: keep them for --reanalyse, never delete
                kept = _keep_unanalysed(work, out_dir)
                what = "was interrupted" if isinstance(exc, KeyboardInterrupt) else "failed"
                print(f"nerd_herd experiment: the analysis of {experiment.name} {what}; its {len(tasks)} trials' "
                      f"results are kept in {kept} (move it to {out_dir} and run `nerd_herd experiment "
                      f"{experiment.name} --reanalyse --out {out}` once the cause is fixed)", file=sys.stderr)
            else:
                shutil.rmtree(work, ignore_errors=True)
        raise
    elapsed = time.perf_counter() - start
    files += ["config.json", "section.md", "summary.json", *analysis.figures, *analysis.files]
    if echo:
        if analysis.printed:
            print(analysis.printed.rstrip())
        print(f"{experiment.name}: {analysis.verdict}; {len(tasks)} trials in {clock(trials_elapsed)} "
              f"({trials_elapsed:.1f} s, {used_jobs} workers), total {elapsed:.1f} s; files in {out_dir}")
    return RunResult(experiment.name, out_dir, protocol, rows, analysis, elapsed, trials_elapsed, used_jobs,
                     section, files)


def _keep_unanalysed(work: Path, target: Path) -> Path:
    """Rename ``work`` (finished trials, failed analysis) to ``<target>.unanalysed[-k]`` beside ``target``."""
    kept = target.with_name(f"{target.name}.unanalysed")
    k = 1
    while kept.exists():
        k += 1
        kept = target.with_name(f"{target.name}.unanalysed-{k}")
    os.rename(work, kept)
    return kept


def _replace_dir(new: Path, target: Path) -> None:
    """Put directory ``new`` in the place of ``target`` (which may exist): renames, so never half of each."""
    if not target.exists():
        os.rename(new, target)
        return
    old = target.with_name(f".{target.name}.old-{os.getpid()}")
    if old.exists():
        shutil.rmtree(old)
    os.rename(target, old)
    try:
        os.rename(new, target)
    except BaseException:
        os.rename(old, target)
        raise
    shutil.rmtree(old, ignore_errors=True)


def _finish(experiment: Experiment, protocol: Protocol, rows: list[dict[str, Any]], seed: int, out_dir: Path,
            trials_elapsed: float, jobs: int, start: float, total: float | None = None) -> tuple[Analysis, str]:
    """Analyse the rows and write section.md and summary.json (``total``: the run's seconds, default: since start)."""
    analysis = experiment.analyse(rows, protocol, out_dir)
    section = section_markdown(experiment, protocol, analysis, seed, trials_elapsed, jobs, len(rows), rows)
    (out_dir / "section.md").write_text(section.replace(FIGDIR, ""))
    write_json(out_dir / "summary.json", {
        "experiment": experiment.name,
        "verdict": analysis.verdict,
        "headline": analysis.headline,
        "protocol": protocol.as_dict(),
        "seed": int(seed),
        "timing": {"trials_s": round(trials_elapsed, 2),
                   "total_s": round(time.perf_counter() - start if total is None else total, 2),
                   "jobs": jobs, "cpu_count": os.cpu_count(), "trial_wall_s_per_cell": _cell_times(rows, WALL),
                   "trial_cpu_s_per_cell": _cell_times(rows, CPU)},
    })
    return analysis, section


def reanalyse(experiment: Experiment, out: str | Path = "results", echo: bool = True) -> RunResult:
    """Redo the analysis of a finished run from its files (no trial is rerun): section, summary, figures."""
    start = time.perf_counter()
    out_dir = Path(out) / experiment.name
    if not out_dir.is_dir():
        raise ResultsError(f"{out_dir}: no results directory (run `nerd_herd experiment {experiment.name}` first)")
    config = _read_json(out_dir / "config.json")
    try:
        p = config["protocol"]
        protocol = Protocol(int(p["trials"]), int(p["robots"]), float(p["duration"]), dict(p["options"]))
        seed, expected = int(config["seed"]), int(config["trials"])
    except (KeyError, TypeError, ValueError) as exc:
        raise ResultsError(f"{out_dir / 'config.json'}: not a run's config (protocol, seed, trials): {exc!r}") from exc
    if config.get("experiment", experiment.name) != experiment.name:
        raise ResultsError(f"{out_dir / 'config.json'}: a run of {config['experiment']!r}, not {experiment.name!r}")
    rows = load_rows(out_dir)
    if len(rows) != expected:
        raise ResultsError(f"{out_dir / 'trials.jsonl'}: {len(rows)} trial rows but config.json says {expected} "
                           "trials (rows lost or the run incomplete): rerun the experiment")
    old = out_dir / "summary.json"
    summary = _read_json(old) if old.is_file() else {}
    timing = summary.get("timing", {}) if isinstance(summary, dict) else None
    try:
        if not isinstance(timing, dict):
            raise TypeError("no timing mapping")
        trials_elapsed = float(timing.get("trials_s", sum(float(r.get(WALL, 0.0)) for r in rows)))
        jobs = int(timing.get("jobs", 1))
        total = float(timing["total_s"]) if "total_s" in timing else None
    except (TypeError, ValueError) as exc:
        raise ResultsError(f"{old}: not a run's summary (timing.trials_s, jobs, total_s): {exc}") from exc
    try:
        analysis, section = _finish(experiment, protocol, rows, seed, out_dir, trials_elapsed, jobs, start, total)
    except (KeyError, IndexError, TypeError, ValueError) as exc:  # rows or options the analysis cannot read
        raise ResultsError(f"{out_dir}: its trials.jsonl or config.json do not fit the {experiment.name} analysis "
                           f"({type(exc).__name__}: {exc}): damaged or edited files, or a run of another version "
                           "of the experiment; rerun it") from exc
    if echo and analysis.printed:
        print(analysis.printed.rstrip())
        print(f"{experiment.name}: {analysis.verdict} (reanalysed {len(rows)} trials in {out_dir})")
    return RunResult(experiment.name, out_dir, protocol, rows, analysis, time.perf_counter() - start,
                     trials_elapsed, jobs, section, [])


@dataclass(frozen=True)
class ReportEntry:
    """What REPORT.md shows of one experiment: its index row and its section."""

    name: str
    verdict: str
    trials: int
    trials_elapsed: float  #: wall-clock seconds of the trials
    jobs: int
    section: str  #: the section markdown, links to the experiment's own files marked with FIGDIR

    @classmethod
    def of(cls, r: RunResult) -> ReportEntry:
        return cls(r.name, r.analysis.verdict, len(r.rows), r.trials_elapsed, r.jobs, r.section)

    @classmethod
    def load(cls, out_dir: Path) -> ReportEntry:
        """The entry of the finished run in ``out_dir`` (its section.md, summary.json and config.json).

        ``section.md`` links the run's files by bare names (FIGDIR replaced by
        ``""``); every such link gets its FIGDIR marker back.
        """
        summary, config = _read_json(out_dir / "summary.json"), _read_json(out_dir / "config.json")
        text = _read_text(out_dir / "section.md")
        try:
            timing = summary["timing"]
            entry = cls(out_dir.name, str(summary["verdict"]), int(config["trials"]), float(timing["trials_s"]),
                        int(timing["jobs"]), _OWN_FILE_LINK.sub(rf"]({FIGDIR}\1)", text))
        except (KeyError, TypeError, ValueError) as exc:
            raise ResultsError(f"{out_dir}: not a finished run's summary.json and config.json "
                               f"(verdict, timing, trials): {exc!r}") from exc
        if summary.get("experiment", entry.name) != entry.name:
            raise ResultsError(f"{out_dir / 'summary.json'}: a run of {summary['experiment']!r}, not {entry.name!r}")
        return entry


#: A markdown link to a bare file name (no directory, scheme or anchor): in section.md, one of the run's files.
_OWN_FILE_LINK = re.compile(r"\]\(([^()\s/:#]+)\)")
#: An index row of REPORT.md: ``| [name](#name) | verdict | trials | 12.3 s (2 workers) |``.
_INDEX_ROW = re.compile(r"^\| \[([\w.-]+)\]\(#\1\) \|", re.MULTILINE)
_FULL_ROW = re.compile(r"^\| \[([\w.-]+)\]\(#\1\) \| ([^|]+?) \| (\d+) \| ([\d.]+) s \((\d+) workers\) \|$",
                       re.MULTILINE)


def _report_entries(text: str) -> dict[str, ReportEntry]:
    """The entries REPORT.md ``text`` shows, read back from its index and sections (links already resolved)."""
    out = {}
    for m in _FULL_ROW.finditer(text):
        name = m.group(1)
        anchor = f'<a id="{name}"></a>\n\n'
        start = text.find(anchor)
        if start < 0:
            continue
        start += len(anchor)
        end = text.find('\n<a id="', start)
        body = (text[start:] if end < 0 else text[start:end])[:-1]
        out[name] = ReportEntry(name, m.group(2), int(m.group(3)), float(m.group(4)), int(m.group(5)), body)
    return out


def report_markdown(results: Sequence[RunResult | ReportEntry], total: float, rebuilt: bool = False) -> str:
    """REPORT.md: a table of verdicts and times, then every experiment's section.

    ``rebuilt``: ``total`` is the sum of the experiments' own run times (see :func:`refresh_report`).
    """
    entries = [r if isinstance(r, ReportEntry) else ReportEntry.of(r) for r in results]
    lines = [
        "# Reproducing Matarić (1994): results report",
        "",
        "Generated by `nerd_herd experiment all`. Each section gives the thesis's claim, the protocol, the "
        "measured result with its spread and a verdict. Metrics of the world come from the simulator's "
        "ground truth.",
        "",
        "| experiment | verdict | trials | time |",
        "|---|---|---|---|",
    ]
    for e in entries:
        lines.append(f"| [{e.name}](#{e.name}) | {e.verdict} | {e.trials} | "
                     f"{e.trials_elapsed:.1f} s ({e.jobs} workers) |")
    if rebuilt:
        lines += ["", f"Total wall-clock time: {total:.1f} s ({clock(total)}), the sum of the experiments' trial times "
                  "(this report was rebuilt from their directories after one of them was run again alone).", ""]
    else:
        lines += ["", f"Total wall-clock time: {total:.1f} s ({clock(total)}).", ""]
    for e in entries:
        body = e.section.replace(FIGDIR, f"{e.name}/")
        lines += [f'<a id="{e.name}"></a>', "", body, ""]
    return "\n".join(lines)


def refresh_report(out: str | Path, updated: str) -> Path | None:
    """Rebuild ``out/REPORT.md`` after experiment ``updated`` was run or reanalysed on its own.

    Without this the report would keep the experiment's earlier section and
    verdict.  The report keeps the experiments it listed, in its order, each
    read back from its directory (``updated`` is added at the end if it was
    not listed).  Returns the report's path, or ``None`` when there is no
    REPORT.md, or one without an index this module wrote (left as it is, with
    a warning).  An experiment whose directory cannot be read keeps the index
    row and section the report had (a warning names the reason).
    """
    path = Path(out) / "REPORT.md"
    if not path.is_file():
        return None
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        print(f"nerd_herd experiment: {path}: cannot read ({exc}); not updated", file=sys.stderr)
        return None
    names = list(dict.fromkeys(_INDEX_ROW.findall(text)))
    if not names:
        print(f"nerd_herd experiment: {path} has no experiment index (not written by `nerd_herd experiment all`); "
              f"not updated: rerun `all` (or `all --reanalyse`) to rebuild it", file=sys.stderr)
        return None
    if updated not in names:
        names.append(updated)
    earlier = _report_entries(text)
    entries = []
    for name in names:
        try:
            entries.append(ReportEntry.load(Path(out) / name))
        except ResultsError as exc:
            if name != updated and name in earlier:  # never lose a section: keep what the report had
                entries.append(earlier[name])
                print(f"nerd_herd experiment: {path} keeps its earlier {name} section: {exc}", file=sys.stderr)
            else:
                print(f"nerd_herd experiment: {name} left out of {path}: {exc}", file=sys.stderr)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(report_markdown(entries, sum(e.trials_elapsed for e in entries), rebuilt=True))  # as all --reanalyse
    os.replace(tmp, path)
    return path


def run_many(experiments: Sequence[Experiment], out: str | Path = "results", report: bool = True,
             **kwargs: Any) -> list[RunResult]:
    """Run each experiment in turn (same overrides) and, if ``report``, write ``out/REPORT.md``."""
    start = time.perf_counter()
    results: list[RunResult] = []
    try:
        for exp in experiments:
            opts = kwargs.get("options") or {}
            own = {k: v for k, v in opts.items() if k in exp.protocol.options}
            results.append(run(exp, out=out, **{**kwargs, "options": own}))
    except BaseException:
        old = Path(out) / "REPORT.md"
        if report and results and old.is_file():  # an earlier run's report no longer matches the new directories
            stale = old.with_name("REPORT.md.stale")
            k = 1
            while stale.exists():  # an earlier stopped run's: never over it
                k += 1
                stale = old.with_name(f"REPORT.md.stale-{k}")
            os.rename(old, stale)
            print(f"nerd_herd experiment: {', '.join(r.name for r in results)} finished anew but the run stopped "
                  f"before the report; the earlier REPORT.md no longer matches them and was moved to {stale}",
                  file=sys.stderr)
        raise
    total = time.perf_counter() - start
    if report:
        Path(out).mkdir(parents=True, exist_ok=True)
        (Path(out) / "REPORT.md").write_text(report_markdown(results, total))
        print(f"all: {len(results)} experiments in {clock(total)} ({total:.1f} s); report {Path(out) / 'REPORT.md'}")
    return results
