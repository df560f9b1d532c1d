"""Corner refinement scaled to the marker's cells: 1280x720 accuracy against the renderer's ground truth."""

import numpy as np
import pytest

from mvp.sim.camera import CameraGeometry, SyntheticCamera
from mvp.tracking import Calibration, DetectorConfig, TagDetector, Tracker
from mvp.tracking.markers import marker_cells, refinement_window_px
from mvp.tracking.scenes import random_poses
from mvp.tracking.tracker import smallest_tag_side_px
from mvp.vehicle import MICRO_MVP

HD = (1280, 720)


@pytest.fixture(scope="module")
def cam720():
    return SyntheticCamera(CameraGeometry.overhead(image_size=HD), seed=11)


def _side_px(corners):
    c = np.asarray(corners, float).reshape(-1, 4, 2)
    return np.linalg.norm(c - np.roll(c, 1, axis=1), axis=2).mean(axis=1)


def test_window_is_about_half_a_cell_and_never_reaches_the_next_edge():
    cells = marker_cells("DICT_4X4_50")
    assert cells == 6 and marker_cells("DICT_APRILTAG_36h11") == 8
    side = np.linspace(18.0, 120.0, 400)  # cells of 3 to 20 px
    w = refinement_window_px(side, cells)
    cell = side / cells
    assert np.all(np.abs(w - cell / 2) <= 0.5 + 1e-9)  # half a cell, rounded
    assert np.all(w <= cell - 1.0)  # the window stays a pixel clear of the next edge, one cell in
    assert np.all(np.diff(w) >= 0) and w.max() == 10  # grows with the marker, capped
    # the tag sizes of the default camera: 720p cells of 4.4 px, 1080p of 6.6 px
    assert refinement_window_px([26.4, 39.5], cells).tolist() == [2, 3]
    with pytest.raises(ValueError, match="window_cells"):
        refinement_window_px(30.0, cells, window_cells=1.5)
    with pytest.raises(ValueError, match="cells"):
        refinement_window_px(30.0, 2)
    with pytest.raises(ValueError, match="subpix_window_cells"):
        DetectorConfig(subpix_window_cells=0.0)
    with pytest.raises(ValueError, match="subpix_window_px"):
        DetectorConfig(subpix_window_px=0)


def test_search_resolution_follows_the_smallest_tag_in_view():
    """Half resolution keeps 3 px cells at 1080p; at 720p it would not, so the search runs at full resolution."""
    cal1080 = Calibration.from_geometry(CameraGeometry.overhead(), MICRO_MVP.tag_height_m)
    cal720 = Calibration.from_geometry(CameraGeometry.overhead(image_size=HD), MICRO_MVP.tag_height_m)
    s1080 = smallest_tag_side_px(cal1080, MICRO_MVP.tag_size_m)
    s720 = smallest_tag_side_px(cal720, MICRO_MVP.tag_size_m)
    # an independent estimate: focal length x tag size / distance, the farthest corner of the view
    # being about 1.2 m from the camera (1 m up, 0.8 m out), the nearest 0.94 m straight below
    for cal, side in ((cal1080, s1080), (cal720, s720)):
        f = cal.intrinsics.camera_matrix[0, 0]
        assert f * MICRO_MVP.tag_size_m / 1.25 < side < f * MICRO_MVP.tag_size_m / 0.94
    assert s720 == pytest.approx(s1080 * 1280 / 1920, rel=0.02)
    assert Tracker(cal1080).search_scale == 0.5
    assert Tracker(cal720).search_scale == 1.0


