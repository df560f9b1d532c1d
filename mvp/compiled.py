"""numba where it is installed: the one switch between compiled and plain-Python loops.

numba is a dependency, but every compiled loop in the package also runs as plain
Python (slowly) where it is missing, so a student whose platform has no numba wheel
still gets a working library.
"""

from __future__ import annotations

try:
    import numba

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - exercised only where numba is missing
    numba = None
    HAVE_NUMBA = False

__all__ = ["HAVE_NUMBA", "jit"]


def jit(function=None, *, inline: bool = False):
    """``function`` compiled with numba (cached on disk, no GIL held), or unchanged where numba is missing.

    Use as ``@jit``, or ``@jit(inline=True)`` for a small helper numba should inline into its callers.
    """
    def compile_(f):
        if not HAVE_NUMBA:
            return f
        return numba.njit(cache=True, nogil=True, **({"inline": "always"} if inline else {}))(f)

    return compile_ if function is None else compile_(function)
