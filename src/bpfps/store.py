"""Results kept on disk across processes: robot-side set-up that depends on the robot alone.

A robot's first checker in a process computes things that only its geometry decides: the
capsule inscribed in each mesh body (:func:`bpfps.collision.bounds.inscribed_capsule`, a convex hull
and SciPy's import, about 0.3 s on the mesh Panda) and the self pairs its joint ranges can
never bring together (:func:`bpfps.collision.pairs.range_cull_cached`, a grid of Coal
distances, about 0.15 s). They are kept here, in a per-user folder, so that the next
process loads them in microseconds, as numba loads its compiled kernels.

* Where: ``$BPFPS_CACHE_DIR`` when set (``off`` disables the store), else
  ``$XDG_CACHE_HOME/bpfps/tables``, ``~/.cache/bpfps/tables``, ``<tmp>/bpfps-<uid>/tables``:
  the first that can be written.
* A value is found by its *key* (bytes that name every input it depends on) together with
  a digest of the source files that compute it: editing the code makes old values unseen.
* Values are numpy arrays (``.npy``, read with ``allow_pickle=False``: a file in the
  folder cannot run code) or JSON text, written whole or not at all. A file that is
  missing, unreadable, of another shape or not what was stored is a miss: the caller
  computes the value again. Nothing read here is trusted further than a recomputation
  would be: the callers check shapes and finiteness.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import tempfile
from pathlib import Path

import numpy as np

from bpfps.errors import ModelFileError
from bpfps.files import read_bytes, write_atomically

__all__ = ["folder", "load_array", "load_json", "store_array", "store_json", "user_folder"]

#: Largest file the store reads, bytes (its values are a few kilobytes).
MAX_BYTES = 16 << 20


def writable(path: Path) -> bool:
    """Whether ``path`` is (or can be made) a folder this process can write in."""
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError:
        return False
    return True


def user_folder(leaf: str) -> Path:
    """A per-user cache folder for ``leaf``: ``$XDG_CACHE_HOME/bpfps/<leaf>``,
    ``~/.cache/bpfps/<leaf>`` or ``<tmp>/bpfps-<uid>/<leaf>``, the first writable."""
    candidates = []
    if os.environ.get("XDG_CACHE_HOME"):
        candidates.append(Path(os.environ["XDG_CACHE_HOME"]) / "bpfps" / leaf)
    candidates.append(Path.home() / ".cache" / "bpfps" / leaf)
    candidates.append(Path(tempfile.gettempdir()) / f"bpfps-{os.getuid()}" / leaf)
    for path in candidates:
        if writable(path):
            return path
    return candidates[-1]


def folder() -> Path | None:
    """The store's folder (see the module docstring), or None when it is off or cannot be
    written (every load is then a miss and every store does nothing)."""
    return _folder(os.environ.get("BPFPS_CACHE_DIR"), os.environ.get("XDG_CACHE_HOME"))


@functools.lru_cache(maxsize=8)
def _folder(chosen: str | None, _xdg: str | None) -> Path | None:
    if chosen is not None:
        if chosen.strip().lower() in ("", "off", "0", "none"):
            return None
        path = Path(chosen)
    else:
        path = user_folder("tables")
    return path if writable(path) else None


@functools.lru_cache(maxsize=32)
def _code_digest(sources: tuple[str, ...]) -> bytes:
    """A digest of the source files ``sources`` (paths), read once a process."""
    digest = hashlib.blake2b(digest_size=16)
    for source in sources:
        try:
            digest.update(Path(source).read_bytes())
        except OSError:  # no source to read (a frozen install): never found again
            digest.update(os.urandom(16))
    return digest.digest()


def _path(kind: str, key: bytes, sources: tuple[str, ...], suffix: str) -> Path | None:
    root = folder()
    if root is None:
        return None
    digest = hashlib.blake2b(digest_size=20)
    digest.update(kind.encode())
    digest.update(_code_digest(tuple(sources)))
    digest.update(key)
    return root / f"{kind}-{digest.hexdigest()}{suffix}"


def _read(path: Path | None) -> bytes | None:
    """The file's bytes (:func:`bpfps.files.read_bytes`: a regular file, capped), or None
    where there is none or it cannot be read that way (a miss)."""
    if path is None:
        return None
    try:
        return read_bytes(path, MAX_BYTES)
    except ModelFileError:
        return None


def _write(path: Path | None, data: bytes) -> None:
    if path is None:
        return
    try:
        write_atomically(path, data)
    except OSError:  # a full disk, a folder gone read-only: the value is computed next time
        pass


def load_array(kind: str, key: bytes, sources: tuple[str, ...]) -> np.ndarray | None:
    """The float64 array stored under (``kind``, ``key``, the code of ``sources``), or None."""
    import io

    data = _read(_path(kind, key, sources, ".npy"))
    if data is None:
        return None
    try:
        value = np.load(io.BytesIO(data), allow_pickle=False)
    except (ValueError, OSError, EOFError):
        return None
    return value if isinstance(value, np.ndarray) and value.dtype == np.float64 else None


def store_array(kind: str, key: bytes, sources: tuple[str, ...], value: np.ndarray) -> None:
    """Keep ``value`` (float64) under (``kind``, ``key``, the code of ``sources``)."""
    import io

    buffer = io.BytesIO()
    np.save(buffer, np.asarray(value, dtype=np.float64), allow_pickle=False)
    _write(_path(kind, key, sources, ".npy"), buffer.getvalue())


def load_json(kind: str, key: bytes, sources: tuple[str, ...]) -> object | None:
    """The JSON value stored under (``kind``, ``key``, the code of ``sources``), or None."""
    data = _read(_path(kind, key, sources, ".json"))
    if data is None:
        return None
    try:
        return json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, ValueError):
        return None


def store_json(kind: str, key: bytes, sources: tuple[str, ...], value: object) -> None:
    """Keep the JSON-able ``value`` under (``kind``, ``key``, the code of ``sources``)."""
    _write(_path(kind, key, sources, ".json"), json.dumps(value, allow_nan=True).encode())
