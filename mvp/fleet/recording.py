"""Record a fleet run to a file and play it back.

A recording is JSON Lines: a header line, then one line per tick with the fleet
time, the commanded thrusts, the measured poses (``null`` for a vehicle not
seen) and, from the simulator, the true poses. Lines are flushed as they are
written, so a run that crashes still leaves everything up to the crash. It is
human-readable, diff-able and small enough for lab assets and regression
fixtures ("record once, replay forever").
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from ..arena import Arena
from ..vehicle import VehicleSpec
from .base import Fleet
from .poseset import PoseSet

__all__ = ["Recorder", "Recording", "load_recording", "ReplayFleet", "FORMAT", "VERSION"]

FORMAT = "mvp-recording"
VERSION = 1


def _rows(a: np.ndarray | None) -> list | None:
    return None if a is None else np.round(a, 6).tolist()


class Recorder:
    """Writes a fleet's ticks to ``path`` (used through :meth:`Fleet.record`)."""

    def __init__(self, path, fleet: Fleet) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "w", encoding="utf-8")
        self._writing = False  # a row is being written (see _write)
        self._deferred: list[str] = []
        self._close_deferred = False
        header = {
            "format": FORMAT,
            "version": VERSION,
            "backend": type(fleet).__name__,
            "ids": list(fleet.ids),
            "arena": asdict(fleet.arena),
            "spec": asdict(fleet.spec),
            "seed": getattr(getattr(fleet, "sim", None), "seed", None),
        }
        self._write(header)

    def _write(self, obj) -> None:
        text = json.dumps(obj, separators=(",", ":")) + "\n"
        if self._writing:
            # Ctrl-C or SIGTERM arrived while a row was being written, and the signal handler's
            # stop (a stop row, then close) runs inside that write: the file's buffer would refuse
            # the nested call, so the stop row follows the interrupted one instead
            self._deferred.append(text)
            return
        self._writing = True
        try:
            self._file.write(text)
            self._file.flush()
        finally:
            self._writing = False
            if self._deferred or self._close_deferred:
                self._finish_deferred()

    def _finish_deferred(self) -> None:
        deferred, self._deferred = self._deferred, []
        for text in deferred:
            self._file.write(text)
        self._file.flush()
        if self._close_deferred:
            self._file.close()

    def write(self, fleet: Fleet, stopped: bool = False) -> None:
        """Append one tick: time, commands, measured poses (in ``fleet.ids`` order), true poses."""
        poses = fleet.poses()
        measured = [None] * len(fleet.ids)
        for vid, row in zip(poses.ids, poses.array().tolist()):
            measured[fleet.index[vid]] = [round(v, 6) for v in row]
        line = {
            "t": round(fleet.time, 9),
            "cmd": _rows(fleet._thrust_rows()),
            "pose": measured,
            "true": _rows(fleet._recorded_truth()),
        }
        if stopped:
            line["stop"] = True
        self._write(line)

    def close(self) -> None:
        """Close the file (idempotent; inside an interrupted write, once that write is done)."""
        if self._writing:
            self._close_deferred = True
        else:
            self._file.close()


@dataclass(frozen=True)
class Recording:
    """A loaded recording.

    Attributes
    ----------
    ids : tuple of int
    arena : Arena
    spec : VehicleSpec
    times_s : numpy.ndarray, shape (T,)
    commands : numpy.ndarray, shape (T, N, 2)
        Commanded thrusts.
    poses : numpy.ndarray, shape (T, N, 3)
        Measured poses; NaN rows where a vehicle was not seen.
    truth : numpy.ndarray or None, shape (T, N, 3)
        True poses (simulator recordings only).
    stopped : numpy.ndarray of bool, shape (T,)
        Ticks written by the final stop.
    header : dict
    """

    ids: tuple
    arena: Arena
    spec: VehicleSpec
    times_s: np.ndarray
    commands: np.ndarray
    poses: np.ndarray
    truth: np.ndarray | None
    stopped: np.ndarray
    header: dict

    @property
    def duration_s(self) -> float:
        """Time from the first to the last tick, seconds."""
        return float(self.times_s[-1] - self.times_s[0]) if len(self.times_s) else 0.0

    def path_of(self, vid: int, true: bool = False) -> np.ndarray:
        """The ``(T, 3)`` track of one vehicle (measured, or true when available)."""
        k = self.ids.index(vid)
        source = self.truth if (true and self.truth is not None) else self.poses
        return source[:, k]


