"""SIGTERM during ``nerd_herd experiment`` unwinds like Ctrl-C: no hidden partial directory is left."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("jobs", [1, 2])
def test_sigterm_during_a_run_leaves_no_partial_directory(tmp_path: Path, jobs: int) -> None:
    out = tmp_path / "out"
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.Popen(
        [sys.executable, "-m", "nerd_herd_ros.cli", "experiment", "following", "--out", str(out), "--trials", "50",
         "--duration", "300", "--jobs", str(jobs), "--quiet"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    try:
        deadline = time.monotonic() + 60.0
        while not list(out.glob(".following.partial-*")):  # the run has started writing
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "the run never started"
            time.sleep(0.05)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 143, err
    assert "nerd_herd experiment: terminated" in err and "Traceback" not in err
    assert list(out.iterdir()) == [] if out.exists() else True  # no partial, no half-written result
