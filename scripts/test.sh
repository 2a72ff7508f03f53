#!/usr/bin/env bash
# Set up and run the default test suite (the README's second quick-start command): install, the
# house rules (ruff format and ruff check), then pytest (the default run skips tests marked slow) on
# two worker processes (pytest-xdist), a test module per worker so a module's fixtures are built once:
# on 2 cores that is faster than one process. NOISY_TEST_WORKERS=0 runs it in one process.
# torch is pinned first: that CPU wheel is on disk here, any other torch request downloads gigabytes.
set -euo pipefail
cd "$(dirname "$0")/.."
python -m pip install --quiet torch==2.13.0
python -m pip install --quiet -e ".[dev,ray,robodesk,tensorboard]"
python -m ruff format --check --quiet .
python -m ruff check --quiet .
export MUJOCO_GL="${MUJOCO_GL:-egl}"
python -m pytest -n "${NOISY_TEST_WORKERS:-2}" --dist loadfile "$@"
