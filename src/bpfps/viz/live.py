"""A live meshcat view on this machine only: a server bound to 127.0.0.1.

    with LiveServer() as server:
        show(server, drawing)          # the scene, the trees and the motion playing
        print(server.web_url)          # open it in a browser on this machine
        server.wait()                  # until Ctrl-C

The server runs in a child process (its own session) and is stopped when the ``with`` block
ends. Its web and ZeroMQ ports listen on the loopback address only
(:mod:`bpfps.viz._server`); nothing is reachable from another machine.
"""

from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
import time

from bpfps.errors import BpfpsError
from bpfps.viz._meshcat import meshcat
from bpfps.viz.drawing import Drawing
from bpfps.viz.render import draw


class LiveViewError(BpfpsError):
    """The meshcat server did not start."""


class LiveServer:
    """A meshcat server on 127.0.0.1 in a child process.

    Args:
        timeout_s: how long to wait for the server to report its addresses.

    Raises:
        LiveViewError: it did not start in time.
    """

    def __init__(self, timeout_s: float = 20.0) -> None:
        self.process = subprocess.Popen(
            [sys.executable, "-u", "-m", "bpfps.viz._server"],
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
            preexec_fn=_die_with_parent,
        )
        lines: dict[str, str] = {}
        deadline = time.monotonic() + timeout_s
        buffer = b""
        while len(lines) < 2:
            left = deadline - time.monotonic()
            ready = select.select([self.process.stdout], [], [], max(0.0, left))[0]
            if not ready or self.process.poll() is not None:
                self.close()
                raise LiveViewError(f"the meshcat server did not start within {timeout_s} s")
            chunk = os.read(self.process.stdout.fileno(), 4096)
            buffer += chunk
            *done, buffer = buffer.split(b"\n")
            for line in done:
                key, _, value = line.decode().strip().partition("=")
                if key in ("zmq_url", "web_url"):
                    lines[key] = value
        self.zmq_url, self.web_url = lines["zmq_url"], lines["web_url"]
        self._visualizer = None

    @property
    def pid(self) -> int:
        return self.process.pid

    def visualizer(self):
        """A ``meshcat.Visualizer`` connected to this server."""
        if self._visualizer is None:
            self._visualizer = meshcat.Visualizer(zmq_url=self.zmq_url)
        return self._visualizer

    def wait(self, seconds: float | None = None) -> None:
        """Keep serving for ``seconds`` (None: until the server stops or Ctrl-C, which
        raises ``KeyboardInterrupt`` here; the ``with`` block stops the server)."""
        if seconds is None:
            while self.process.poll() is None:
                time.sleep(0.5)
        else:
            time.sleep(seconds)

    def close(self) -> None:
        """Stop the server (its whole process group) and wait for it."""
        if self.process.poll() is None:
            try:
                os.killpg(self.process.pid, signal.SIGTERM)
                self.process.wait(timeout=5)
            except (ProcessLookupError, subprocess.TimeoutExpired):
                os.killpg(self.process.pid, signal.SIGKILL)
                self.process.wait(timeout=5)
        if self.process.stdout:
            self.process.stdout.close()

    def __enter__(self) -> LiveServer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _die_with_parent() -> None:
    """In the child: be sent SIGTERM when the parent dies, even by SIGKILL (Linux), so
    that no server outlives the command that started it."""
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):  # not Linux: close() still stops it
        pass


def show(server: LiveServer, drawing: Drawing, visuals: bool = True) -> dict:
    """Draw ``drawing`` on the live server, the motion playing (see :func:`render.draw`)."""
    vis = server.visualizer()
    vis.delete()
    return draw(vis, drawing, visuals)
