"""``PoseSet``: the poses of one tracked frame, as a read-only mapping ``{vehicle_id: Pose}``."""

from __future__ import annotations

from typing import Iterator, Mapping, Sequence

import numpy as np

from ..geometry import Pose

__all__ = ["PoseSet"]


class PoseSet(Mapping[int, Pose]):
    """Poses of the vehicles seen in the latest frame, keyed by vehicle id (metres, radians).

    A vehicle that was not seen is *absent* (``vid in poses`` is False) and listed in
    :attr:`missing`; it is never reported at an old pose. Poses are built on access,
    so a large fleet pays only for the vehicles a controller looks at.

    Attributes
    ----------
    time : float
        Fleet-clock time of the frame, seconds.
    missing : tuple of int
        Ids asked for but not seen in this frame.

    Example
    -------
    >>> poses = fleet.poses()                      # doctest: +SKIP
    >>> for vid, (x, y, theta) in poses.items():   # doctest: +SKIP
    ...     print(vid, x, y, theta)
    """

    __slots__ = ("time", "_ids_", "_xyt_", "_stamps", "_rows", "_missing", "_unseen")

    def __init__(
        self,
        time_s: float,
        ids: Sequence[int],
        xyt: np.ndarray,
        stamps_s: np.ndarray | None = None,
        missing: Sequence[int] = (),
    ) -> None:
        self.time = float(time_s)
        self._ids_ = tuple(ids)
        self._xyt_ = np.asarray(xyt, dtype=float).reshape(len(self._ids_), 3)
        self._stamps = None if stamps_s is None else np.asarray(stamps_s, dtype=float)  # None: all at ``time``
        self._rows: dict[int, int] | None = None
        self._missing: tuple[int, ...] = tuple(missing)
        self._unseen = None

    @classmethod
    def seen_in_frame(cls, time_s: float, ids: np.ndarray, xyt: np.ndarray, seen: np.ndarray) -> "PoseSet":
        """The vehicles of one frame that were seen: ``ids`` (N,) int array, ``xyt`` (N, 3), ``seen`` (N,) bool.

        The subset is taken when the pose set is first read, so a frame nobody looks
        at costs nothing however large the fleet (the arrays must not change afterwards).
        """
        poses = cls.__new__(cls)
        poses.time = float(time_s)
        poses._stamps = poses._rows = None
        poses._unseen = (ids, xyt, seen)
        return poses

    def _split(self) -> None:
        ids, xyt, seen = self._unseen
        rows = np.flatnonzero(seen)
        self._ids_ = tuple(ids[rows].tolist())
        self._xyt_ = xyt[rows]
        self._missing = tuple(ids[~seen].tolist())
        self._unseen = None

    @property
    def _ids(self) -> tuple[int, ...]:
        if self._unseen is not None:
            self._split()
        return self._ids_

    @property
    def _xyt(self) -> np.ndarray:
        if self._unseen is not None:
            self._split()
        return self._xyt_

    @property
    def missing(self) -> tuple[int, ...]:
        """Ids asked for but not seen in this frame."""
        if self._unseen is not None:
            self._split()
        return self._missing

    @classmethod
    def from_poses(cls, time_s: float, poses: Mapping[int, Pose], missing: Sequence[int] = ()) -> "PoseSet":
        """Build from a ``{vid: Pose}`` mapping, all stamped ``time_s``."""
        ids = list(poses)
        xyt = np.array([[p.x, p.y, p.theta] for p in poses.values()], dtype=float).reshape(len(ids), 3)
        return cls(time_s, ids, xyt, None, missing)

    # -- Mapping -------------------------------------------------------------
    def _row(self, vid: int) -> int:
        if self._rows is None:
            self._rows = {v: k for k, v in enumerate(self._ids)}
        return self._rows[vid]

    def __getitem__(self, vid: int) -> Pose:
        try:
            k = self._row(vid)
        except KeyError:
            if vid in self.missing:
                raise KeyError(f"vehicle {vid} was not seen in the frame at t={self.time:.3f} s") from None
            raise KeyError(f"no vehicle {vid!r} in this pose set; ids are {list(self._ids)}") from None
        x, y, t = self._xyt[k]
        return Pose(float(x), float(y), float(t))

    def __iter__(self) -> Iterator[int]:
        return iter(self._ids)

    def __len__(self) -> int:
        return len(self._ids)

    def __contains__(self, vid: object) -> bool:
        try:
            self._row(vid)  # type: ignore[arg-type]
        except (KeyError, TypeError):
            return False
        return True

    # -- extras ----------------------------------------------------------------
    @property
    def ids(self) -> tuple[int, ...]:
        """Ids of the seen vehicles, in fleet order."""
        return self._ids

    @property
    def stamps(self) -> dict[int, float]:
        """``{vid: time the pose was measured}``, seconds on the fleet clock."""
        return dict(zip(self._ids, self._stamp_array().tolist()))

    def age(self, now_s: float) -> dict[int, float]:
        """``{vid: seconds since the pose was measured}`` at fleet time ``now_s``."""
        return dict(zip(self._ids, (now_s - self._stamp_array()).tolist()))

    def _stamp_array(self) -> np.ndarray:
        return np.full(len(self._ids), self.time) if self._stamps is None else self._stamps

    def array(self, ids: Sequence[int] | None = None) -> np.ndarray:
        """Poses as an ``(N, 3)`` array of ``x, y, theta`` rows, in ``ids`` order (default: :attr:`ids`)."""
        if ids is None:
            return self._xyt.copy()
        try:
            rows = [self._row(v) for v in ids]
        except KeyError as exc:
            raise KeyError(f"vehicle {exc.args[0]!r} is not in this pose set (missing: {list(self.missing)})") from None
        return self._xyt[rows]

    def subset(self, ids: Sequence[int]) -> "PoseSet":
        """The poses of ``ids`` only; ids not seen go to :attr:`missing`."""
        present = [v for v in ids if v in self]
        rows = [self._row(v) for v in present]
        absent = [v for v in ids if v not in self]
        return PoseSet(self.time, present, self._xyt[rows], self._stamp_array()[rows], absent)

    def __repr__(self) -> str:
        shown = ", ".join(f"{v}: ({x:.3f}, {y:.3f}, {t:.3f})" for v, (x, y, t) in zip(self._ids[:6], self._xyt[:6]))
        more = ", ..." if len(self._ids) > 6 else ""
        miss = f", missing={list(self.missing)}" if self.missing else ""
        return f"PoseSet(t={self.time:.3f} s, {{{shown}{more}}}{miss})"
