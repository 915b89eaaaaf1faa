"""Connected-component labelling helpers shared by the stages (no physics, no I/O).

``scipy.ndimage.label`` labels the components of a binary image; :func:`merge_periodic`
joins components that touch across the faces of periodic axes (with the neighbourhood of
the connectivity used, so 18/26-connected paths through an edge or a corner of the face
count too).
"""

from __future__ import annotations

import numpy as np


def structure(conn: int):
    """Structuring element of 6, 18 or 26-connectivity in 3-D."""
    from scipy import ndimage

    rank = {6: 1, 18: 2, 26: 3}[conn]
    return ndimage.generate_binary_structure(3, rank)


def merge_periodic(lab: np.ndarray, n: int, axes, conn: int, periodic) -> np.ndarray:
    """Root label of each label after joining components across the faces of ``axes``."""
    parent = np.arange(n + 1)

    def find(a):
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    rank = {6: 1, 18: 2, 26: 3}[conn]
    for a in axes:
        f0 = np.moveaxis(lab, a, 0)[0]
        f1 = np.moveaxis(lab, a, 0)[-1]
        other = [i for i in range(3) if i != a]
        for du in (-1, 0, 1):
            for dv in (-1, 0, 1):
                if 1 + abs(du) + abs(dv) > rank:
                    continue
                g = f1
                for ax2, d in ((0, du), (1, dv)):
                    if d == 0:
                        continue
                    if periodic[other[ax2]]:
                        g = np.roll(g, d, axis=ax2)
                    else:
                        g = np.roll(g, d, axis=ax2)
                        sl = [slice(None), slice(None)]
                        sl[ax2] = 0 if d > 0 else -1
                        g = g.copy()
                        g[tuple(sl)] = 0
                both = (f0 > 0) & (g > 0)
                pairs = np.unique(np.stack([f0[both], g[both]], axis=1), axis=0)
                for p, q in pairs:
                    rp, rq = find(p), find(q)
                    if rp != rq:
                        parent[max(rp, rq)] = min(rp, rq)
    return np.array([find(i) for i in range(n + 1)], dtype=lab.dtype)  # keeps int32 labels
