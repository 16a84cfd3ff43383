"""Session set-up shared by every test: the block loop compiled once, before the test processes start."""

from __future__ import annotations

import pytest


def pytest_configure(config: pytest.Config) -> None:
    """Compile the block loop in the main process when numba's disk cache lacks it.

    On a clean clone the cache is empty. Without this, each pytest-xdist worker and each command a test
    starts before the cache is written would compile the loop itself (about 30 s of one core each);
    compiled here, before the workers start, they all load it from the cache.
    """
    if hasattr(config, "workerinput"):  # a pytest-xdist worker: the main process did it
        return
    if config.getoption("help", False) or config.getoption("collectonly", False):  # nothing will run
        return
    import low_layer

    if low_layer.compile_pending():
        low_layer.run_block(duration=4.0)
