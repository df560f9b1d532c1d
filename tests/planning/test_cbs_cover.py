"""The weighted vertex cover of the CBS pair heuristic, against brute force."""

import itertools

import numpy as np

from mvp.planning.cbs_cover import weighted_cover


def test_weighted_cover_matches_brute_force():
    rng = np.random.default_rng(3)
    for _ in range(60):
        k = int(rng.integers(2, 7))
        edges = {}
        for a in range(k):
            for b in range(a + 1, k):
                if rng.random() < 0.5:
                    edges[(a, b)] = int(rng.integers(1, 4))
        ref = min(sum(x) for x in itertools.product(range(4), repeat=k)
                  if all(x[a] + x[b] >= w for (a, b), w in edges.items()))
        assert weighted_cover(edges, {}) == ref, edges
        # the bound for a large component (a matching) never exceeds the optimum
        assert weighted_cover(edges, {}, exact_limit=0) <= ref
