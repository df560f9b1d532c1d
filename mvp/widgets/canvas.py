"""Interactive matplotlib figures for the labs (ipympl), independent of pyplot's backend.

A figure made here has its own ipympl canvas and is not registered with pyplot,
so it is shown only where the lab displays it and ``%matplotlib`` settings do not
matter. :func:`push` sends the current drawing to the browser straight away,
which also works while the kernel is busy in a ``fleet.run()`` loop (ipympl's
``draw_idle`` waits for the kernel to be idle).
"""

from __future__ import annotations

import itertools
import math
import warnings

from ipympl.backend_nbagg import Canvas, FigureManager
from matplotlib.figure import Figure

__all__ = ["widget_figure", "push", "arena_figsize", "settle_layout"]

_numbers = itertools.count(1000)  # figure numbers for ipympl's manager (never shown; pyplot is not involved)


def arena_figsize(width_m: float, height_m: float, size_in: float = 6.0) -> tuple[float, float]:
    """Figure size in inches for an arena drawn ``size_in`` inches along its longer side."""
    if not (isinstance(size_in, (int, float)) and math.isfinite(size_in) and size_in > 0):
        raise ValueError(f"size_in must be a positive number of inches; got {size_in!r}")
    scale = size_in / max(width_m, height_m)
    return (width_m * scale + 0.8, height_m * scale + 0.7)


def widget_figure(figsize_in: tuple[float, float] = (6.0, 4.0), dpi: float = 80.0, toolbar: bool = True):
    """A matplotlib ``Figure`` on an ipympl canvas widget; returns ``(figure, canvas)``.

    Parameters
    ----------
    figsize_in : (float, float)
        Width and height, inches.
    dpi : float
        Dots per inch (80 keeps the images sent to the browser small).
    toolbar : bool
        Show ipympl's pan/zoom toolbar (on hover).
    """
    figure = Figure(figsize=figsize_in, dpi=dpi)
    canvas = Canvas(figure)
    with warnings.catch_warnings():  # ipympl's toolbar passes its canvas on to traitlets, which warns
        warnings.filterwarnings("ignore", message="Passing unrecognized arguments", category=DeprecationWarning)
        FigureManager(canvas, next(_numbers))
    canvas.header_visible = False
    canvas.footer_visible = False
    canvas.resizable = False
    canvas.toolbar_visible = "fade-in-fade-out" if toolbar else False
    # The browser sizes the canvas from the widget's ``_size`` state. ipympl (0.10.0) sets it when the
    # canvas itself is displayed (``_repr_mimebundle_``), but inside a box only when the kernel answers
    # the browser's "initialized" message by calling ``manager.resize`` with the figure's size: while a
    # busy ``fleet.run()`` loop holds the kernel, that answer waits and the view stays 0 x 0. Making the
    # same public call now (ipympl turns it into ``_size`` and a resize message) sizes it before any draw.
    canvas.manager.resize(figure.bbox.width, figure.bbox.height)
    return figure, canvas


def settle_layout(figure) -> None:
    """Lay the figure out once (tight) and keep that layout.

    A layout engine re-run on every draw moves equal-aspect axes a little each time, so
    frames would jitter and mouse clicks would map to the wrong metres; call this once
    after the axes are set up.
    """
    figure.tight_layout()
    figure.set_layout_engine("none")


def push(canvas) -> None:
    """Render ``canvas`` now and send the image to the browser (works inside a busy loop)."""
    canvas.draw()
