"""What the overhead camera and tracker report, modelled without rendering images.

The simulated fleet's ``poses()`` returns measurements, not the truth: frames
are captured at the camera rate, delivered ``latency_frames`` frames later,
with Gaussian position and heading noise, and each vehicle is occasionally
missed (then it is reported as not seen, never at its old pose). For image-level
tracking against real markers see :mod:`mvp.sim.camera`.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .kernel import HAVE_NUMBA
from .kernel import frame_poses as compiled_frame_poses

__all__ = ["CameraModel", "Frame", "MeasurementModel"]

_BLOCK = 32  # frames whose random numbers are drawn together
_NO_NOISE = np.zeros((0, 3))
_NO_NOISE.flags.writeable = False


def _frame_poses_numpy(x, y, th, x0, y0, th0, a, noise, out):
    """numpy twin of :func:`mvp.sim.kernel.frame_poses` (used where numba is missing)."""
    dth = np.remainder(th - th0 + np.pi, 2.0 * np.pi) - np.pi
    out[:, 0], out[:, 1], out[:, 2] = x0 + a * (x - x0), y0 + a * (y - y0), th0 + a * dth
    if noise.shape[0]:
        out += noise
    np.remainder(out[:, 2] + np.pi, 2.0 * np.pi, out=out[:, 2])
    out[:, 2] -= np.pi
    return out


frame_poses = compiled_frame_poses if HAVE_NUMBA else _frame_poses_numpy


@dataclass(frozen=True)
class CameraModel:
    """Statistics of the tracked poses.

    Parameters
    ----------
    rate_hz : float or None
        Frame rate; 60 by default (a C920 at 720p). ``None``: every ``poses()`` call sees the present.
    latency_frames : int
        Frames between capture and delivery; 1 by default.
    position_noise_m : float
        Standard deviation of the x and y error, metres; 0.001.
    heading_noise_rad : float
        Standard deviation of the heading error, radians; 0.005 (about 0.3 degrees).
    dropout : float
        Probability that a vehicle is missed in a frame; 0.003.
    """

    rate_hz: float | None = 60.0
    latency_frames: int = 1
    position_noise_m: float = 0.001
    heading_noise_rad: float = 0.005
    dropout: float = 0.003

    @classmethod
    def ideal(cls) -> "CameraModel":
        """Noise-free, instant, never misses: ``poses()`` returns the true poses."""
        return cls(rate_hz=None, latency_frames=0, position_noise_m=0.0, heading_noise_rad=0.0, dropout=0.0)

    def __post_init__(self) -> None:
        if self.rate_hz is not None and not (math.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise ValueError(f"CameraModel.rate_hz must be > 0 or None; got {self.rate_hz!r}")
        if not (isinstance(self.latency_frames, int) and self.latency_frames >= 0):
            raise ValueError(f"CameraModel.latency_frames must be an int >= 0; got {self.latency_frames!r}")
        for name in ("position_noise_m", "heading_noise_rad"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) >= 0):
                raise ValueError(f"CameraModel.{name} must be >= 0; got {getattr(self, name)!r}")
        if not (0 <= self.dropout < 1):
            raise ValueError(f"CameraModel.dropout must be in [0, 1); got {self.dropout!r}")

    @property
    def period_s(self) -> float | None:
        """Seconds between frames (None for the ideal camera)."""
        return None if self.rate_hz is None else 1.0 / self.rate_hz


class Frame(NamedTuple):
    """One tracked frame: poses of all vehicles at ``time_s``, with a seen mask (rows in fleet order).

    A named tuple rather than a dataclass: one is made per camera frame, and it is the
    cheapest immutable record to build.
    """

    time_s: float
    xyt: np.ndarray  # (N, 3)
    seen: np.ndarray  # (N,) bool


class MeasurementModel:
    """Turns true poses into delivered frames following a :class:`CameraModel`."""

    def __init__(self, model: CameraModel, n: int, rng: np.random.Generator) -> None:
        self.model = model
        self.period_s = model.period_s  # seconds between frames; None for the ideal camera
        self.n = n
        self._rng = rng
        self._pending: deque[Frame] = deque()
        self._next_capture_s = 0.0
        self.delivered: Frame | None = None
        self.frames_captured = 0
        noisy = model.position_noise_m > 0 or model.heading_noise_rad > 0
        self._sigma = (
            np.array([model.position_noise_m, model.position_noise_m, model.heading_noise_rad]) if noisy else None
        )
        self._block_next = _BLOCK
        self._noise = self._seen = None
        self._all_seen = np.ones(n, dtype=bool)
        self._all_seen.flags.writeable = False

    def capture(self, time_s: float, x: np.ndarray, y: np.ndarray, theta: np.ndarray, previous=None) -> None:
        """Capture the frames due up to ``time_s`` (call after every physics step).

        ``previous`` is ``(time_s, x, y, theta)`` before the step: a frame due inside the
        step is taken at its exact time by interpolating between the two states, so frame
        times are those of a real camera, not of the physics step.
        """
        period = self.period_s
        if period is None:
            return
        while time_s + 1e-12 >= self._next_capture_s:
            due = self._next_capture_s
            if previous is not None and previous[0] < due < time_s:
                t0, x0, y0, th0 = previous
                self._take(due, x, y, theta, (x0, y0, th0), (due - t0) / (time_s - t0))
            else:
                self._take(max(due, time_s) if previous is None else due, x, y, theta)
            self._next_capture_s = due + period

    def _take(self, time_s: float, x: np.ndarray, y: np.ndarray, theta: np.ndarray,
              start=None, fraction: float = 1.0) -> None:
        """Capture a frame at ``time_s`` of the state ``fraction`` of the way from ``start`` to ``(x, y, theta)``."""
        noise, seen = self._draw()
        x0, y0, th0 = (x, y, theta) if start is None else start
        xyt = frame_poses(x, y, theta, x0, y0, th0, float(fraction), noise, np.empty((self.n, 3)))
        self._deliver(time_s, xyt, seen)

    def _draw(self) -> tuple[np.ndarray, np.ndarray]:
        """The next frame's pose noise (N, 3; empty for none) and seen mask (N,)."""
        m = self.model
        if self._block_next >= _BLOCK:  # random numbers for _BLOCK frames at a time: one generator call each
            self._noise = self._rng.standard_normal((_BLOCK, self.n, 3)) * self._sigma if self._sigma is not None else None
            self._seen = self._rng.random((_BLOCK, self.n)) >= m.dropout if m.dropout > 0 else None
            self._block_next = 0
        k = self._block_next
        self._block_next += 1
        noise = self._noise[k] if self._noise is not None else _NO_NOISE
        seen = self._seen[k] if self._seen is not None else self._all_seen
        return noise, seen

    def _deliver(self, time_s: float, xyt: np.ndarray, seen: np.ndarray) -> None:
        self._pending.append(Frame(time_s, xyt, seen))
        self.frames_captured += 1
        while len(self._pending) > self.model.latency_frames:
            self.delivered = self._pending.popleft()

    # -- frames computed by the compiled physics step ------------------------------------------------
    def frame_in_step(self, start_s: float, end_s: float) -> float | None:
        """Where in the step ``(start_s, end_s]`` its one due frame is taken, for the compiled step.

        Returns -1.0 when no frame is due, the fraction of the step (as :meth:`capture`
        would interpolate) when exactly one is, and None when more than one is due (the
        caller then uses :meth:`capture`).
        """
        period = self.period_s
        due = self._next_capture_s
        if period is None or end_s + 1e-12 < due:
            return -1.0
        if end_s + 1e-12 >= due + period:
            return None
        return (due - start_s) / (end_s - start_s) if start_s < due < end_s else 1.0

    def open_frame(self) -> tuple[np.ndarray, np.ndarray]:
        """The noise (N, 3) and a new pose buffer (N, 3) for the frame :meth:`frame_in_step` announced."""
        noise, self._open_seen = self._draw()
        return noise, np.empty((self.n, 3))

    def close_frame(self, xyt: np.ndarray) -> None:
        """Deliver the frame opened with :meth:`open_frame`, its poses filled in ``xyt``."""
        due = self._next_capture_s
        self._deliver(due, xyt, self._open_seen)
        self._next_capture_s = due + self.period_s

    def latest(self, time_s: float, x: np.ndarray, y: np.ndarray, theta: np.ndarray) -> Frame | None:
        """The newest delivered frame; for the ideal camera, the present truth."""
        if self.period_s is None:
            return Frame(time_s, np.stack([x, y, theta], axis=1), np.ones(self.n, dtype=bool))
        return self.delivered

    @property
    def next_capture_s(self) -> float:
        """When the next frame is due, seconds (infinite for the ideal camera)."""
        return float("inf") if self.period_s is None else self._next_capture_s

    def prime(self, time_s: float, x: np.ndarray, y: np.ndarray, theta: np.ndarray) -> None:
        """Forget pending frames and fill the pipeline with frames of the present (vehicles at rest).

        Called at start-up and after a teleport, so ``poses()`` has an answer at once and no
        frame shows a vehicle in two places.
        """
        self._pending.clear()
        self.delivered = None
        if self.period_s is None:
            return
        for _ in range(self.model.latency_frames + 1):
            self._take(time_s, x, y, theta)
        self._next_capture_s = time_s + self.period_s
