"""numba's on-disk cache for uvms: a folder per version of uvms' compiled sources, and writes
locked between processes.

Private: :mod:`uvms.compiled` imports this module before numba, so that numba reads the folder
chosen here.
"""

from __future__ import annotations

import hashlib
import itertools
import os
import sys
import time
from pathlib import Path

_PACKAGE = Path(__file__).resolve().parents[1]
ATOMIC_ENV = "UVMS_ATOMIC_REFCOUNTS"  # "1": numba's own reference counts in uvms' code too
# read once: the compiled code, its cache folder and keys depend on it (uvms.compiled._refcounts);
# numba's reference-count debugging (NUMBA_DEBUG_NRT) keeps numba's counts too
ATOMIC_WANTED = (os.environ.get(ATOMIC_ENV) == "1"
                 or os.environ.get("NUMBA_DEBUG_NRT", "0").strip() not in ("", "0"))


def cache_dir() -> Path:
    """``$XDG_CACHE_HOME/uvms/numba/<hash>`` (``~/.cache`` by default), the hash of every uvms
    source with compiled code (all but :mod:`uvms.app`, which has none) and of how that code
    counts references, so that :func:`kernels_cached` sees the step of this process's choice.

    Why: numba checks only the timestamp of a function's own file, so a changed kernel in
    another module would otherwise leave its (inlined) callers stale.
    """
    h = hashlib.sha256(b"reference counts: numba's" if ATOMIC_WANTED else b"reference counts: inline")
    for path in sorted(p for p in _PACKAGE.rglob("*.py") if p.relative_to(_PACKAGE).parts[0] != "app"):
        h.update(str(path.relative_to(_PACKAGE)).encode())
        h.update(path.read_bytes())
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "uvms" / "numba"
    return base / h.hexdigest()[:16]


def kernels_cached() -> bool:
    """Whether numba's cache folder of this uvms already holds the loop's compiled step (else
    the next simulation compiles every kernel: about half a minute)."""
    d = Path(os.environ.get("NUMBA_CACHE_DIR") or cache_dir())
    return any(d.rglob("step.mission_steps-*.nbi")) or any(d.rglob("step.team_references-*.nbi"))


def _prune(base: Path, keep: Path, days: float = 30.0) -> None:
    """Remove cache folders of other uvms versions unused for ``days``."""
    limit = time.time() - days * 86400.0
    for d in base.iterdir():
        if d != keep and d.is_dir() and d.stat().st_mtime < limit:
            for f in d.rglob("*"):
                if f.is_file():
                    f.unlink(missing_ok=True)
            for sub in sorted(d.rglob("*"), reverse=True):
                sub.rmdir()
            d.rmdir()


def set_cache_dir() -> None:
    """Point numba at :func:`cache_dir` (unless the user set ``NUMBA_CACHE_DIR``)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return  # the user's choice
    try:
        d = cache_dir()
        d.mkdir(parents=True, exist_ok=True)
        os.utime(d)
    except OSError:
        return  # not writable: numba's default (__pycache__ next to the sources)
    try:
        _prune(d.parent, d)
    except OSError:
        pass  # another process pruning at the same moment, or a folder in use: next time
    os.environ["NUMBA_CACHE_DIR"] = str(d)
    if "numba" in sys.modules:
        sys.modules["numba"].config.CACHE_DIR = str(d)


set_cache_dir()

from numba.core import caching as _caching  # noqa: E402  (after the cache folder is chosen)
from numba.core import config as _numba_config  # noqa: E402


def _locked_save(self, key, data) -> None:
    """numba's ``IndexDataCacheFile.save`` under an exclusive lock of the cache folder, the data
    file written before the index names it (numba's own save where the lock cannot be had: a
    folder outside numba's cache folder, a file system without ``flock``).

    Why: numba reads a function's index, picks the first free data-file number and writes the
    index, then the data, with no lock (numba issue 4807). Two processes compiling two overloads
    of one function at once (the workers of a campaign on a cold cache, the first run's helper
    of :mod:`uvms.app.first_compile`) can pick the same number, and the index then names a file
    that holds the other overload's machine code.
    """
    import fcntl

    root = _numba_config.CACHE_DIR
    here = os.path.abspath(self._cache_path)
    if not root or os.path.commonpath([here, os.path.abspath(root)]) != os.path.abspath(root):
        return NUMBA_SAVE(self, key, data)
    try:  # read-only suffices for flock: a folder shared by users whose umasks differ
        fd = os.open(os.path.join(here, ".uvms-cache-lock"), os.O_RDONLY | os.O_CREAT, 0o666)
    except OSError:
        return NUMBA_SAVE(self, key, data)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
        except OSError:  # no locks on this file system (NFS without lockd, some FUSE mounts)
            return NUMBA_SAVE(self, key, data)
        overloads = self._load_index()
        name = overloads.get(key)
        if name is None:
            taken = set(overloads.values())
            name = next(n for n in map(self._data_name, itertools.count(1)) if n not in taken)
        self._save_data(name, data)
        if overloads.get(key) != name:
            overloads[key] = name
            self._save_index(overloads)
    finally:
        os.close(fd)  # releases the lock


NUMBA_SAVE = _caching.IndexDataCacheFile.save  # numba's own, unlocked (tests show its race)


def lock_cache_writes() -> bool:
    """Make numba's on-disk cache writes safe between processes (:func:`_locked_save`), where
    the OS has ``flock`` (POSIX); returns whether they are locked. Runs when this module loads."""
    try:
        import fcntl  # noqa: F401
    except ImportError:  # Windows: numba's own writes
        return False
    _caching.IndexDataCacheFile.save = _locked_save
    return True


CACHE_WRITES_LOCKED = lock_cache_writes()  # the first run's helper needs them (uvms.app.first_compile)
