"""Drive one vehicle with two thrust sliders while the live view shows it (the STOP button ends it).

Example
-------
>>> pad = Teleop(fleet, vid=1)          # doctest: +SKIP
>>> pad.start()                          # drive; move the sliders; press STOP
"""

from __future__ import annotations

import math

import ipywidgets as widgets

from typing import Callable

from ..radio.teleop import KEY_HELP, TeleopState
from ..vehicle import thrusts_to_twist
from .controls import LiveRunner, StopButton, ThrustSliders
from .live import LiveArena

__all__ = ["Teleop", "KeyPad", "describe_thrusts"]


def describe_thrusts(left: float, right: float, spec) -> str:
    """One line about the motion ideal motors would give: speed, turn rate and circle radius."""
    v, w = thrusts_to_twist(left, right, spec)
    if abs(w) < 1e-12:
        radius = "straight line" if abs(v) > 1e-12 else "standing still"
    elif abs(v) < 1e-12:
        radius = "spinning on the spot"
    else:
        radius = f"circle of radius {v / w:+.3f} m"
    return f"v = {v:+.3f} m/s, omega = {w:+.2f} rad/s: {radius}"


class Teleop:
    """Thrust sliders, a live arena view and a STOP button driving one vehicle.

    Parameters
    ----------
    fleet : Fleet
    vid : int, optional
        The vehicle to drive (the first one by default).
    cap : float
        Slider range ``[-cap, cap]``.
    hz : float
        Control rate, ticks per second.
    seconds : float, optional
        How long :meth:`start` drives, fleet seconds (``None``: until STOP).
    live : LiveArena, optional
        Use this view instead of a new one.

    Attributes
    ----------
    sliders : ThrustSliders
    stop_button : StopButton
    runner : LiveRunner
    live : LiveArena
    widget : ipywidgets.HBox
    """

    def __init__(self, fleet, vid: int | None = None, cap: float = 1.0, hz: float = 30.0,
                 seconds: float | None = None, live: LiveArena | None = None, left: float = 0.4,
                 right: float = 0.6) -> None:
        self.fleet = fleet
        self.vid = fleet.ids[0] if vid is None else vid
        if self.vid not in fleet.ids:
            raise ValueError(f"vid must be one of the fleet's ids {fleet.ids}; got {vid!r}")
        self.live = live if live is not None else LiveArena(fleet, size_in=5.0)
        self.readout = widgets.HTML()
        self.sliders = ThrustSliders(left=left, right=right, cap=cap, on_change=lambda _v: self._describe())
        for slider in self.sliders.sliders.values():
            slider.layout.width = "330px"
        self.runner = LiveRunner(fleet, self._control, hz=hz, seconds=seconds, live=self.live)
        self.stop_button = StopButton(fleet, self.runner)
        self._describe()
        side = widgets.VBox([widgets.HTML(f"<b>vehicle {self.vid}</b>"), self.sliders.widget, self.readout,
                             self.stop_button.widget], layout=widgets.Layout(flex="0 0 auto", width="360px", margin="0 0 0 12px"))
        self.widget = widgets.HBox([self.live.widget, side], layout=widgets.Layout(flex_flow="row wrap"))

    def _describe(self) -> None:
        left, right = self.sliders.value
        self.readout.value = f"<code>{describe_thrusts(left, right, self.fleet.spec)}</code>"

    def _control(self, _t: float) -> None:
        self.fleet.drive({self.vid: self.sliders.value})

    def start(self) -> "Teleop":
        """Start driving in the background (returns at once; the sliders act while it runs)."""
        self.runner.start()
        return self

    async def wait(self) -> int:
        """``await pad.wait()``: until the run ends (its duration, or STOP); returns the ticks run."""
        return await self.runner.wait()

    def _repr_mimebundle_(self, **kwargs):
        return self.widget._repr_mimebundle_(**kwargs)


class KeyPad:
    """Buttons for the teleoperation keys (w a s d, space) that steer a :class:`Teleop`'s sliders.

    Each press goes through a :class:`~mvp.radio.teleop.TeleopState` (the same key logic as
    ``mvp radio teleop`` in a terminal), moves the sliders to its thrusts, and shows
    ``describe(left, right)`` (HTML, e.g. the bytes of the radio frame) under the buttons.

    Parameters
    ----------
    teleop : Teleop
        The pad whose sliders the keys move.
    step : float
        Speed or turn change per key press, unitless in (0, 1].
    cap : float
        Largest thrust the keys command, in (0, 1].
    describe : callable, optional
        ``describe(left, right) -> str`` (HTML) shown after each press; the thrusts by default.

    Attributes
    ----------
    state : TeleopState
    readout : ipywidgets.HTML
    widget : ipywidgets.VBox
        Key help, the buttons, the readout and the teleop pad.
    """

    KEYS = (("w", "w faster"), ("a", "a left"), ("s", "s slower"), ("d", "d right"), (" ", "space stop"))

    def __init__(self, teleop: Teleop, step: float = 0.1, cap: float = 0.7,
                 describe: Callable[[float, float], str] | None = None) -> None:
        self.teleop = teleop
        self.state = TeleopState(step=step, cap=cap)
        self.describe = describe if describe is not None else (
            lambda left, right: f"<code>({left:+.2f}, {right:+.2f})</code>")
        self.readout = widgets.HTML()
        self.buttons = []
        for key, label in self.KEYS:
            button = widgets.Button(description=label, layout=widgets.Layout(width="90px"))
            button.on_click(lambda _button, key=key: self.press(key))
            self.buttons.append(button)
        self.show()
        help_text = KEY_HELP.replace("   q: quit", "")
        self.widget = widgets.VBox([widgets.HTML(help_text), widgets.HBox(self.buttons), self.readout, teleop.widget])

    def press(self, key: str) -> tuple[float, float]:
        """Apply one key (``"w"``, ``"a"``, ``"s"``, ``"d"`` or ``" "``); returns the new ``(left, right)``."""
        if not self.state.press(key):
            raise ValueError(f"press(): unknown key {key!r}; the keys are w, a, s, d and space")
        left, right = self.state.thrusts()
        self.teleop.sliders.set(**{"left thrust": left, "right thrust": right})
        self.show()
        return left, right

    def show(self) -> None:
        """Refresh the readout for the sliders' current thrusts."""
        self.readout.value = self.describe(*self.teleop.sliders.value)

    def _repr_mimebundle_(self, **kwargs):
        return self.widget._repr_mimebundle_(**kwargs)
