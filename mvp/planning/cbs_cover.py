"""Minimum edge-weighted vertex cover of a small graph: the admissible sum behind the pair heuristic of CBS.

Given pairwise weights ``w(a, b)`` (the extra cost two robots need together), any
plan gives robot ``v`` an extra cost ``x[v] >= 0`` with ``x[a] + x[b] >= w(a, b)`` on
every edge, so the least ``sum(x)`` under those rows is a lower bound on the total
extra cost (Li et al., "Improved heuristics for multi-agent path finding with
conflict-based search", 2019).
"""

from __future__ import annotations

__all__ = ["weighted_cover"]


def _component_cover(edges: dict) -> int:
    """Exact minimum of ``sum(x)`` over integers ``x >= 0`` with ``x[a] + x[b] >= w`` on each edge (one component)."""
    nb: dict = {}
    for (a, b), w in edges.items():
        nb.setdefault(a, []).append((b, w))
        nb.setdefault(b, []).append((a, w))
    order = sorted(nb, key=lambda v: -len(nb[v]))
    top = {v: max(w for _, w in nb[v]) for v in order}
    pos = {v: k for k, v in enumerate(order)}
    x: dict = {}
    best = [sum(edges.values())]   # x = the weights on one end of each edge: a cover

    def rest_bound(k: int) -> int:
        # every vertex not yet set must cover what its set neighbours leave of their edges
        total = 0
        for v in order[k:]:
            total += max([0] + [w - x[u] for u, w in nb[v] if u in x])
        return total

    def dfs(k: int, total: int) -> None:
        if total + rest_bound(k) >= best[0]:
            return
        if k == len(order):
            best[0] = total
            return
        v = order[k]
        lo = max([0] + [w - x[u] for u, w in nb[v] if pos[u] < k])
        for val in range(lo, max(lo, top[v]) + 1):
            x[v] = val
            dfs(k + 1, total + val)
            del x[v]

    dfs(0, 0)
    return best[0]


def weighted_cover(edges: dict, memo: dict, exact_limit: int = 10) -> int:
    """A lower bound on the edge-weighted minimum vertex cover of ``edges`` ``{(a, b): w}``, exact for small parts.

    Split into connected components; a component of at most ``exact_limit``
    vertices is solved exactly (and remembered in ``memo``), a larger one bounded
    by a greedy matching (edges with no common vertex each need their own weight).
    """
    if not edges:
        return 0
    parent: dict = {}

    def find(v):
        while parent.setdefault(v, v) != v:
            parent[v] = parent[parent[v]]
            v = parent[v]
        return v

    for a, b in edges:
        parent[find(a)] = find(b)
    parts: dict = {}
    for e, w in edges.items():
        parts.setdefault(find(e[0]), {})[e] = w
    total = 0
    for part in parts.values():
        if len(part) == 1:
            total += next(iter(part.values()))
            continue
        key = tuple(sorted(part.items()))
        hit = memo.get(key)
        if hit is None:
            verts = {v for e in part for v in e}
            if len(verts) <= exact_limit:
                hit = _component_cover(part)
            else:
                used: set = set()
                hit = 0
                for (a, b), w in sorted(part.items(), key=lambda kv: -kv[1]):
                    if a not in used and b not in used:
                        used.update((a, b))
                        hit += w
            memo[key] = hit
        total += hit
    return total
