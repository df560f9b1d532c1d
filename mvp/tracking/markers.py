"""Which fiducial markers the vehicles wear, and how OpenCV's ArUco module is set up to find them.

Dictionary: ``DICT_4X4_50`` (ArUco 4x4, 50 ids). Why: with 4 x 4 data cells
(6 x 6 with the border) a 3.5 cm tag seen from 1 m on a 1080p webcam has cells
of about 7 pixels, twice the cell size of AprilTag 36h11 (8 x 8 cells), so it
still decodes at 720p, through blur and at half resolution (which the search
stage uses); and the smallest dictionary has the largest distance between
codes, so a misread is the least likely. 50 ids cover the paper's largest fleet
and more. AprilTag 36h11 (587 ids) is the choice for a bigger fleet: pass
``dictionary="DICT_APRILTAG_36h11"`` everywhere (tags, tracker, camera).

The calibration board uses a different dictionary (``DICT_5X5_100``), so a board
marker is never taken for a vehicle.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..sim.camera import MARKER_DICTIONARY

__all__ = [
    "DEFAULT_DICTIONARY",
    "BOARD_DICTIONARY",
    "dictionary",
    "dictionary_size",
    "search_parameters",
    "roi_parameters",
    "default_parameters",
    "marker_cells",
    "refinement_window_px",
    "tag_corners_body",
]

DEFAULT_DICTIONARY: str = MARKER_DICTIONARY
"""The vehicles' marker dictionary (the synthetic camera draws the same one)."""

BOARD_DICTIONARY: str = "DICT_5X5_100"
"""Dictionary of the ChArUco calibration board, distinct from the vehicles' tags."""


def dictionary(name: str = DEFAULT_DICTIONARY) -> cv2.aruco.Dictionary:
    """The predefined :mod:`cv2.aruco` dictionary called ``name`` (e.g. ``"DICT_4X4_50"``)."""
    if not isinstance(name, str) or not name.startswith("DICT_") or not hasattr(cv2.aruco, name):
        raise ValueError(f"dictionary must name a cv2.aruco predefined dictionary such as 'DICT_4X4_50'; got {name!r}")
    return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, name))


def dictionary_size(name: str = DEFAULT_DICTIONARY) -> int:
    """How many marker ids the dictionary holds."""
    return int(dictionary(name).bytesList.shape[0])


def marker_cells(name: str = DEFAULT_DICTIONARY) -> int:
    """Cells along a marker's side, its black border included (6 for a 4x4 marker, 8 for AprilTag 36h11)."""
    return int(dictionary(name).markerSize) + 2


def refinement_window_px(side_px, cells: int, window_cells: float = 0.5, max_px: int = 10) -> np.ndarray:
    """Half size of the corner refinement window for markers of side ``side_px`` pixels: about half a cell.

    :func:`cv2.cornerSubPix` moves a corner to where the image gradients in its window
    point at it. The marker's next edges lie one cell from its outer corner (the inner edge
    of the black border, the outer edge of the white quiet zone); once the window reaches
    them they pull the corner in and the tag measures small, or the corner jumps. A fixed
    4 px window suits the 6.6 px cells of a 3.5 cm tag 1 m under a 1920 x 1080 camera but
    crosses the 4.4 px cells at 1280 x 720 (tags measured 4 % small there, and most were
    rejected). Half a cell, rounded, stays clear of the next edge at every size: on
    synthetic frames from 540p to 1440p it was as accurate as the best fixed window of each
    size, while a window of a cell less 2 px (larger at 1080p) failed on small cells.

    Parameters
    ----------
    side_px : float or array_like
        Side length of the marker, pixels (e.g. the mean edge of its detected corners).
    cells : int
        Cells along the marker's side, border included (:func:`marker_cells`).
    window_cells : float
        Half window in cells, in (0, 1).
    max_px : int
        Largest half window, pixels.

    Returns
    -------
    numpy.ndarray of int
        Half window sizes, pixels, each in ``[1, max_px]``.

    Example
    -------
    >>> refinement_window_px([26.4, 39.5], cells=6).tolist()
    [2, 3]
    """
    if not (isinstance(cells, (int, np.integer)) and cells >= 3):
        raise ValueError(f"cells must be an int >= 3; got {cells!r}")
    if not (isinstance(window_cells, (int, float)) and 0 < window_cells < 1):
        raise ValueError(f"window_cells must be in (0, 1) cells; got {window_cells!r}")
    if not (isinstance(max_px, (int, np.integer)) and max_px >= 1):
        raise ValueError(f"max_px must be an int >= 1 pixels; got {max_px!r}")
    cell = np.nan_to_num(np.asarray(side_px, float), nan=0.0, posinf=0.0, neginf=0.0) / cells
    return np.clip(np.floor(cell * window_cells + 0.5), 1, max_px).astype(int)


def default_parameters() -> cv2.aruco.DetectorParameters:
    """OpenCV's default detector parameters (the benchmark baseline)."""
    return cv2.aruco.DetectorParameters()


def search_parameters() -> cv2.aruco.DetectorParameters:
    """Parameters for the whole-frame search on a half-resolution image (tags about 20 px wide).

    One adaptive-threshold window (instead of three) and a perimeter range that
    fits tags of 10 to 80 px; no corner refinement (corners are refined at full
    resolution afterwards).
    """
    p = cv2.aruco.DetectorParameters()
    p.adaptiveThreshWinSizeMin = 9
    p.adaptiveThreshWinSizeMax = 15
    p.adaptiveThreshWinSizeStep = 6
    p.minMarkerPerimeterRate = 0.02
    p.maxMarkerPerimeterRate = 0.4
    p.minMarkerDistanceRate = 0.02
    p.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_NONE
    return p


def roi_parameters() -> cv2.aruco.DetectorParameters:
    """Parameters for a small full-resolution window around one predicted tag.

    One threshold window, the marker may fill most of the window, no corner refinement
    (the detector refines every marker's corners afterwards in one batch, each in a window
    scaled to its cells: :func:`refinement_window_px`). ``minMarkerDistanceRate`` is lowered from 0.125: the default groups
    the marker with the edge of its own white quiet zone (one cell away) once the
    window crops the dark shell around it, and then loses the marker. The bit
    checks are looser than the defaults (a glare spot washes out the black border):
    the window accepts only the one id it expects, where it expects it, and the
    tracker then checks the tag's size and squareness in metres.
    """
    p = cv2.aruco.DetectorParameters()
    p.adaptiveThreshWinSizeMin = 13
    p.adaptiveThreshWinSizeMax = 13
    p.minMarkerPerimeterRate = 0.1
    p.maxMarkerPerimeterRate = 4.0
    p.minMarkerDistanceRate = 0.02
    p.minDistanceToBorder = 1
    p.maxErroneousBitsInBorderRate = 0.5
    p.errorCorrectionRate = 1.0
    p.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_NONE
    return p


def tag_corners_body(tag_size_m: float) -> np.ndarray:
    """A tag's corners in the vehicle frame, metres, in ArUco order (shape (4, 2)).

    ArUco lists top-left, top-right, bottom-right, bottom-left of the marker image;
    the marker's top edge faces the vehicle front (+x), its left edge the vehicle's
    left (+y), so the corners are ``(+a, +a), (+a, -a), (-a, -a), (-a, +a)``.
    """
    if not (tag_size_m > 0):
        raise ValueError(f"tag_size_m must be > 0 metres; got {tag_size_m!r}")
    a = tag_size_m / 2
    return np.array([[a, a], [a, -a], [-a, -a], [-a, a]])
