"""How much memory a batch of rows needs, estimated before any of it is allocated.

``env.n_envs=200000000`` used to climb past 10 GB before failing with a traceback: each row
holds its own grid, and the transforms and the collector hold more per tile. The estimate
is deliberately generous (measured: 4-6 bytes a tile and row for ``variant=all``, more for
observations with maps of their own such as ``variant=cleaner``), so it refuses only what
could not run.
"""

from __future__ import annotations

import os

#: Bytes a tile of every row costs, all copies together (grid, observations, the batch).
BYTES_PER_TILE = 16
#: Bytes every row costs whatever its size (position, heading, counters, specs).
BYTES_PER_ROW = 1024


def env_memory_bytes(n_envs: int, tiles: int) -> int:
    """The estimated memory of ``n_envs`` rows of a map of ``tiles`` tiles."""
    return int(n_envs) * (int(tiles) * BYTES_PER_TILE + BYTES_PER_ROW)


def available_memory_bytes() -> int | None:
    """Memory this machine can still give (``MemAvailable``; None where it cannot be read)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as handle:
            for line in handle:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def gib(n_bytes: float) -> str:
    """``n_bytes`` as ``"12.3 GiB"``."""
    return f"{n_bytes / 2**30:.1f} GiB"
