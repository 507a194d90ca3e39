"""Reading input files safely: regular files only, never more than a stated number of bytes.

A FIFO, a device (``/dev/zero``), a socket or a folder given where a file is expected is
refused at once: the file is opened without blocking and checked with ``fstat`` before a
byte is read, and the read itself stops one byte past the cap (``st_size`` says nothing
about a device). Symbolic links are followed; what they point to is what is checked.
"""

from __future__ import annotations

import contextlib
import io
import os
import signal
import stat
import sys
import tempfile
import threading
from pathlib import Path

from bpfps.errors import ModelFileError


def read_bytes(path: Path | str, max_bytes: int) -> bytes:
    """The content of the regular file ``path``, at most ``max_bytes`` long.

    Raises:
        ModelFileError: the file is missing or unreadable, is not a regular file (a folder,
            FIFO, device or socket), or is longer than ``max_bytes``.
    """
    name = str(path)
    try:
        fd = os.open(name, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise ModelFileError(name, f"cannot read file ({exc.strerror})") from None
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            raise ModelFileError(name, f"is {_kind(mode)}, not a regular file")
        os.set_blocking(fd, True)
        chunks, total = [], 0
        while total <= max_bytes:
            chunk = os.read(fd, min(1 << 20, max_bytes + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
    except OSError as exc:
        raise ModelFileError(name, f"cannot read file ({exc.strerror})") from None
    finally:
        os.close(fd)
    if total > max_bytes:
        raise ModelFileError(name, f"file is over {max_bytes} bytes; at most {max_bytes} allowed")
    return b"".join(chunks)


def read_text(path: Path | str, max_bytes: int) -> str:
    """:func:`read_bytes` decoded as UTF-8 (a file that is not UTF-8 is refused)."""
    data = read_bytes(path, max_bytes)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ModelFileError(str(path), f"not UTF-8 text (byte {exc.start})") from None


def check_regular(path: Path | str, max_bytes: int, what: str = "file") -> None:
    """Refuse ``path`` unless it is a regular file of at most ``max_bytes`` (for files that
    a C++ library opens itself, such as meshes)."""
    name = str(path)
    try:
        info = os.stat(name)
    except OSError as exc:
        raise ModelFileError(name, f"cannot read {what} ({exc.strerror})") from None
    if not stat.S_ISREG(info.st_mode):
        raise ModelFileError(name, f"{what} is {_kind(info.st_mode)}, not a regular file")
    if info.st_size > max_bytes:
        raise ModelFileError(name, f"{what} is {info.st_size} bytes; at most {max_bytes} allowed")


def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "a special file"


class NativeStderr:
    """Capture what C++ libraries (urdfdom, assimp) write to file descriptor 2.

    Python's ``sys.stderr`` never sees those lines, so they would reach a user's terminal
    as raw C++ log output before the toolkit's own one-line message. Within ``with
    NativeStderr() as log:`` they go to a temporary file instead; after the block,
    ``log.text`` holds them and ``log.first_error()`` the first line worth quoting.
    """

    def __init__(self) -> None:
        self.text = ""

    def __enter__(self) -> NativeStderr:
        sys.stderr.flush()
        self._file = tempfile.TemporaryFile()
        self._saved = os.dup(2)
        os.dup2(self._file.fileno(), 2)
        return self

    def __exit__(self, *exc: object) -> None:
        sys.stderr.flush()
        os.dup2(self._saved, 2)
        os.close(self._saved)
        self._file.seek(0)
        self.text = self._file.read(64_000).decode("utf-8", errors="replace")
        self._file.close()

    def first_error(self) -> str:
        """The first line that says what is wrong (not a source location), or ''."""
        for line in self.text.splitlines():
            line = line.strip()
            if line and not line.startswith("at line") and "From file:" not in line:
                return line.removeprefix("Error:").strip()
        return ""


@contextlib.contextmanager
def signals_deferred():
    """Hold SIGINT and SIGTERM back for the block (main thread only): a signal that arrives
    inside it is delivered when it ends, so that a file is never left between being made and
    being known to the code that cleans it up."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    held = {signal.SIGINT, signal.SIGTERM}
    old = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def write_atomically(path: Path | str, data: bytes) -> Path:
    """Write ``data`` to ``path`` whole or not at all.

    The bytes go to a hidden temporary file in the same folder, which is renamed over
    ``path`` when complete; on any failure (a full disk, a signal, ``path`` being a folder)
    the temporary file is removed and ``path`` is left as it was.

    Raises:
        OSError: the folder cannot be written, the disk is full, or ``path`` is a folder.
    """
    path = Path(path)
    if path.is_dir():
        raise IsADirectoryError(21, "is a folder, not a file", str(path))
    path.parent.mkdir(parents=True, exist_ok=True)
    with signals_deferred():
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
        try:
            with os.fdopen(fd, "wb") as handle:
                handle.write(data)
                handle.flush()
                os.fsync(handle.fileno())
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)  # a temporary file starts private
            os.replace(tmp, path)
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            raise
    return path


def publish(staging: Path, out_dir: Path, names: list[str]) -> list[Path]:
    """Move the files ``names`` from ``staging`` into ``out_dir``, all or none.

    Targets that are not regular files (a folder of the same name) are refused before
    anything moves. A file already at a target is kept aside and put back if a later move
    fails, so a failure leaves ``out_dir`` as it was.

    Raises:
        OSError: a target is a folder, or a move failed (after the rollback).
    """
    for name in names:
        target = out_dir / name
        if os.path.lexists(target) and not target.is_file():
            raise IsADirectoryError(21, "is in the way (not a regular file)", str(target))
    out_dir.mkdir(parents=True, exist_ok=True)
    moved: list[tuple[Path, Path | None]] = []
    try:
        for name in names:
            target = out_dir / name
            kept = None
            if os.path.lexists(target):
                kept = staging / f".old-{name}"
                os.replace(target, kept)
            moved.append((target, kept))
            os.replace(staging / name, target)
    except BaseException:
        for target, kept in reversed(moved):
            with contextlib.suppress(OSError):
                if kept is not None:
                    os.replace(kept, target)
                else:
                    os.unlink(target)
        raise
    return [out_dir / name for name in names]


def write_text_atomically(path: Path | str, text: str) -> Path:
    """:func:`write_atomically` of ``text`` in UTF-8."""
    return write_atomically(path, text.encode("utf-8"))


def save_figure(figure: object, path: Path | str, **options: object) -> Path:
    """A matplotlib figure saved whole or not at all (format from the file's suffix)."""
    buffer = io.BytesIO()
    figure.savefig(buffer, format=Path(path).suffix[1:] or "png", **options)  # type: ignore[attr-defined]
    return write_atomically(path, buffer.getvalue())
