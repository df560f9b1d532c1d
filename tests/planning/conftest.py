"""Small planning instances shared by the tests of the exact solvers (conflict-based search, satisfiability)."""

import numpy as np
import pytest

from mvp.arena import Arena
from mvp.planning import HexGrid, Problem


def _siding_grid():
    """A line of four nodes with a dead-end siding off node 1: robots must duck into it to pass."""
    nodes = [[0, 0], [1, 0], [2, 0], [3, 0], [1, 1]]
    return HexGrid(np.array(nodes, float) * 0.12, [[0, 1], [1, 2], [2, 3], [1, 4]], 0.12)


def _triangle_loop_grid():
    """A non-bipartite roadmap (a triangle with a tail): path lengths do not keep their parity."""
    nodes = [[0, 0], [1, 0], [0.5, 0.8], [2, 0]]
    return HexGrid(np.array(nodes, float) * 0.12, [[0, 1], [1, 2], [2, 0], [1, 3]], 0.12)


@pytest.fixture
def siding():
    return _siding_grid()


@pytest.fixture
def small_instances():
    """Two or three robots on small arenas' honeycombs, the siding and the triangle loop."""
    out = []
    for k, (w, h) in enumerate([(0.6, 0.4), (0.5, 0.4), (0.6, 0.5)]):
        grid = HexGrid.for_arena(Arena(w, h))
        for seed in range(5):
            rng = np.random.default_rng(100 * k + seed)
            n = min(3, grid.num_nodes // 3)
            out.append(Problem(grid, rng.permutation(grid.num_nodes)[:n], rng.permutation(grid.num_nodes)[:n]))
    siding, loop = _siding_grid(), _triangle_loop_grid()
    out.append(Problem(siding, [0, 3], [3, 0]))
    out.append(Problem(siding, [0, 3, 4], [4, 1, 0]))
    out.append(Problem(loop, [0, 3], [3, 0]))
    out.append(Problem(loop, [0, 1, 3], [1, 3, 0]))
    return out


@pytest.fixture
def sitting_instances():
    """Robots sitting on their goals or starts in another robot's way: where target / start reasoning split."""
    siding = _siding_grid()
    out = [Problem(siding, [0, 1], [3, 1]), Problem(siding, [1, 0], [4, 1])]
    for k, (w, h) in enumerate([(0.6, 0.4), (0.5, 0.4)]):
        grid = HexGrid.for_arena(Arena(w, h))
        for seed in range(6):
            rng = np.random.default_rng(500 + 10 * k + seed)
            nodes = [int(v) for v in rng.permutation(grid.num_nodes)]
            # robot 0 sits on its goal; the others start and end on either side of it
            out.append(Problem(grid, nodes[:3], [nodes[0], nodes[3], nodes[1]]))
            # robot 1 is to reach robot 0's start
            out.append(Problem(grid, nodes[:3], [nodes[3], nodes[0], nodes[4]]))
    return out
