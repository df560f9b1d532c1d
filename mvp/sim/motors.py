"""Motor model of the cheap 120:1 plastic gearmotors, with the faults the paper lists.

Per wheel, a thrust ``u`` in ``[-1, 1]`` becomes a target wheel speed::

    target = g_eff * max_wheel_speed * sign(u) * max(|u| - deadband, 0) / (1 - deadband)
    g_eff  = gain * (1 - drag) * battery(t)

and the wheel follows the target with a first-order lag of time constant
``lag_s`` (exact discretisation), plus multiplicative speed noise. ``gain``
and ``deadband`` are per wheel, ``drag`` (uneven surface drag) per vehicle;
``battery(t)`` falls linearly with the time spent driving (thrust != 0), as the
Li-ion cell's voltage sags over a run.

All randomness comes from the ``numpy.random.Generator`` passed in, so a seed
fixes every fault.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["MotorFaults", "Motors"]


@dataclass(frozen=True)
class MotorFaults:
    """How far the simulated motors are from ideal (distributions the per-wheel values are drawn from).

    Parameters
    ----------
    gain_sigma : float
        Standard deviation of the per-wheel speed gain around 1 (unitless); 0.07 by default.
    gain_limits : tuple of float
        Gains are clipped to this range; (0.85, 1.15).
    deadband_range : tuple of float
        Per-wheel deadband drawn uniformly from this range, thrust units; (0.04, 0.10).
    drag_range : tuple of float
        Per-vehicle fractional speed loss to surface drag, uniform; (0.0, 0.04).
    lag_s : float
        First-order motor time constant, seconds; 0.05.
    battery_drain_per_hour : float
        Fractional speed lost per hour of driving as the cell discharges; 0.06.
    speed_noise : float
        Standard deviation of the multiplicative wheel-speed noise per step; 0.02.
    """

    gain_sigma: float = 0.07
    gain_limits: tuple[float, float] = (0.85, 1.15)
    deadband_range: tuple[float, float] = (0.04, 0.10)
    drag_range: tuple[float, float] = (0.0, 0.04)
    lag_s: float = 0.05
    battery_drain_per_hour: float = 0.06
    speed_noise: float = 0.02

    @classmethod
    def ideal(cls) -> "MotorFaults":
        """Perfect motors: unit gain, no deadband, no drag, no lag, no drain, no noise."""
        return cls(0.0, (1.0, 1.0), (0.0, 0.0), (0.0, 0.0), 0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        _nonneg("gain_sigma", self.gain_sigma)
        _nonneg("lag_s", self.lag_s)
        _nonneg("battery_drain_per_hour", self.battery_drain_per_hour)
        _nonneg("speed_noise", self.speed_noise)
        lo, hi = self.gain_limits
        if not (0 < lo <= hi):
            raise ValueError(f"gain_limits must satisfy 0 < low <= high; got {self.gain_limits!r}")
        lo, hi = self.deadband_range
        if not (0 <= lo <= hi < 1):
            raise ValueError(f"deadband_range must satisfy 0 <= low <= high < 1 (thrust units); got {self.deadband_range!r}")
        lo, hi = self.drag_range
        if not (0 <= lo <= hi < 1):
            raise ValueError(f"drag_range must satisfy 0 <= low <= high < 1; got {self.drag_range!r}")


class Motors:
    """The motors of N vehicles: true per-wheel parameters and wheel-speed state.

    Parameters
    ----------
    n : int
        Number of vehicles.
    max_wheel_speed_rad_s : float
        Ideal wheel speed at full thrust.
    faults : MotorFaults
        Fault distributions.
    rng : numpy.random.Generator
        Source of the drawn parameters and of the per-step noise.

    Attributes
    ----------
    gain : numpy.ndarray, shape (N, 2)
        True speed gain of the [left, right] wheel.
    deadband : numpy.ndarray, shape (N, 2)
        True deadband, thrust units.
    drag : numpy.ndarray, shape (N,)
        Fractional speed loss to surface drag.
    driven_s : numpy.ndarray, shape (N,)
        Time each vehicle has spent with a non-zero thrust (drains the battery).
    speed_rad_s : numpy.ndarray, shape (N, 2)
        Current wheel speeds.
    scale : numpy.ndarray, shape (N, 2)
        Target wheel speed (rad/s) per unit of thrust beyond the deadband, battery included
        (refreshed once per simulated second of :meth:`finish`).
    """

    def __init__(self, n: int, max_wheel_speed_rad_s: float, faults: MotorFaults, rng: np.random.Generator) -> None:
        self.faults = faults
        self.max_wheel_speed_rad_s = float(max_wheel_speed_rad_s)
        self._rng = rng
        lo, hi = faults.gain_limits
        self.gain = np.clip(1.0 + faults.gain_sigma * rng.standard_normal((n, 2)), lo, hi)
        self.deadband = rng.uniform(*faults.deadband_range, size=(n, 2))
        self.drag = rng.uniform(*faults.drag_range, size=n)
        self.driven_s = np.zeros(n)
        self.speed_rad_s = np.zeros((n, 2))
        self._noisy = faults.speed_noise > 0
        self._noise_block = np.empty((0, n, 2))
        self._noise_next = 0
        self._refresh()

    def battery_factor(self) -> np.ndarray:
        """Fraction of full speed the cell still gives each vehicle, shape (N,)."""
        return np.clip(1.0 - self.faults.battery_drain_per_hour * self.driven_s / 3600.0, 0.0, 1.0)

    def effective_gain(self) -> np.ndarray:
        """``gain * (1 - drag) * battery`` per wheel now, shape (N, 2): what a calibration should find."""
        return self.gain * ((1.0 - self.drag) * self.battery_factor())[:, None]

    def _refresh(self) -> None:
        # speed per unit of thrust beyond the deadband; the battery term changes by ~1e-5 a second,
        # so it is refreshed once per simulated second rather than every step
        self.scale = self.effective_gain() * self.max_wheel_speed_rad_s / (1.0 - self.deadband)
        self._since_refresh_s = 0.0

    def target_speed(self, thrust: np.ndarray) -> np.ndarray:
        """Steady-state wheel speeds (rad/s) for thrusts of shape (N, 2), without noise."""
        mag = np.abs(thrust) - self.deadband
        np.maximum(mag, 0.0, out=mag)
        mag *= self.scale
        return np.copysign(mag, thrust)

    def noise_draws(self) -> np.ndarray:
        """This step's standard-normal speed-noise draws, shape (N, 2); empty without noise.

        Drawn 64 steps at a time: one generator call instead of one per step.
        """
        if not self._noisy:
            return _NO_NOISE
        if self._noise_next >= len(self._noise_block):
            self._noise_block = self._rng.standard_normal((64, *self.gain.shape))
            self._noise_next = 0
        self._noise_next += 1
        return self._noise_block[self._noise_next - 1]

    def lag_weights(self, dt_s: float) -> tuple[float, float]:
        """``(decay, mean_weight)`` of the first-order lag over a step of ``dt_s`` seconds (0, 0 without lag).

        Over the step the wheel speed goes from ``s`` to ``target + (s - target) * decay`` and
        averages ``target + (s - target) * mean_weight``.
        """
        lag = self.faults.lag_s
        if lag <= 0:
            return 0.0, 0.0
        decay = math.exp(-dt_s / lag)
        return decay, (lag / dt_s) * (1.0 - decay)

    def prepare(self, dt_s: float):
        """Per-step inputs of the numpy step: ``(scale, noise, decay, mean_weight)``.

        Speed per unit thrust beyond the deadband (N, 2), this step's standard-normal noise
        draws (:meth:`noise_draws`), and the lag's weights for ``dt_s`` (:meth:`lag_weights`).
        """
        return (self.scale, self.noise_draws(), *self.lag_weights(dt_s))

    def finish(self, thrust: np.ndarray, dt_s: float, drained: bool = False) -> None:
        """Book-keeping after a step: battery drain while driving.

        ``drained``: the compiled step has already added the driving time to :attr:`driven_s`.
        """
        if self.faults.battery_drain_per_hour > 0:
            if not drained:
                self.driven_s += dt_s * ((thrust[:, 0] != 0.0) | (thrust[:, 1] != 0.0))
            self._since_refresh_s += dt_s
            if self._since_refresh_s >= 1.0:
                self._refresh()

    def step(self, thrust: np.ndarray, dt_s: float) -> np.ndarray:
        """Advance the wheel speeds by ``dt_s`` under ``thrust`` (N, 2); return the mean speed over the step.

        The mean (not the end value) over the step is what moves the vehicle; for
        a first-order lag it is exact for a constant target.
        """
        scale, noise, decay, mean_w = self.prepare(dt_s)
        mag = np.abs(thrust) - self.deadband
        np.maximum(mag, 0.0, out=mag)
        mag *= scale
        target = np.copysign(mag, thrust)
        if self.faults.speed_noise > 0:
            target *= 1.0 + self.faults.speed_noise * noise
        if self.faults.lag_s > 0:
            gap = self.speed_rad_s - target
            mean = target + gap * mean_w
            self.speed_rad_s = target + gap * decay
        else:
            self.speed_rad_s = mean = target
        self.finish(thrust, dt_s)
        return mean

    def halt(self) -> None:
        """Zero the wheel speeds at once (used when a vehicle is teleported)."""
        self.speed_rad_s[:] = 0.0


_NO_NOISE = np.zeros((0, 2))
_NO_NOISE.flags.writeable = False


def _nonneg(name: str, value: float) -> None:
    if not (math.isfinite(value) and value >= 0):
        raise ValueError(f"MotorFaults.{name} must be a finite number >= 0; got {value!r}")
