#!/usr/bin/env bash
# Run ruff, mypy and the whole test suite (installs what it needs first; see scripts/install.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install.sh
export OPENBLAS_NUM_THREADS=1
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
# ROS_DOMAIN_ID: each test leases its own domain host-wide (flutter_ros/testing/domains.py)
export AMENT_PREFIX_PATH="$PWD/.venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
# lint and types first (seconds): ruff over everything, mypy strict on the core (mypy.ini)
.venv/bin/ruff check .
.venv/bin/mypy
exec .venv/bin/python -m pytest tests -q "$@"
