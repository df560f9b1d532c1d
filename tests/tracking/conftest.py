"""Shared helpers of the tracking tests: moving fleets tracked and scored against the synthetic camera's truth.

The helpers are fixtures (the suite runs with ``--import-mode=importlib``, so test modules cannot
import a sibling helper module); each fixture returns the plain function documented below.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable

import numpy as np
import pytest

from mvp.geometry import Pose, wrap_angle
from mvp.tracking import Tracker
from mvp.tracking.scenes import random_poses
from mvp.vehicle import MICRO_MVP, integrate_ddr


@dataclass(frozen=True)
class FleetScore:
    """The tracker's raw measurements (not the filtered poses) scored against the renderer's ground truth.

    Attributes
    ----------
    expected : int
        Tag sightings fully in view (``frame.visible``), summed over the frames.
    found : int
        Of those, the sightings the tracker measured.
    position_errors_m : numpy.ndarray
        Distance (m) of each measured tag centre from the true one.
    heading_errors_rad : numpy.ndarray
        Signed heading error (rad, wrapped to [-pi, pi)) of each measurement.
    size_errors : numpy.ndarray
        Relative error of the fitted tag size of each measurement (``Measurement.size_error``).
    searched_frames, windowed_frames : int
        Frames the tracker ran the whole-frame search on, and frames it only searched windows of.
    """

    expected: int
    found: int
    position_errors_m: np.ndarray
    heading_errors_rad: np.ndarray
    size_errors: np.ndarray
    searched_frames: int
    windowed_frames: int

    @property
    def recall(self) -> float:
        """Fraction of the visible tag sightings measured (nan when nothing was in view)."""
        return self.found / self.expected if self.expected else math.nan

    @property
    def position_rms_m(self) -> float:
        """Root-mean-square position error (m)."""
        return float(np.sqrt(np.mean(np.square(self.position_errors_m))))

    @property
    def heading_rms_deg(self) -> float:
        """Root-mean-square heading error (degrees)."""
        return float(np.degrees(np.sqrt(np.mean(np.square(self.heading_errors_rad)))))

    @property
    def worst_heading_deg(self) -> float:
        """Largest absolute heading error (degrees)."""
        return float(np.degrees(np.max(np.abs(self.heading_errors_rad))))

    @property
    def mean_size_error(self) -> float:
        """Mean relative tag-size error (positive: tags measured too large)."""
        return float(np.mean(self.size_errors))


def score_tracks(frames_and_tracks: Iterable[tuple]) -> FleetScore:
    """Score ``(frame, track)`` pairs: every tag in ``frame.visible`` against ``frame.truth``."""
    expected = found = searched = windowed = 0
    pos, head, size = [], [], []
    for frame, track in frames_and_tracks:
        searched += bool(track.searched)
        windowed += not track.searched
        for tag in frame.visible:
            expected += 1
            m = track.measurements.get(tag)
            if m is None:
                continue
            found += 1
            t = frame.truth[tag]
            pos.append(math.hypot(m.pose.x - t.x, m.pose.y - t.y))
            head.append(wrap_angle(m.pose.theta - t.theta))
            size.append(m.size_error)
    return FleetScore(expected, found, np.array(pos, float), np.array(head, float), np.array(size, float), searched, windowed)


def drive_arcs(poses: dict[int, Pose], rng: np.random.Generator, dt_s: float) -> dict[int, Pose]:
    """Move each vehicle along a random arc for ``dt_s`` seconds (speeds up to the vehicle's top speed,
    turn rates up to 2 rad/s); draws two numbers from ``rng`` per vehicle, in the order of ``poses``."""
    out = {}
    for k, p in poses.items():
        v = rng.uniform(-1, 1) * MICRO_MVP.max_speed_m_s
        w = rng.uniform(-2, 2)
        x, y, t = integrate_ddr(p.x, p.y, p.theta, v, w, dt_s)
        out[k] = Pose(float(x), float(y), float(t))
    return out


def track_moving_fleets(camera, calibration, *, scene_seeds: Iterable[int], rng: np.random.Generator,
                        n_vehicles: int = 50, frames_per_scene: int = 4, fps: float = 60.0) -> FleetScore:
    """Track random fleets driving random arcs and score the measurements against the truth.

    For each seed a fresh :class:`~mvp.tracking.Tracker` (tag ``i`` = vehicle ``i``) follows a fleet of
    ``n_vehicles`` placed by ``random_poses(n_vehicles, seed=seed, clearance_m=0.01)`` over
    ``frames_per_scene`` frames ``1 / fps`` seconds apart, rendered by ``camera``; between frames every
    vehicle drives an arc (:func:`drive_arcs`). The first frame of a scene is searched whole-frame,
    the next ones near the predictions, so both searches are scored.
    """
    pairs = []
    for seed in scene_seeds:
        poses = random_poses(n_vehicles, seed=seed, clearance_m=0.01)
        tracker = Tracker(calibration, vehicles={i: i for i in range(n_vehicles)})
        for k in range(frames_per_scene):
            frame = camera.render(poses, time_s=k / fps)
            pairs.append((frame, tracker.process(frame)))
            poses = drive_arcs(poses, rng, 1 / fps)
    return score_tracks(pairs)


@pytest.fixture
def moving_fleet_score():
    """:func:`track_moving_fleets`: track random moving fleets and return their :class:`FleetScore`."""
    return track_moving_fleets
