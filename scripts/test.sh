#!/usr/bin/env bash
# The one test command, shared by the README quick start, CI (.ci/run) and
# developers: creates .venv, installs the package with its test extras and the
# ROS 2 Jazzy PyPI wheels, lints, and runs the whole test suite.
# Extra arguments go to pytest, e.g. `bash scripts/test.sh -k radio`.
# On a machine with ROS 2 Jazzy from apt, don't use this (it installs ROS
# wheels); run `ruff check . && python3 -m pytest -q` in a sourced shell instead.
set -euo pipefail
cd "$(dirname "$0")/.."

python3 -m venv .venv && .venv/bin/pip install -q -e ".[test]" -r requirements-ros.txt && .venv/bin/ruff check . && .venv/bin/python -m pytest -q "$@"