def test_720p_corners_match_the_projected_truth(cam720):
    """Whole-frame search on 1280x720: every tag found, corners within a third of a pixel (RMS), tags not shrunk.

    A fixed 4 px window (the 1080p setting) reaches across the 4.4 px cells: its corners are pulled
    to the marker's inner edges or left unrefined (the tracker used to reject most 720p tags).
    """
    poses = random_poses(50, seed=31, clearance_m=0.01)
    frame = cam720.render(poses)
    found = TagDetector().search(frame.image, scale=1.0)
    assert set(found) == set(frame.visible) and len(found) >= 48
    tags = sorted(found)
    got = np.stack([found[t] for t in tags])
    truth = np.stack([cam720.geometry.project(cam720.tag_corners(poses[t])) for t in tags])
    rms = float(np.sqrt(np.mean(np.sum((got - truth) ** 2, axis=2))))
    shrink = float(np.mean(_side_px(got) / _side_px(truth) - 1))
    assert rms < 0.35, f"corner RMS {rms:.3f} px"
    assert abs(shrink) < 0.025, f"tags measure {shrink:+.2%}"
    fixed = TagDetector(DetectorConfig(subpix_window_px=4)).search(frame.image, scale=1.0)
    old = np.stack([fixed[t] for t in tags if t in fixed])
    old_truth = np.stack([truth[k] for k, t in enumerate(tags) if t in fixed])
    old_rms = float(np.sqrt(np.mean(np.sum((old - old_truth) ** 2, axis=2))))
    assert old_rms > 2 * rms, f"a fixed 4 px window: corner RMS {old_rms:.3f} px"


def test_fifty_vehicles_720p_recall_and_accuracy(cam720, moving_fleet_score):
    """The tracker on 1280x720 frames (search and windowed frames): the 1080p goals hold at 720p too.

    Recall >= 99.5 %, position RMS <= 2 mm, heading RMS <= 0.5 deg, no heading off by more than
    1.5 deg, and the fitted tag size within 2.5 % of the true one.
    """
    cal = Calibration.from_geometry(cam720.geometry, MICRO_MVP.tag_height_m)
    s = moving_fleet_score(cam720, cal, scene_seeds=(300, 301), rng=np.random.default_rng(8))
    assert s.expected >= 390 and s.windowed_frames >= 4
    assert s.recall >= 0.995, f"recall {s.recall:.4f}"
    assert s.position_rms_m <= 0.002, f"position RMS {s.position_rms_m * 1000:.3f} mm"
    assert s.heading_rms_deg <= 0.5, f"heading RMS {s.heading_rms_deg:.3f} deg"
    assert s.worst_heading_deg <= 1.5, f"worst heading {s.worst_heading_deg:.2f} deg"
    assert abs(s.mean_size_error) <= 0.025, f"tags measure {s.mean_size_error:+.2%}"


def test_search_for_wanted_tags_only_and_skipped_when_nothing_is_missing():
    """The whole-frame search returns only the tags asked for (the same corners as a full search), and
    the tracker skips it when its windows found every configured vehicle."""
    cam = SyntheticCamera(seed=5)
    cal = Calibration.from_geometry(cam.geometry, MICRO_MVP.tag_height_m)
    poses = random_poses(6, seed=41, clearance_m=0.02)
    frame = cam.render(poses)
    det = TagDetector()
    every = det.search(frame.image)
    some = det.search(frame.image, wanted={1, 4, 33})
    assert set(every) == set(poses) and set(some) == {1, 4}
    for tag in some:
        assert np.allclose(some[tag], every[tag])
        truth = cam.geometry.project(cam.tag_corners(poses[tag]))
        assert np.sqrt(np.mean(np.sum((some[tag] - truth) ** 2, axis=1))) < 0.5
    tracker = Tracker(cal, vehicles={t: t for t in poses})
    flags = [tracker.process(cam.render(poses, time_s=k / 30)).searched for k in range(tracker.config.search_every + 1)]
    assert flags[0] and not any(flags[1:])  # the search due at frame 30 had nothing to find
    extra = Tracker(cal, vehicles={**{t: t for t in poses}, 20: 20})  # vehicle 20 is not in view
    flags = [extra.process(cam.render(poses, time_s=k / 30)).searched for k in range(9)]
    assert flags == [k % extra.config.lost_search_every == 0 for k in range(9)]
