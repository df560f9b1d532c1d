"""Plots of quantities over time (tracking errors, speeds), updated as a run goes.

Example
-------
>>> plot = TimePlot(["cross_track_m"], ylabel="error (m)")     # doctest: +SKIP
>>> for t in fleet.run(hz=30, seconds=10):
...     plot.add(t, cross_track_m=err)
>>> plot.draw()
"""

from __future__ import annotations

import math
from typing import Sequence

import ipywidgets as widgets
import numpy as np

from .canvas import push, settle_layout, widget_figure

__all__ = ["TimePlot"]


class TimePlot:
    """Lines of named series against fleet time, redrawn ``fps`` times per second of plotted time.

    Parameters
    ----------
    series : sequence of str
        Series names (put the unit in the name, e.g. ``heading_rad``); one line each.
    ylabel : str
    window_s : float, optional
        Show only the last ``window_s`` seconds (the data are all kept).
    fps : float
        Redraws per second of plotted time (> 0).
    title : str, optional
    """

    def __init__(self, series: Sequence[str], ylabel: str = "", window_s: float | None = None, fps: float = 5.0,
                 title: str | None = None, size_in: tuple[float, float] = (6.5, 2.6)) -> None:
        series = list(series)
        if not series or not all(isinstance(s, str) and s for s in series):
            raise ValueError(f"series must be a non-empty list of names; got {series!r}")
        if len(set(series)) != len(series):
            raise ValueError(f"series names must be unique; got {series!r}")
        if window_s is not None and not (math.isfinite(window_s) and window_s > 0):
            raise ValueError(f"window_s must be > 0 seconds or None; got {window_s!r}")
        if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0):
            raise ValueError(f"fps must be > 0 redraws per second; got {fps!r}")
        self.series, self.window_s, self.fps = series, window_s, float(fps)
        self.figure, self.canvas = widget_figure(size_in)
        self.ax = self.figure.add_subplot()
        self.ax.set_xlabel("t (s)")
        self.ax.set_ylabel(ylabel)
        self.ax.grid(True, alpha=0.3)
        if title:
            self.ax.set_title(title)
        self._t: list[float] = []
        self._v: dict[str, list[float]] = {s: [] for s in series}
        self._lines = {s: self.ax.plot([], [], label=s)[0] for s in series}
        if len(series) > 1:
            self.ax.legend(loc="upper right", fontsize=8)
        self.ax.set_ylim(-1.0, 1.0)  # until the first samples arrive ...
        self.ax.set_autoscaley_on(True)  # ... then the y range follows the data (set_ylim turned it off)
        settle_layout(self.figure)
        self._last_draw_t = -math.inf
        self.canvas.add_class("mvp-time-plot")
        self.widget = widgets.VBox([self.canvas])
        push(self.canvas)

    def add(self, t_s: float, **values: float) -> None:
        """Append one sample at time ``t_s`` (seconds); series not given get NaN (a gap)."""
        unknown = set(values) - set(self.series)
        if unknown:
            raise ValueError(f"unknown series {sorted(unknown)}; this plot has {self.series}")
        if self._t and t_s < self._t[-1]:
            raise ValueError(f"samples must come in time order; got t_s={t_s} after {self._t[-1]}")
        self._t.append(float(t_s))
        for s in self.series:
            self._v[s].append(float(values.get(s, math.nan)))
        if t_s - self._last_draw_t >= 1.0 / self.fps - 1e-9:
            self.draw()

    def clear(self) -> None:
        """Forget every sample (for a new run) and redraw."""
        self._t.clear()
        for values in self._v.values():
            values.clear()
        self._last_draw_t = -math.inf
        self.draw()

    def data(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """``(times_s, values)`` of one series."""
        if name not in self._v:
            raise ValueError(f"unknown series {name!r}; this plot has {self.series}")
        return np.array(self._t), np.array(self._v[name])

    def draw(self) -> None:
        """Redraw now with every sample so far."""
        t = np.array(self._t)
        for s, line in self._lines.items():
            line.set_data(t, np.array(self._v[s]))
        if len(t):
            lo = t[-1] - self.window_s if self.window_s else t[0]
            self.ax.set_xlim(lo, max(t[-1], lo + 1e-3))
            self.ax.relim()
            self.ax.autoscale_view(scalex=False)
            self._last_draw_t = float(t[-1])
        push(self.canvas)

    def _repr_mimebundle_(self, **kwargs):
        return self.widget._repr_mimebundle_(**kwargs)
