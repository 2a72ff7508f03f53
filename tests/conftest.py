"""Shared test setup: headless rendering and a per-session video cache."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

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
