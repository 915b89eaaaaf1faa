"""Slow, obviously-correct reference implementations used by the tests."""

import numpy as np


def brute_force_capsule(centres, radii, q, z_hi, reach, lx, ly, periodic):
    """All (index, sx, sy) whose image c + shift lies within reach + r of the vertical
    segment from q = (x, y, z_lo) up to z_hi; shifts over 5 x 5 images."""
    out = set()
    shifts = range(-2, 3) if periodic else [0]
    for nx in shifts:
        for ny in shifts:
            c = centres + np.array([nx * lx, ny * ly, 0.0])
            d = c - q
            d[:, 2] = np.maximum(np.maximum(q[2] - c[:, 2], 0.0), c[:, 2] - z_hi)
            hit = np.linalg.norm(d, axis=1) <= reach + radii
            out |= {(int(i), float(nx * lx), float(ny * ly)) for i in np.flatnonzero(hit)}
    return out


def min_image(d, lx, ly):
    d = np.array(d, dtype=float)
    d[..., 0] -= lx * np.round(d[..., 0] / lx)
    d[..., 1] -= ly * np.round(d[..., 1] / ly)
    return d


def max_overlap(packing):
    """Largest relative overlap (r_i + r_j - dist) / (r_i + r_j) over all pairs, O(N^2)."""
    c, r, b = packing.centres, packing.radii, packing.box
    worst = -np.inf
    for i in range(1, len(r)):
        d = c[:i] - c[i]
        if b.periodic:
            d = min_image(d, b.lx, b.ly)
        rs = r[:i] + r[i]
        worst = max(worst, float(np.max((rs - np.linalg.norm(d, axis=1)) / rs)))
    return worst


def support_reactions(packing, i):
    """Reactions lambda solving sum lambda_k n_k = z for grain i's recorded supports."""
    c, b = packing.centres, packing.box
    normals = []
    for s in packing.supports[i]:
        if s >= 0:
            d = c[i] - c[s]
            if b.periodic:
                d = min_image(d, b.lx, b.ly)
            normals.append(d / np.linalg.norm(d))
        elif s == -1:
            normals.append(np.array([0.0, 0.0, 1.0]))
        elif s in (-2, -3, -4, -5):
            normals.append({-2: [1, 0, 0], -3: [-1, 0, 0], -4: [0, 1, 0], -5: [0, -1, 0]}[s])
    n = np.array(normals, dtype=float).T
    lam, *_ = np.linalg.lstsq(n, np.array([0.0, 0.0, 1.0]), rcond=None)
    return lam, np.linalg.norm(n @ lam - np.array([0.0, 0.0, 1.0]))
