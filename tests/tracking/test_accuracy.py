"""Accuracy on synthetic 1920x1080 frames with 50 vehicles, scored against the renderer's ground truth."""

import math

import numpy as np
import pytest

from mvp.geometry import Pose, wrap_angle
from mvp.sim.camera import SyntheticCamera
from mvp.tracking import Calibration, Tracker
from mvp.tracking.scenes import random_poses
from mvp.vehicle import MICRO_MVP


def test_fifty_vehicles_1080p_recall_and_accuracy(moving_fleet_score):
    """Recall >= 99.5 %, position RMS <= 2 mm, heading RMS <= 0.5 deg, default distortion and noise.

    Three random fleets of 50, each tracked over four moving frames (so both the whole-frame
    search and the windowed search near predictions are scored): 600 tag sightings.
    """
    cam = SyntheticCamera(seed=11)
    assert cam.geometry.image_size == (1920, 1080)
    assert np.any(cam.geometry.dist_coeffs != 0) and cam.effects.noise_sigma > 0 and cam.effects.blur_sigma_px > 0
    cal = Calibration.from_geometry(cam.geometry, MICRO_MVP.tag_height_m)
    s = moving_fleet_score(cam, cal, scene_seeds=(100, 101, 102), rng=np.random.default_rng(5))
    assert s.expected >= 590  # nearly every tag is fully in view
    assert s.windowed_frames >= 6 and s.searched_frames >= 3
    assert s.recall >= 0.995, f"recall {s.recall:.4f}"
    assert s.position_rms_m <= 0.002, f"position RMS {s.position_rms_m * 1000:.3f} mm"
    assert s.heading_rms_deg <= 0.5, f"heading RMS {s.heading_rms_deg:.3f} deg"


def test_filtered_poses_match_truth_and_vehicle_ids_are_mapped():
    """The reported (filtered) poses carry the configured vehicle ids and match the truth."""
    cam = SyntheticCamera(seed=3)
    cal = Calibration.from_geometry(cam.geometry, MICRO_MVP.tag_height_m)
    poses = random_poses(8, seed=9)
    mapping = {tag: 100 + tag for tag in poses}
    tracker = Tracker(cal, vehicles=mapping)
    track = tracker.process(cam.render(poses))
    assert set(track.vehicles) == set(mapping.values())
    for tag, p in poses.items():
        e = track.vehicles[mapping[tag]]
        assert e.seen and e.pose is not None
        assert e.pose.distance_to(p) < 0.002
        assert abs(wrap_angle(e.pose.theta - p.theta)) < math.radians(1)


def test_wrong_tag_plane_height_would_cost_millimetres():
    """Measuring on the floor plane instead of the tag plane is visibly wrong near the edges (why the
    calibration carries the tag height), while the right plane is sub-millimetre."""
    cam = SyntheticCamera(seed=4)
    poses = {0: Pose(0.12, 0.1, 0.3), 1: Pose(1.38, 0.8, -2.0)}
    frame = cam.render(poses)
    right = Tracker(Calibration.from_geometry(cam.geometry, MICRO_MVP.tag_height_m), vehicles={0: 0, 1: 1})
    track = right.process(frame)
    cal_floor = Calibration.from_geometry(cam.geometry, 0.0)
    for tag, p in poses.items():
        good = track.measurements[tag].pose
        xy_floor = cal_floor.pixels_to_plane(track.measurements[tag].corners_px).mean(axis=0)
        assert good.distance_to(p) < 0.001
        assert math.hypot(xy_floor[0] - p.x, xy_floor[1] - p.y) > 0.02


@pytest.mark.parametrize("dictionary", ["DICT_APRILTAG_36h11"])
def test_other_dictionary_end_to_end(dictionary):
    """The dictionary is a parameter everywhere: AprilTag 36h11 tags render and track too."""
    from mvp.tracking import DetectorConfig, TrackerConfig

    cam = SyntheticCamera(seed=8, dictionary=dictionary)
    cal = Calibration.from_geometry(cam.geometry, MICRO_MVP.tag_height_m)
    poses = {7: Pose(0.5, 0.4, 0.2), 300: Pose(1.0, 0.5, 2.5)}
    tracker = Tracker(cal, vehicles={7: 7, 300: 300}, config=TrackerConfig(detector=DetectorConfig(dictionary=dictionary)))
    track = tracker.process(cam.render(poses))
    assert track.seen == {7, 300}
    for tag, p in poses.items():
        assert track.vehicles[tag].pose.distance_to(p) < 0.002


def test_any_tag_mode_discovers_vehicles():
    """``vehicles=None`` tracks every tag seen, vehicle id = tag id; unseen ids are not reported at all."""
    cam = SyntheticCamera(seed=12)
    tracker = Tracker(Calibration.from_geometry(cam.geometry, MICRO_MVP.tag_height_m))
    track = tracker.process(cam.render({4: Pose(0.3, 0.3, 0.0), 17: Pose(1.2, 0.7, 1.0)}))
    assert set(track.vehicles) == {4, 17} and track.seen == {4, 17}
    # a second later (a gap longer than the filter bridges), only 4 is there: found again by the
    # whole-frame search within `lost_search_every` frames; 17 is reported without a pose
    for k in range(tracker.config.lost_search_every):
        track = tracker.process(cam.render({4: Pose(0.3, 0.3, 0.0)}, time_s=1.0 + k / 30))
        assert track.vehicles[17].pose is None and not track.vehicles[17].seen
    assert track.vehicles[4].seen