def load_recording(path) -> Recording:
    """Read a recording written by :meth:`Fleet.record`; ValueError naming the line for a malformed file."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"no recording at {os.fspath(path)!r}")
    with open(path, encoding="utf-8") as f:
        lines = [ln for ln in f if ln.strip()]
    if not lines:
        raise ValueError(f"{path}: empty file, not a {FORMAT}")
    try:
        header = json.loads(lines[0])
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: line 1 is not JSON ({exc.msg})") from None
    if header.get("format") != FORMAT:
        raise ValueError(f"{path}: not a {FORMAT} file (header says format={header.get('format')!r})")
    if header.get("version") != VERSION:
        raise ValueError(f"{path}: recording version {header.get('version')!r}; this mvp reads version {VERSION}")
    ids = tuple(header["ids"])
    n = len(ids)
    times, cmds, poses, truth, stopped = [], [], [], [], []
    for number, raw in enumerate(lines[1:], start=2):
        try:
            row = json.loads(raw)
            cmd = np.asarray(row["cmd"], float).reshape(n, 2)
            pose = np.array([[np.nan] * 3 if p is None else p for p in row["pose"]], float).reshape(n, 3)
        except (json.JSONDecodeError, KeyError, ValueError, TypeError) as exc:
            if number == len(lines) and isinstance(exc, json.JSONDecodeError):
                break  # a run killed mid-write leaves a partial last line; keep what came before
            raise ValueError(f"{path}: line {number} is not a valid tick ({exc})") from None
        times.append(float(row["t"]))
        cmds.append(cmd)
        poses.append(pose)
        truth.append(None if row.get("true") is None else np.asarray(row["true"], float).reshape(n, 3))
        stopped.append(bool(row.get("stop", False)))
    has_truth = bool(truth) and all(t is not None for t in truth)
    return Recording(
        ids=ids,
        arena=Arena(**header["arena"]),
        spec=VehicleSpec(**header["spec"]),
        times_s=np.asarray(times),
        commands=np.asarray(cmds).reshape(len(times), n, 2),
        poses=np.asarray(poses).reshape(len(times), n, 3),
        truth=np.asarray(truth) if has_truth else None,
        stopped=np.asarray(stopped, dtype=bool),
        header=header,
    )


class ReplayFleet(Fleet):
    """A fleet that replays a recording: ``poses()`` gives the recorded measured poses tick by tick.

    Commands sent with :meth:`drive` are kept in :attr:`replayed_commands`, so a controller
    can be re-run against recorded poses and its output compared with what was recorded
    (a regression test that needs no simulator and no hardware).
    """

    def __init__(self, recording) -> None:
        self.recording = recording if isinstance(recording, Recording) else load_recording(recording)
        rec = self.recording
        super().__init__(rec.ids, rec.spec, rec.arena)
        self._tick = 0
        self._thrust = np.zeros((len(rec.ids), 2))
        self.replayed_commands: list[np.ndarray] = []

    @property
    def ticks(self) -> int:
        """Number of recorded ticks."""
        return len(self.recording.times_s)

    @property
    def time(self) -> float:
        rec = self.recording
        return float(rec.times_s[min(self._tick, self.ticks - 1)]) if self.ticks else 0.0

    def poses(self, ids: Sequence[int] | None = None) -> PoseSet:
        rec = self.recording
        row = rec.poses[min(self._tick, self.ticks - 1)]
        seen = ~np.isnan(row).any(axis=1)
        full = PoseSet(
            self.time,
            [v for v, s in zip(rec.ids, seen) if s],
            row[seen],
            None,
            [v for v, s in zip(rec.ids, seen) if not s],
        )
        return full if ids is None else full.subset(list(ids))

    def _apply(self, rows, thrusts) -> None:
        self._thrust[rows] = thrusts

    def _stop_all(self) -> None:
        self._thrust[:] = 0.0

    def _advance(self, seconds: float, tick_start_wall_s) -> None:
        self.replayed_commands.append(self._thrust.copy())
        self._tick += 1

    def _thrust_rows(self) -> np.ndarray:
        return self._thrust

    def run(self, hz: float | None = None, seconds: float | None = None, *, progress: bool = False):
        """Iterate over the recorded ticks (``hz`` defaults to the recorded rate; a different rate is an error)."""
        rec = self.recording
        recorded_hz = 1.0 / float(np.median(np.diff(rec.times_s))) if self.ticks > 1 else 30.0
        if hz is None:
            hz = recorded_hz
        elif abs(hz - recorded_hz) > 1e-6 * recorded_hz:
            raise ValueError(f"run(): this recording was made at {recorded_hz:g} Hz; replay it at that rate, not {hz!r}")
        playable = int(np.count_nonzero(~rec.stopped))
        limit = playable / hz if seconds is None else min(seconds, playable / hz)
        return super().run(hz, limit, progress=progress)
