"""D3Q19 lattice constants, computed once at import.

Ordering (fixed; the unrolled kernels in :mod:`sedflow.lbm._kernels` rely on it, a test checks it):
``q = 0`` is the rest velocity, then opposite pairs ``(2p - 1, 2p)`` for ``p = 1 .. 9``: the three
axis directions, then the xy, xz and yz face diagonals.  Velocities are in lattice units (voxels
per step).
"""

from __future__ import annotations

import numpy as np

__all__ = ["Q", "C", "W", "OPP", "REFL", "CS2", "velocities", "weights", "opposite", "reflections"]


def velocities() -> np.ndarray:
    """Return the (19, 3) int64 D3Q19 velocity set in the sedflow order."""
    axis = [(1, 0, 0), (0, 1, 0), (0, 0, 1)]
    diag = [(1, 1, 0), (1, -1, 0), (1, 0, 1), (1, 0, -1), (0, 1, 1), (0, 1, -1)]
    c = [(0, 0, 0)]
    for v in axis + diag:
        c.append(v)
        c.append(tuple(-x for x in v))
    return np.array(c, dtype=np.int64)


def weights(c: np.ndarray) -> np.ndarray:
    """Return the D3Q19 weights (1/3, 1/18, 1/36 for |c|^2 = 0, 1, 2) for velocity set ``c``."""
    table = {0: 1.0 / 3.0, 1: 1.0 / 18.0, 2: 1.0 / 36.0}
    return np.array([table[int(n)] for n in (c * c).sum(axis=1)], dtype=np.float64)


def opposite(c: np.ndarray) -> np.ndarray:
    """Return ``opp`` with ``c[opp[q]] == -c[q]`` (int64, shape (19,))."""
    opp = np.empty(len(c), dtype=np.int64)
    for q, v in enumerate(c):
        matches = np.flatnonzero((c == -v).all(axis=1))
        if len(matches) != 1:
            raise RuntimeError(f"velocity set has no unique opposite for q={q}")
        opp[q] = matches[0]
    return opp


def reflections(c: np.ndarray) -> np.ndarray:
    """Return ``refl`` (3, 19) int64: ``c[refl[a, q]]`` is ``c[q]`` with component ``a`` negated
    (the velocity seen in a mirror normal to axis ``a``)."""
    out = np.empty((3, len(c)), dtype=np.int64)
    for a in range(3):
        for q, v in enumerate(c):
            m = v.copy()
            m[a] = -m[a]
            out[a, q] = int(np.flatnonzero((c == m).all(axis=1))[0])
    return out


C = velocities()
Q = len(C)
W = weights(C)
OPP = opposite(C)
REFL = reflections(C)
CS2 = 1.0 / 3.0  # lattice speed of sound squared
for _a in (C, W, OPP, REFL):
    _a.setflags(write=False)
