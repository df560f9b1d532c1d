"""Finding markers in a frame: a whole-frame search and a fast search near predicted tags.

Two stages, both OpenCV ArUco:

* :meth:`TagDetector.search` looks at the whole frame at half resolution (tags of
  about 20 px still decode; a quarter of the pixels), then finds each marker again
  at full resolution in a small window where it was seen. Smaller tags (a 720p
  camera: cells under 3 px at half resolution) are searched at full resolution.
* :meth:`TagDetector.detect_many` looks only in a small full-resolution window
  around where the tracker predicts each tag (its projected corners plus a margin).
  Fifty such windows are a fraction of a 1080p frame, which is where the tracker's
  speed comes from.

Every marker's corners are then refined with :func:`cv2.cornerSubPix` in a window
of about half the marker's own cell, measured from its corners
(:func:`mvp.tracking.markers.refinement_window_px`): a fixed window that suits
1080p reaches the next edge of the marker at 720p and shrinks the tags.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Collection

import cv2
import numpy as np

from .markers import DEFAULT_DICTIONARY, dictionary, marker_cells, refinement_window_px, roi_parameters, search_parameters

__all__ = ["DetectorConfig", "TagDetector", "grey", "refine_corners"]

_CRITERIA = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 40, 0.01)


@dataclass(frozen=True)
class DetectorConfig:
    """How the detector searches.

    Parameters
    ----------
    dictionary : str
        :mod:`cv2.aruco` dictionary name.
    search_scale : float
        Resolution of the whole-frame search relative to the frame, in (0, 1]. The tracker searches
        at full resolution instead where the smallest marker in view would have cells under
        ``min_search_cell_px`` at this scale (a 720p camera).
    min_search_cell_px : float
        Smallest marker cell the whole-frame search should see, pixels at the search resolution
        (3 px: at the 2.2 px of 720p at half resolution a fifth of the tags were not found).
    roi_margin_px : int
        Margin around a predicted tag's corners, pixels (covers prediction error and the quiet zone).
    subpix_window_px : int or None
        Half size of the corner refinement window, pixels; ``None`` (the default) scales it to
        each marker (``subpix_window_cells``).
    subpix_window_cells : float
        Half size of the corner refinement window in cells of the marker, in (0, 1), measured
        from its corners (:func:`mvp.tracking.markers.refinement_window_px`); at most 10 px.
    """

    dictionary: str = DEFAULT_DICTIONARY
    search_scale: float = 0.5
    min_search_cell_px: float = 3.0
    roi_margin_px: int = 16
    subpix_window_px: int | None = None
    subpix_window_cells: float = 0.5

    def __post_init__(self) -> None:
        if not (0 < self.search_scale <= 1):
            raise ValueError(f"search_scale must be in (0, 1]; got {self.search_scale!r}")
        if not (isinstance(self.min_search_cell_px, (int, float)) and 0 <= self.min_search_cell_px <= 20):
            raise ValueError(f"min_search_cell_px must be in [0, 20] pixels; got {self.min_search_cell_px!r}")
        if not (isinstance(self.roi_margin_px, int) and 4 <= self.roi_margin_px <= 200):
            raise ValueError(f"roi_margin_px must be an int in [4, 200] pixels; got {self.roi_margin_px!r}")
        if self.subpix_window_px is not None and not (isinstance(self.subpix_window_px, int) and 1 <= self.subpix_window_px <= 10):
            raise ValueError(f"subpix_window_px must be None or an int in [1, 10] pixels; got {self.subpix_window_px!r}")
        if not (isinstance(self.subpix_window_cells, (int, float)) and 0 < self.subpix_window_cells < 1):
            raise ValueError(f"subpix_window_cells must be in (0, 1) cells; got {self.subpix_window_cells!r}")
        dictionary(self.dictionary)


def grey(image: np.ndarray) -> np.ndarray:
    """A ``uint8`` grey view of a grey or BGR image."""
    image = np.asarray(image)
    if image.ndim == 2:
        return image if image.dtype == np.uint8 else np.clip(image, 0, 255).astype(np.uint8)
    if image.ndim == 3 and image.shape[2] == 3:
        return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    if image.ndim == 3 and image.shape[2] == 1:
        return image[..., 0]
    raise ValueError(f"image must be (H, W) grey or (H, W, 3) BGR; got shape {image.shape}")


def refine_corners(
    image: np.ndarray,
    corners_px: np.ndarray,
    cells: int,
    window_px: int | None = None,
    window_cells: float = 0.5,
) -> np.ndarray:
    """Sub-pixel marker corners: ``corners_px`` (N, 4, 2) refined with :func:`cv2.cornerSubPix`.

    Each marker gets its own half window: ``window_px``, or ``window_cells`` of its cell
    measured from its corners (mean edge / ``cells``, see
    :func:`mvp.tracking.markers.refinement_window_px`); one OpenCV call per window size.
    A corner that OpenCV leaves where it started (it would have moved farther than its
    window, as on a motion-blurred corner) is tried once more with a window one pixel
    larger: on frames with a 1/30 s exposure at top speed that halved the worst heading
    error. Corners too close to the image border for their window are returned as given.

    Parameters
    ----------
    image : numpy.ndarray
        Grey or BGR ``uint8`` frame.
    corners_px : array_like, shape (N, 4, 2)
        Corners to refine, pixels (pixel centres at integers).
    cells : int
        Cells along a marker's side, border included (:func:`mvp.tracking.markers.marker_cells`).
    window_px : int or None
        A fixed half window, pixels, in [1, 10]; None scales it to each marker.
    window_cells : float
        Half window in cells of each marker, in (0, 1), when ``window_px`` is None.

    Returns
    -------
    numpy.ndarray, shape (N, 4, 2), float64
    """
    g = grey(image)
    pts = np.array(corners_px, np.float32).reshape(-1, 4, 2)
    if not len(pts):
        return pts.astype(np.float64)
    if window_px is None:
        side = np.linalg.norm(pts - np.roll(pts, 1, axis=1), axis=2).mean(axis=1)
        wins = refinement_window_px(side, cells, window_cells)
    elif isinstance(window_px, (int, np.integer)) and 1 <= window_px <= 10:
        wins = np.full(len(pts), int(window_px))
    else:
        raise ValueError(f"window_px must be None or an int in [1, 10] pixels; got {window_px!r}")
    h, w = g.shape
    flat = pts.reshape(-1, 2)  # a view: refined in place
    each = np.repeat(wins, 4)
    for win in np.unique(wins).tolist():
        m = win + 3
        sel = (each == win) & (flat[:, 0] >= m) & (flat[:, 0] < w - m) & (flat[:, 1] >= m) & (flat[:, 1] < h - m)
        if sel.any():
            start = np.ascontiguousarray(flat[sel])
            out = cv2.cornerSubPix(g, start.reshape(-1, 1, 2).copy(), (win, win), (-1, -1), _CRITERIA).reshape(-1, 2)
            stuck = np.all(out == start, axis=1)
            if stuck.any():
                out[stuck] = cv2.cornerSubPix(g, start[stuck].reshape(-1, 1, 2).copy(), (win + 1, win + 1), (-1, -1), _CRITERIA).reshape(-1, 2)
            flat[sel] = out
    return pts.astype(np.float64)


class TagDetector:
    """ArUco detection for the tracker: whole-frame search and windowed search near predictions."""

    def __init__(self, config: DetectorConfig = DetectorConfig()) -> None:
        self.config = config
        d = dictionary(config.dictionary)
        self._search = cv2.aruco.ArucoDetector(d, search_parameters())
        self._roi = cv2.aruco.ArucoDetector(d, roi_parameters())
        self._cells = marker_cells(config.dictionary)

    def refine(self, image: np.ndarray, corners_px: np.ndarray) -> np.ndarray:
        """:func:`refine_corners` with this detector's window settings: (N, 4, 2) -> (N, 4, 2) pixels."""
        return refine_corners(image, corners_px, self._cells, self.config.subpix_window_px, self.config.subpix_window_cells)

    def search_scale_for(self, side_px: float) -> float:
        """Whole-frame search scale for markers of at least ``side_px`` pixels (full resolution).

        The config's ``search_scale``, or full resolution where a cell would be smaller than
        ``min_search_cell_px`` at that scale (an in-between scale such as 0.72 resamples the cells
        unevenly: on 720p frames it lost about one tag in 50 that full resolution finds).
        """
        if not (side_px > 0):
            raise ValueError(f"side_px must be > 0 pixels; got {side_px!r}")
        s = self.config.search_scale
        return s if s * float(side_px) / self._cells >= self.config.min_search_cell_px else 1.0

    def search(self, image: np.ndarray, scale: float | None = None, wanted: Collection[int] | None = None) -> dict[int, np.ndarray]:
        """Every marker in the frame: ``{tag_id: corners (4, 2) pixels}``, corners refined at full resolution.

        ``scale`` (in (0, 1]) overrides the config's ``search_scale`` for this call. ``wanted`` (a set of
        tag ids) limits the result, and the work of refining it, to those tags (the tracker asks only
        for the tags its windows did not find). A tag id seen twice is left out (two markers with one id).
        """
        g = grey(image)
        s = self.config.search_scale if scale is None else float(scale)
        if not (0 < s <= 1):
            raise ValueError(f"scale must be in (0, 1]; got {scale!r}")
        small = g if s == 1 else cv2.resize(g, None, fx=s, fy=s, interpolation=cv2.INTER_AREA)
        corners, ids, _ = self._search.detectMarkers(small)
        out: dict[int, np.ndarray] = {}
        if ids is None or len(ids) == 0:
            return out
        pts = np.stack([c.reshape(4, 2) for c in corners]).astype(np.float64)
        pts = (pts + 0.5) / s - 0.5  # pixel centres at integers at both scales
        tags = ids.ravel().tolist()
        unique = [k for k, tag in enumerate(tags) if tags.count(tag) == 1]  # a duplicate id: two vehicles wearing one tag
        if not unique:
            return out
        if wanted is not None:
            unique = [k for k in unique if tags[k] in wanted]
            if not unique:
                return out
        pts, tags = pts[unique], [tags[k] for k in unique]
        if s != 1:
            # a corner of the small image's contour can be 3 px off at full resolution, farther than the
            # refinement window reaches: find each marker again at full resolution in a window there
            out = self.detect_many(g, tags, pts)
        rest = [k for k, tag in enumerate(tags) if tag not in out]
        if rest:
            refined = self.refine(g, pts[rest])
            out.update({tags[k]: refined[j] for j, k in enumerate(rest)})
        return out

    def detect_many(self, image: np.ndarray, tag_ids: list[int], predicted_px: np.ndarray) -> dict[int, np.ndarray]:
        """:meth:`detect_near` for many tags: ``predicted_px`` (N, 4, 2) -> ``{tag_id: corners (4, 2)}``."""
        g = image
        h, w = g.shape
        m = self.config.roi_margin_px
        pred = np.nan_to_num(np.asarray(predicted_px, float), nan=-1e6, posinf=1e6, neginf=-1e6)
        lo = np.floor(pred.min(axis=1)).astype(np.int64) - m
        hi = np.floor(pred.max(axis=1)).astype(np.int64) + m + 1
        x0 = np.clip(lo[:, 0], 0, w).tolist()
        y0 = np.clip(lo[:, 1], 0, h).tolist()
        x1 = np.clip(hi[:, 0], 0, w).tolist()
        y1 = np.clip(hi[:, 1], 0, h).tolist()
        out: dict[int, np.ndarray] = {}
        detect = self._roi.detectMarkers
        for k, tag in enumerate(tag_ids):
            if x1[k] - x0[k] < 12 or y1[k] - y0[k] < 12:
                continue
            corners, ids, _ = detect(g[y0[k] : y1[k], x0[k] : x1[k]])
            if ids is None:
                continue
            hits = [c for c, i in zip(corners, ids.ravel().tolist()) if i == tag]
            if len(hits) == 1:
                c = hits[0].reshape(4, 2).astype(np.float64)
                c[:, 0] += x0[k]
                c[:, 1] += y0[k]
                out[tag] = c
        if out:
            refined = self.refine(g, np.stack(list(out.values())))
            out = dict(zip(out, refined))
        return out

    def detect_near(self, image: np.ndarray, tag_id: int, predicted_px: np.ndarray) -> np.ndarray | None:
        """Corners (4, 2) of marker ``tag_id`` in a window around ``predicted_px`` (4, 2), or None."""
        g = image
        h, w = g.shape
        m = self.config.roi_margin_px
        x0 = max(0, int(predicted_px[:, 0].min()) - m)
        y0 = max(0, int(predicted_px[:, 1].min()) - m)
        x1 = min(w, int(predicted_px[:, 0].max()) + m + 1)
        y1 = min(h, int(predicted_px[:, 1].max()) + m + 1)
        if x1 - x0 < 12 or y1 - y0 < 12:
            return None
        roi = g[y0:y1, x0:x1]
        corners, ids, _ = self._roi.detectMarkers(roi)
        if ids is None:
            return None
        found = [c for c, i in zip(corners, ids.ravel()) if int(i) == tag_id]
        if len(found) != 1:
            return None
        return self.refine(g, found[0].reshape(1, 4, 2).astype(np.float64) + np.array([x0, y0], float))[0]
