"""Compiling the control laws and the control period with numba, and where the compiled code is cached.

Every law and the period kernel are plain scalar functions decorated with :func:`jit`: numba
compiles them to machine code (no ``fastmath``: it reorders sums and fuses multiplies, which
changed eq. 12 on 45 % of inputs; without it every operation rounds as Python's does, so the
compiled laws give the same bits as the same code run by CPython).

The compiled code is cached on disk so only the first run after an install compiles (a few
seconds, announced once on one line by :func:`announce_compiling`). Two traps of numba's own
cache are handled by :class:`ProjectCacheLocator`:

- numba keys a cached function on its own source file only: an edit to a law in another file
  would leave a stale compiled period. Here the stamp covers every compiled module of the
  project (each ``.py`` under control/ and twin/ that imports this module).
- a read-only install (site-packages owned by root) cannot hold the cache beside the sources:
  the cache then goes to the user's cache directory, or else to the temporary directory.
"""

from __future__ import annotations

import functools
import hashlib
import os
import sys
import tempfile
from pathlib import Path

import numba
from numba.core import caching

PROJECT_ROOT = Path(__file__).resolve().parent.parent
"""The directory holding the ``control`` and ``twin`` packages."""
COMPILED_PACKAGES = ("control", "twin")
CACHE_ENV = "FEED_DRIVE_TWIN_CACHE"
"""Environment variable that overrides the directory of the compiled-code cache."""


@functools.lru_cache(maxsize=1)
def source_stamp() -> str:
    """A digest of every compiled module of the project (their sources, in path order)."""
    digest = hashlib.sha256()
    marker = b"from control.jit import"
    for package in COMPILED_PACKAGES:
        for path in sorted((PROJECT_ROOT / package).rglob("*.py")):
            text = path.read_bytes()
            if marker in text or path.name == "jit.py":
                digest.update(str(path.relative_to(PROJECT_ROOT)).encode() + b"\0" + text)
    return digest.hexdigest()


def _writable(path: Path) -> bool:
    try:
        path.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=path).close()
        return True
    except OSError:
        return False


@functools.cache
def cache_directory(source_dir: str) -> Path | None:
    """Where the compiled code of the modules in ``source_dir`` is cached: ``$FEED_DRIVE_TWIN_CACHE``,
    else the package's ``__pycache__``, else the user's cache directory, else the temporary one."""
    tag = hashlib.sha1(source_dir.encode()).hexdigest()[:16]
    user_cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    candidates = [Path(os.environ[CACHE_ENV]) / tag] if os.environ.get(CACHE_ENV) else []
    candidates += [Path(source_dir) / "__pycache__", user_cache / "feed-drive-twin" / "numba" / tag,
                   Path(tempfile.gettempdir()) / f"feed-drive-twin-numba-{os.getuid()}" / tag]
    return next((c for c in candidates if _writable(c)), None)


class ProjectCacheLocator(caching._CacheLocator):
    """numba's cache locator for the project's compiled modules (see the module docstring)."""

    def __init__(self, py_func, py_file: str, path: Path):
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        self._path = str(path)

    def get_cache_path(self) -> str:
        return self._path

    def get_source_stamp(self) -> str:
        return source_stamp()

    def get_disambiguator(self) -> str:
        return str(self._lineno)

    @classmethod
    def from_function(cls, py_func, py_file: str):
        source = Path(py_file).resolve()
        if not any(source.is_relative_to(PROJECT_ROOT / package) for package in COMPILED_PACKAGES):
            return None     # not ours: numba's own locators decide
        path = cache_directory(str(source.parent))
        return None if path is None else cls(py_func, py_file, path)


if ProjectCacheLocator not in caching.CacheImpl._locator_classes:
    caching.CacheImpl._locator_classes.insert(0, ProjectCacheLocator)


jit = functools.partial(numba.njit, cache=True, nogil=True, error_model="numpy")
"""The decorator of every compiled function: cached, releases the GIL, IEEE arithmetic (a division
by zero gives inf or nan, which the loop's bounds then report, instead of raising)."""

_announced = False


def announce_compiling(dispatcher, what: str) -> None:
    """Say once per process, on one line of stderr, that ``dispatcher`` is about to be compiled: its
    cache has no entry yet (the first run after an install or an edit), or it is not cached."""
    global _announced
    cache_file = getattr(getattr(dispatcher, "_cache", None), "_cache_file", None)
    index = getattr(cache_file, "_index_path", None)     # None: not cached, compiled in each process
    if _announced or dispatcher.signatures or (index is not None and os.path.exists(index)):
        return
    _announced = True
    print(f"compiling {what} (once after an install or an edit, a few seconds)...", file=sys.stderr, flush=True)


@jit
def sign(x: float) -> float:
    """sign(x): 1, -1, or 0 at 0 (and for nan, whose comparisons all fail)."""
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@jit
def clip(x: float, lo: float, hi: float) -> float:
    """x limited to [lo, hi] (a nan stays nan)."""
    return lo if x < lo else (hi if x > hi else x)
