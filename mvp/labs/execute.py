"""Execute a lab or solution notebook in a fresh kernel, the way CI does.

The kernel gets ``MVP_SHORT_RUN=1`` and ``MVP_REAL_FLEET=0`` (see :mod:`mvp.labs.runmode`) and the
notebook's folder as its working directory. Cells tagged ``raises-exception``
may fail; any other error stops the run with :class:`ExecutionFailed`, whose
message names the cell and shows the traceback.

Example
-------
>>> result = execute_notebook("labs/01-differential-drive-kinematics.ipynb")   # doctest: +SKIP
>>> result.raised                       # cells that raised (only tagged ones can)
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from .runmode import POSES_ENV, RADIO_ENV, REAL_FLEET_ENV, SHORT_RUN_ENV

__all__ = ["ExecutionFailed", "Executed", "execute_notebook", "TwinRun", "execute_on_twin", "SWITCH_CELL_MARK"]


class ExecutionFailed(RuntimeError):
    """A cell not tagged ``raises-exception`` raised; the message has the cell and the traceback."""


@dataclass
class Executed:
    """The outcome of :func:`execute_notebook`.

    Attributes
    ----------
    notebook : nbformat.NotebookNode
        The executed notebook, with outputs.
    raised : dict
        ``{cell index: (exception name, exception value)}`` of the cells that raised.
    """

    notebook: object
    raised: dict = field(default_factory=dict)

    def output_text(self, index: int) -> str:
        """Everything cell ``index`` printed or returned as text."""
        parts = []
        for out in self.notebook.cells[index].get("outputs", []):
            if out.get("output_type") == "stream":
                parts.append(out.get("text", ""))
            elif "data" in out and "text/plain" in out["data"]:
                parts.append(out["data"]["text/plain"])
            elif out.get("output_type") == "error":
                parts.append(f"{out['ename']}: {out['evalue']}")
        return "".join(parts)


def execute_notebook(path, short_run: bool = True, timeout_s: float = 180.0, extra_env: dict | None = None) -> Executed:
    """Run every cell of the notebook at ``path`` in a new ``python3`` kernel.

    Parameters
    ----------
    path : str or Path
        The notebook.
    short_run : bool
        Set ``MVP_SHORT_RUN=1`` for the kernel.
    timeout_s : float
        Longest time one cell may take, seconds (> 0).
    extra_env : dict, optional
        More environment variables for the kernel.

    Raises
    ------
    ExecutionFailed
        When a cell without the ``raises-exception`` tag raises, or a cell times out.
    """
    import nbformat
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError, CellTimeoutError

    if not (isinstance(timeout_s, (int, float)) and timeout_s > 0):
        raise ValueError(f"timeout_s must be > 0 seconds; got {timeout_s!r}")
    path = Path(path)
    nb = nbformat.read(path, as_version=4)
    env = dict(os.environ)
    env[SHORT_RUN_ENV] = "1" if short_run else "0"
    env[REAL_FLEET_ENV] = "0"  # never the real fleet by accident; extra_env may ask for it
    env.setdefault("PYDEVD_DISABLE_FILE_VALIDATION", "1")
    env.pop("MPLBACKEND", None)
    env.update(extra_env or {})
    client = NotebookClient(nb, timeout=int(timeout_s), kernel_name="python3", allow_errors=False,
                            resources={"metadata": {"path": str(path.parent.resolve())}},
                            shutdown_kernel="immediate")
    try:
        client.execute(env=env)
    except (CellExecutionError, CellTimeoutError) as exc:
        raise ExecutionFailed(f"{path}: {exc}") from None
    raised = {}
    for index, cell in enumerate(nb.cells):
        for out in cell.get("outputs", []):
            if out.get("output_type") == "error":
                raised[index] = (out["ename"], out["evalue"])
    return Executed(nb, raised)


SWITCH_CELL_MARK = "USE_REAL_FLEET = labs.real_fleet()"
"""The line that starts every lab's cell switching from the simulator to the real fleet."""


@dataclass
class TwinRun:
    """The outcome of :func:`execute_on_twin`.

    Attributes
    ----------
    result : Executed
        The executed notebook.
    switch : int
        Index of the switch cell (the one with :data:`SWITCH_CELL_MARK`).
    switch_text : str
        What the switch cell printed (the rehearsal's report first).
    vehicles : dict
        The twin's ground truth at the end: ``{vehicle id (str): {"x": ..., "y": ..., "theta": ..., ...}}``.
    """

    result: Executed
    switch: int
    switch_text: str
    vehicles: dict


def execute_on_twin(path, start, *, workdir=None, short_run: bool = True, timeout_s: float = 240.0) -> TwinRun:
    """Run a lab with ``MVP_REAL_FLEET=1`` against a hardware twin (pseudo-terminal radio, pose stream).

    Parameters
    ----------
    path : path
        The notebook.
    start : mapping of int to Pose
        The twin's vehicles and where they start (ideal motors and camera).
    workdir : path, optional
        Copy the notebook here first, so the files it writes land there.
    short_run, timeout_s
        As :func:`execute_notebook`.

    Raises
    ------
    ExecutionFailed
        When a cell not tagged ``raises-exception`` raises.
    """
    import shutil

    from ..twin.world import HardwareTwin, TwinConfig

    path = Path(path)
    if workdir is not None:
        path = Path(shutil.copy(path, Path(workdir) / path.name))
    twin = HardwareTwin(TwinConfig(n=len(start), ids=list(start), start=dict(start), faults=False, render=False,
                                   truth_poses="tcp://127.0.0.1:*", control_endpoint="tcp://127.0.0.1:*"))
    try:
        result = execute_notebook(path, short_run=short_run, timeout_s=timeout_s, extra_env={
            REAL_FLEET_ENV: "1", POSES_ENV: twin.pose_endpoint, RADIO_ENV: twin.radio_path})
        vehicles = twin.state()["vehicles"]
    finally:
        twin.close()
    switch = next(i for i, c in enumerate(result.notebook.cells) if SWITCH_CELL_MARK in c.source)
    return TwinRun(result, switch, result.output_text(switch), vehicles)
