"""Shared test helpers: hand-drawn maps."""

from __future__ import annotations

import os

import components  # noqa: F401  (first: the OpenMP wait policy must be set before torch loads)
import numpy as np
import pytest

from components.env.maps.grid_map import GridMap


def draw(*rows: str, start: tuple[int, int] = (0, 0), heading: int = 0,
         block_corner_cutting: bool = False) -> GridMap:
    """A map from rows of ``#`` (obstacle) and ``.`` (free)."""
    obstacles = np.array([[ch == "#" for ch in row] for row in rows], dtype=bool)
    return GridMap(obstacles, start, heading, "drawn", block_corner_cutting)


@pytest.fixture
def drawn_map():
    return draw


@pytest.fixture(scope="session")
def xvfb_display():
    """A virtual X display (``":N"``) from Xvfb for the whole session; skips when Xvfb is absent.

    setup.sh installs Debian's ``xvfb`` package where apt-get can, so CI always has it.
    """
    import shutil
    import subprocess

    exe = shutil.which("Xvfb")
    if exe is None:
        pytest.skip("Xvfb is not installed (setup.sh installs it with apt-get: package xvfb)")
    read, write = os.pipe()
    proc = subprocess.Popen([exe, "-displayfd", str(write), "-screen", "0", "1024x768x24", "-nolisten", "tcp"],
                            pass_fds=(write,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(write)
    with os.fdopen(read) as pipe:
        number = pipe.readline().strip()
    if not number:
        proc.kill()
        pytest.fail("Xvfb started but reported no display number")
    try:
        yield f":{number}"
    finally:
        proc.terminate()
        proc.wait(timeout=10)
