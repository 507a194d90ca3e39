"""Where numba keeps the compiled kernels, and the one line said before a cold start.

numba caches a compiled function next to its source (``__pycache__``) when that folder can
be written. An install owned by another user cannot be: the kernels then go to a per-user
folder, ``$NUMBA_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/bpfps/numba`` (default
``~/.cache/bpfps/numba``), else ``<tmp>/bpfps-<uid>/numba``, so that every user compiles
once and loads from then on.

The first run on a cold cache compiles for about seven minutes (2 cores: 440 s measured
on 2026-12-25, 650–690 s before the swept certificate's steps were compiled once each)
before planning starts; the toolkit says so once, in one line on stderr. ``make install``
warms the cache of the installing user (``bpfps plan`` on the kernel and on bounded Coal).

Every module that compiles with ``cache=True`` imports this one first.
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

from bpfps.deferred import deferred_imports
from bpfps.store import user_folder, writable

#: What numba imports at its own import only to look: the BLAS it checks for
#: (``numba.np.arraymath`` imports ``scipy.linalg.cython_blas`` to learn whether ``np.dot``
#: may call it; importing ``scipy.linalg`` takes 0.15-0.3 s, a tenth of ``bpfps plan``,
#: whose kernels call no BLAS). Deferred to first use: the compiled IK descent's ``@`` and
#: ``np.linalg.solve`` (``collision.frames``) import the real modules when compiled, and
#: numba's helpers look BLAS's and LAPACK's functions up in them when first called.
_NUMBA_DEFERRED = {"scipy.linalg": None, "scipy.linalg.cython_blas": None}

with warnings.catch_warnings(), deferred_imports(_NUMBA_DEFERRED):
    warnings.simplefilter("ignore")
    import numba.np.arraymath  # noqa: F401 (its BLAS check, while the stand-ins hold)
    from numba import config
    from numba.core.caching import UserProvidedCacheLocator

#: The packages whose modules numba compiles and caches.
_COMPILED = ("collision", "planner", "dualarm")
#: The module whose cache index tells a warm cache from a cold one.
_PROBE = Path(__file__).resolve().parent / "collision" / "kernel.py"
#: About how long the kernels take to compile on this project's 2-core machines, s
#: (``bpfps plan paper-table5`` on a cold cache: 440 s, 2026-12-25).
COMPILE_ESTIMATE_S = 440


def choose_cache_dir() -> Path:
    """The folder numba caches in: in-tree when writable, else a per-user one (set as
    numba's ``CACHE_DIR``, which it reads when a function is decorated)."""
    if config.CACHE_DIR:
        return Path(config.CACHE_DIR)
    root = Path(__file__).resolve().parent
    if all(writable(root / package / "__pycache__") for package in _COMPILED):
        return _PROBE.parent / "__pycache__"
    folder = user_folder("numba")
    config.CACHE_DIR = str(folder)
    return folder


def cache_path(source: Path) -> Path:
    """Where numba keeps the cache of the functions compiled from ``source``."""
    if config.CACHE_DIR:
        return Path(config.CACHE_DIR) / UserProvidedCacheLocator.get_suitable_cache_subpath(
            str(source)
        )
    return source.parent / "__pycache__"


def announce_cold_start() -> bool:
    """Say once, on stderr, that the kernels compile now (when their cache is empty)."""
    folder = cache_path(_PROBE)
    source_time = _PROBE.stat().st_mtime
    if any(index.stat().st_mtime >= source_time for index in folder.glob(f"{_PROBE.stem}.*.nbi")):
        return False  # numba rewrites an index when it saves: older ones are stale
    print(
        f"bpfps: compiling the collision kernels once (about {COMPILE_ESTIMATE_S // 60} min "
        f"on 2 cores); later runs load them from {folder}",
        file=sys.stderr,
        flush=True,
    )
    return True


CACHE_DIR = choose_cache_dir()
COLD_START = announce_cold_start()
