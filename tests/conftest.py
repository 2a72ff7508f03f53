"""Shared test setup: headless rendering, one intra-op thread and a per-session video cache."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")
# One intra-op thread in each test process and the processes tests start, set before torch is
# imported: the default run has a pytest worker per core, and two threads in each thrash (measured:
# test_harness_evaluates_in_parallel_with_the_serial_returns took 317 s so, 118 s with one thread).
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import pytest


@pytest.fixture(scope="session", autouse=True)
def _video_cache(tmp_path_factory: pytest.TempPathFactory) -> None:
    """Keep decoded/generated clips of a test run out of the user's cache."""
    if "NOISY_CONTROL_CACHE_DIR" not in os.environ:
        os.environ["NOISY_CONTROL_CACHE_DIR"] = str(tmp_path_factory.mktemp("video-cache"))


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--reverse-order", action="store_true", help="run the collected tests last to first (order-dependence check)"
    )


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if config.getoption("--reverse-order"):
        items.reverse()
