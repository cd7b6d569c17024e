"""The simulation log: preallocated arrays, one row per logged instant, filled in compiled code.

Every component names what it logs (:meth:`~uvms.control.tasks.base.Task.signals`, a
controller's, a cooperation scheme's, the robot's own signals); :class:`Log` allocates an array
per key (NaN until written) and a :class:`Channels` struct pairs each source array with its log
array, so that :func:`record` copies a whole row in one compiled pass, whatever the components.
"""

from __future__ import annotations

import os

import numpy as np

from ..compiled import Channels, record
from ..exceptions import UvmsError

__all__ = ["Channels", "Log", "LogKeyError", "record"]


class LogKeyError(UvmsError):
    """A component's logged signal cannot be logged: ``key`` and why."""

    def __init__(self, key: str, why: str) -> None:
        self.key, self.why = key, why
        super().__init__(f"log key '{key}': {why}")


def available_memory() -> int:
    """Bytes of memory available to a new allocation (Linux: MemAvailable; else the free pages)."""
    try:
        for line in open("/proc/meminfo"):
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except OSError:
        pass
    return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")


class Log:
    """Preallocated log arrays by key (``robot.signal``, or a mission-level name); ``n`` rows
    are valid. Keys in ``scalars`` hold one value per row and are returned 1-D."""

    def __init__(self, rows: int) -> None:
        self.rows = rows
        self.data: dict[str, np.ndarray] = {}
        self.scalars: set[str] = set()
        self.n = 0

    def size(self, sources: dict[str, np.ndarray]) -> int:
        """Bytes the log arrays of ``sources`` take."""
        return self.rows * sum(int(np.size(a)) for a in sources.values()) * 8

    def channels(self, sources: dict[str, np.ndarray], scalar: tuple[str, ...] = ()) -> Channels:
        """Allocate a log array for every source (key -> 1-D array) and pair them."""
        src, dst = [], []
        for key, a in sources.items():
            if key in self.data:
                raise LogKeyError(key, "this log key is given twice (two components log the same name)")
            if not (isinstance(a, np.ndarray) and a.ndim == 1 and a.dtype == np.float64
                    and a.flags.c_contiguous and a.flags.writeable):
                raise LogKeyError(key, "a logged signal must be a writable, contiguous 1-D float64 array, "
                                  f"found {type(a).__name__} {getattr(a, 'dtype', '')}"
                                  f"{getattr(a, 'shape', '')}")
            self.data[key] = np.full((self.rows, a.size), np.nan)
            src.append(a)
            dst.append(self.data[key])
        self.scalars |= set(scalar)
        return Channels(tuple(src), tuple(dst))

    def trimmed(self) -> dict[str, np.ndarray]:
        """The valid rows of every key."""
        return {k: (v[: self.n, 0] if k in self.scalars else v[: self.n]) for k, v in self.data.items()}
