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


def periodic_images(centres, radii, lx, ly, periodic):
    """Centres and radii of every grain and, in a periodic box, its 8 lateral neighbours' images
    (enough when the box is wider than 4 x the largest radius)."""
    if not periodic:
        return np.asarray(centres, float), np.asarray(radii, float)
    sh = np.array([(i * lx, j * ly, 0.0) for i in (-1, 0, 1) for j in (-1, 0, 1)])
    return (centres[None] + sh[:, None]).reshape(-1, 3), np.tile(radii, 9)


def landing_height(centres, radii, q, R, lx, ly, periodic):
    """Height where a sphere of radius R falling vertically from centre q first touches a grain
    (any periodic image) or the floor, by testing every grain.

    A grain touching at the start with its centre below q is an immediate contact (height
    q[2]); one touching at its equator (centre within 1e-7 R of q's height: a contact just
    released) is passed, as the kernel does.
    """
    c, r = periodic_images(centres, radii, lx, ly, periodic)
    d = R + r
    h2 = (c[:, 0] - q[0]) ** 2 + (c[:, 1] - q[1]) ** 2
    ok = h2 < d * d
    top = c[ok, 2] + np.sqrt(d[ok] ** 2 - h2[ok])  # upper point of the vertical chord
    top = top[(top <= q[2] + 1e-9 * d[ok]) & (q[2] - c[ok, 2] > 1e-7 * R)]
    return max(R, float(np.minimum(top, q[2]).max()) if top.size else R)
