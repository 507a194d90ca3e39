"""Figures drawn with matplotlib's object API (no pyplot, no display), and the child
process that draws them for the command line.

:class:`Painter` is forked before the command line imports the planners; the child imports
matplotlib while the parent imports and plans (two cores: about 0.6 s of a 2 s ``bpfps
plan``), renders the figures it is sent (numbers only) to PNG bytes and sends them back; told a
figure's layout ahead (:meth:`Painter.prepare`), it draws that figure once meanwhile and
later only fills in its curves.
Any failure of the child falls back to drawing in the parent. This module imports nothing
heavy, so that the fork happens early.
"""

from __future__ import annotations

import io
import multiprocessing
import signal

import numpy as np

from bpfps.files import save_figure

__all__ = ["Painter", "draw_joint_angles", "figure_png", "layout_of", "prepared_figure"]


def draw_joint_angles(times: np.ndarray, panels: list[tuple], path=None, title: str = ""):
    """The figure of :func:`joint_angle_curves`' curves, written to ``path`` when given."""
    from matplotlib.figure import Figure

    height = 2.6 * len(panels)
    fig = Figure(figsize=(8, height), dpi=80)
    # fixed margins (in inches) instead of a constrained layout, which measures every label
    # again and again (about 0.1 s of a 0.3 s figure)
    fig.subplots_adjust(
        left=0.75 / 8,
        right=1 - 0.15 / 8,
        bottom=0.5 / height,
        top=1 - 0.45 / height,
        hspace=0.35 / 2.6,
    )
    axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (label, names, q) in zip(axes, panels, strict=True):
        for k, name in enumerate(names):
            ax.plot(times, q[:, k], label=name)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", ncol=min(7, len(names)), fontsize="small")
    axes[-1].set_xlabel("time (s)")
    if title:
        fig.suptitle(title)
    if path is not None:
        save_figure(fig, path)
    return fig


def layout_of(panels: list[tuple], title: str) -> tuple:
    """What a figure of :func:`draw_joint_angles` looks like before its data: each panel's
    label and curve names, and the title."""
    return tuple((label, tuple(names)) for label, names, *_ in panels), title


def prepared_figure(layout: tuple):
    """A figure of ``layout`` (:func:`layout_of`) drawn once on stand-in data, so that its
    artists (ticks, legends, text) exist before the data does; :func:`figure_png` fills it."""
    panels, title = layout
    stand_in = [(label, list(names), np.zeros((2, len(names)))) for label, names in panels]
    figure = draw_joint_angles(np.array([0.0, 1.0]), stand_in, None, title)
    figure.savefig(io.BytesIO(), format="png")
    return figure


def figure_png(times: np.ndarray, panels: list[tuple], title: str, prepared=None) -> bytes:
    """:func:`draw_joint_angles`' figure as PNG bytes: ``prepared`` (a
    :func:`prepared_figure`) with its curves' data replaced, when it has this layout (the
    same image, about 30 % sooner), else a new figure."""
    figure = None
    if prepared is not None and layout_of(panels, title) == prepared[0]:
        figure = prepared[1]
        for ax, (_, _, q) in zip(figure.axes, panels, strict=True):
            for k, line in enumerate(ax.get_lines()):
                line.set_data(times, q[:, k])
            ax.relim()
            ax.autoscale_view()
    if figure is None:
        figure = draw_joint_angles(times, panels, None, title)
    buffer = io.BytesIO()
    # zlib's fastest level: a few per cent more bytes, a fifth of the encoding time
    figure.savefig(buffer, format="png", pil_kwargs={"compress_level": 1})
    return buffer.getvalue()


class Painter:
    """A child process (forked now, before the caller's heavy imports) that imports
    matplotlib at once and then renders the figures it is sent (see the module docstring):
    :meth:`submit` a motion's figure, do other work, take its PNG bytes with :meth:`png`.
    :meth:`start` gives None where it cannot be had (no ``fork``)."""

    def __init__(self) -> None:
        context = multiprocessing.get_context("fork")
        self._conn, child = context.Pipe()
        self._process = context.Process(target=_paint, args=(child, self._conn), daemon=True)
        self._process.start()
        child.close()
        self._pending = False

    @classmethod
    def start(cls) -> Painter | None:
        try:
            return cls()
        except (OSError, ValueError):  # no fork on this platform, or no resources
            return None

    def prepare(self, layout: tuple) -> None:
        """Say what the next figure will look like (:func:`layout_of`) before its data
        exists: the child draws it once meanwhile (:func:`prepared_figure`), and then only
        fills in the curves. A figure of another layout is drawn anew."""
        try:
            self._conn.send(("layout", layout))
        except OSError:  # the child is gone (interrupted, killed)
            pass

    def submit(self, times: np.ndarray, panels: list[tuple], title: str) -> None:
        """Send a figure of :func:`draw_joint_angles` to be rendered."""
        try:
            self._conn.send(("figure", np.asarray(times), panels, title))
            self._pending = True
        except OSError:  # the child is gone (interrupted, killed)
            self._pending = False

    def png(self) -> bytes | None:
        """The PNG of the figure submitted last, or None (none submitted, or the child
        could not render it: draw it in this process then)."""
        if not self._pending:
            return None
        self._pending = False
        try:
            data = self._conn.recv()
        except (OSError, EOFError):
            return None
        return data if isinstance(data, bytes) else None

    def close(self) -> None:
        """End the child (it ends by itself when this process does)."""
        try:
            self._conn.close()
        finally:
            self._process.join(timeout=1.0)
            if self._process.is_alive():
                self._process.kill()


def _paint(conn, parents) -> None:  # pragma: no cover - runs in the child process
    """The child: matplotlib imported at once, then each figure sent rendered and sent back
    as PNG bytes (None when it failed); it ends when the parent closes its end
    (``parents``, inherited by the fork, is closed here so that the parent's close is seen)."""
    parents.close()
    signal.signal(signal.SIGINT, signal.SIG_DFL)  # an interrupted command: gone, quietly
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        import matplotlib.backends.backend_agg
        import matplotlib.figure  # noqa: F401
    except ImportError:
        pass
    prepared = None  # (layout, figure)
    while True:
        try:
            message = conn.recv()
        except (EOFError, OSError):
            return
        if message[0] == "layout":
            try:
                prepared = (message[1], prepared_figure(message[1]))
            except Exception:  # the figure is drawn anew then
                prepared = None
            continue
        _, times, panels, title = message
        try:
            png = figure_png(times, panels, title, prepared)
        except Exception:  # the parent draws it itself then
            png = None
        try:
            conn.send(png)
        except OSError:  # the parent is gone or no longer waits (it failed first)
            return
