"""``colcon build`` of this package in a scratch workspace installs what ROS expects.

Checks the ament_python contract that ``ros2 run`` / ``ros2 launch`` rely on:
the ament index marker, package.xml and config under ``share/``, the four
executables under ``lib/nerd_herd_ros/``, and that an installed executable
actually runs from the install space.  Takes ~10-20 s; skipped only when colcon
(with its ROS extension) is not installed.
"""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parent.parent
PKG = "nerd_herd_ros"
EXECUTABLES = ("sim_node", "behavior_node", "learner_node", "nerd_herd")
IGNORED_DIRS = {".git", "build", "install", "log", ".venv", ".venv312", "__pycache__", ".pytest_cache", ".ruff_cache"}


def colcon_command() -> list[str] | None:
    """How to run colcon with this interpreter, or None if it is not installed."""
    if importlib.util.find_spec("colcon_core") is None or importlib.util.find_spec("colcon_ros") is None:
        return None
    script = Path(sys.executable).parent / "colcon"
    if script.is_file() and os.access(script, os.X_OK):
        return [str(script)]
    return [sys.executable, "-m", "colcon"]


def source_files(repo: Path) -> list[Path]:
    """Files of the package: tracked plus untracked-but-not-ignored, relative to ``repo``."""
    git = shutil.which("git")
    if git and (repo / ".git").exists():
        out = subprocess.run(
            [git, "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
            cwd=repo,
            capture_output=True,
            check=True,
        ).stdout
        names = sorted({Path(os.fsdecode(n)) for n in out.split(b"\0") if n})
        # ls-files --cached still lists files deleted in the work tree.
        return [n for n in names if (repo / n).is_file() and not IGNORED_DIRS.intersection(n.parts)]
    return [
        p.relative_to(repo)
        for p in sorted(repo.rglob("*"))
        if p.is_file() and not IGNORED_DIRS.intersection(p.relative_to(repo).parts)
    ]


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Build a copy of the repo with colcon; return the package's install prefix."""
    colcon = colcon_command()
    if colcon is None:
        pytest.skip("colcon (colcon-core + colcon-ros) is not installed for this Python")
    ws = tmp_path_factory.mktemp("ws")
    src = ws / "src" / PKG
    for rel in source_files(REPO):
        dest = src / rel
        dest.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(REPO / rel, dest)
    env = dict(os.environ, COLCON_HOME=str(ws / ".colcon"), PYTHONDONTWRITEBYTECODE="1")
    env.pop("COLCON_DEFAULTS_FILE", None)
    proc = subprocess.run(
        [*colcon, "build", "--base-paths", "src", "--event-handlers", "console_cohesion+"],
        cwd=ws,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, f"colcon build failed:\n{proc.stdout}\n{proc.stderr}"
    prefix = ws / "install" / PKG
    assert prefix.is_dir(), f"no install prefix {prefix}:\n{proc.stdout}\n{proc.stderr}"
    return prefix


def site_packages(prefix: Path) -> Path:
    """The install's Python path (lib/python3.X/site-packages, or dist-packages on Debian's Python)."""
    candidates = sorted(
        p.parent
        for pattern in ("lib/python3*/*-packages/*/__init__.py", "local/lib/python3*/*-packages/*/__init__.py")
        for p in prefix.glob(pattern)
        if p.parent.name == PKG
    )
    assert candidates, f"{PKG} was not installed as a Python package under {prefix}"
    return candidates[0].parent


def test_ament_index_marker(built: Path) -> None:
    assert (built / "share" / "ament_index" / "resource_index" / "packages" / PKG).is_file()


def test_share_files(built: Path) -> None:
    share = built / "share" / PKG
    assert (share / "package.xml").read_bytes() == (REPO / "package.xml").read_bytes()
    wanted = sorted(p.name for p in (REPO / "config").glob("*.yaml"))
    assert sorted(p.name for p in (share / "config").glob("*.yaml")) == wanted


def test_core_package_data(built: Path) -> None:
    installed = site_packages(built) / PKG
    wanted = sorted(p.name for p in (REPO / PKG / "config").glob("*.yaml"))
    assert sorted(p.name for p in (installed / "config").glob("*.yaml")) == wanted


@pytest.mark.parametrize("name", EXECUTABLES)
def test_executable_installed(built: Path, name: str) -> None:
    exe = built / "lib" / PKG / name
    assert exe.is_file(), f"{exe} missing (setup.cfg [install] install_scripts?)"
    assert os.access(exe, os.X_OK), f"{exe} is not executable"


def test_sim_node_runs_from_install(built: Path, tmp_path: Path) -> None:
    exe = built / "lib" / PKG / "sim_node"
    pythonpath = [str(site_packages(built))]
    if os.environ.get("PYTHONPATH"):
        pythonpath.append(os.environ["PYTHONPATH"])
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(pythonpath))
    # Run from an unrelated folder so the source tree cannot be picked up.
    proc = subprocess.run([str(exe), "--help"], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, f"{exe} --help exited {proc.returncode}:\n{proc.stdout}\n{proc.stderr}"
    assert "usage" in proc.stdout.lower(), proc.stdout
