"""The labs' sim -> real switch cell, run against the hardware twin (real pseudo-terminal radio, ZeroMQ poses).

With ``MVP_REAL_FLEET=1`` the switch cell rehearses on the simulator, connects with ``mvp.Fleet.connect``
to the addresses in ``MVP_POSES`` / ``MVP_RADIO`` and drives the vehicles through the firmware.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from mvp.testing import require_module

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.timeout(300)
def test_lab00_switch_cell_drives_the_twin_fleet():
    for module in ("nbclient", "ipykernel", "ipywidgets", "ipympl", "zmq"):
        require_module(module, "runs a lab against the hardware twin")
    from mvp.geometry import Pose
    from mvp.labs.execute import execute_on_twin

    start = {vid: Pose(0.3 + 0.15 * (vid - 1), 0.45, 0.0) for vid in range(1, 7)}
    run = execute_on_twin(REPO / "solutions" / "00-setup-and-fleet-api.ipynb", start)
    result, state, switch = run.result, run.vehicles, run.switch
    assert result.raised == {}, result.raised
    text = result.output_text(switch)
    assert text.count("PRE-FLIGHT OK") == 2, text      # the rehearsal, then the real run's own report
    # every vehicle turned on the spot: heading changed, position (almost) not
    for vid, pose in start.items():
        v = state[str(vid)]
        assert abs(math.remainder(v["theta"] - pose.theta, 2 * math.pi)) > 0.05, f"vehicle {vid} did not turn"
        assert math.hypot(v["x"] - pose.x, v["y"] - pose.y) < 0.02
        assert tuple(v["thrust"]) == (0.0, 0.0), "the vehicles stop after the program"
