"""drive()'s command check and tally: the compiled pass against its numpy twin, and the messages."""

import numpy as np
import pytest

import mvp
from mvp.fleet import check
from mvp.testing import require_module


def _tally(admit, thrusts, rows, full, n):
    saturated, peak, partial = np.zeros(n, np.int64), np.zeros(n), np.zeros(n, np.int64)
    bad = admit(thrusts, rows, full, saturated, peak, partial, 0.999)
    return bad, saturated, peak, partial


@pytest.mark.parametrize("case", range(40))
def test_compiled_admit_matches_numpy_twin(case):
    require_module("numba", "compiles drive()'s command check")
    rng = np.random.default_rng(case)
    n = int(rng.integers(1, 30))
    full = bool(case % 2)
    rows = np.arange(n) if full else rng.permutation(n)[: int(rng.integers(0, n + 1))]
    thrusts = rng.uniform(-1.0, 1.0, (len(rows), 2))
    thrusts[rng.random(thrusts.shape) < 0.2] = 1.0  # saturated wheels
    if case % 5 == 0 and len(rows):
        thrusts[rng.integers(len(rows)), rng.integers(2)] = rng.choice([np.nan, np.inf, -1.5, 1.0000001])
    fast = _tally(check._admit, thrusts, rows, full, n)
    slow = _tally(check._admit_numpy, thrusts, rows, full, n)
    assert fast[0] == slow[0]
    for a, b in zip(fast[1:], slow[1:]):
        assert np.array_equal(a, b)


@pytest.mark.parametrize("value, message", [
    (float("nan"), r"vehicle 3 is not a finite number: \(0.2, nan\)"),
    (1.25, r"vehicle 3 is \(0.2, 1.25\); thrusts must be in \[-1, 1\]"),
])
def test_a_bad_thrust_stops_the_fleet_and_is_not_counted(value, message):
    with mvp.Fleet.sim(4, seed=0) as fleet:
        fleet.drive({vid: (0.5, 0.5) for vid in fleet.ids})
        before = fleet.monitor.commands.copy()
        with pytest.raises(ValueError, match=message):
            fleet.drive({1: (0.3, 0.3), 3: (0.2, value)})
        assert np.all(fleet.sim.thrust == 0.0), "a refused command must stop the fleet"
        assert np.array_equal(fleet.monitor.commands, before), "nothing of a refused call is tallied"
        with pytest.raises(ValueError, match="vehicle 2"):
            fleet.drive(np.array([[0.1, 0.1], [0.1, value], [0.0, 0.0], [0.0, 0.0]]))
        assert np.array_equal(fleet.monitor.commands, before)
