"""Wall distances against a naive reference: brute-force ray casting over every grain image."""

import numpy as np
import pytest

from conftest import make_packing
from sedflow.grains import Inflate, Stretch, Trigonometric, map_grains, void_indicator
from sedflow.grains.walls import boundary_links, wall_distances
from sedflow.lbm.lattice import C


def _path_points(image, node, d, t, boundary):
    """Points x + t h c_d of a link, folded at the faces of mirror axes (t array)."""
    idx = np.array(np.unravel_index(int(node), image.shape), float)
    lo = np.asarray(image.origin)
    h = image.voxel_size
    x0 = lo + (idx + 0.5) * h
    c = C[d].astype(float)
    tgt = idx + C[d]
    pts = x0[None, :] + t[:, None] * h * c[None, :]
    for a in range(3):
        if boundary[a] == "mirror" and not (0 <= tgt[a] < image.shape[a]):
            face = lo[a] + (image.shape[a] if tgt[a] >= image.shape[a] else 0) * h
            beyond = (pts[:, a] - face) * np.sign(c[a]) > 0
            pts[beyond, a] = 2 * face - pts[beyond, a]
    return pts


def _naive_q(grains, image, node, d, boundary, n=4001):
    """First t on a fine grid (step 1/(n-1)) at which the path is inside any grain."""
    t = np.linspace(0.0, 1.0, n)
    pts = _path_points(image, node, d, t, boundary)
    inside = np.zeros(n, dtype=bool)
    for g in range(grains.n_grains):
        inside |= grains.contains(pts, g)
    lo = np.asarray(image.origin)
    hi = lo + np.asarray(image.shape) * image.voxel_size
    for a in range(3):
        if boundary[a] == "walls":
            inside |= (pts[:, a] < lo[a]) | (pts[:, a] > hi[a])
    first = np.flatnonzero(inside)
    return t[first[0]] if first.size else np.inf


def _bed(seed=0, n=40, side=6.0):
    rng = np.random.default_rng(seed)
    c = rng.uniform(0, side, size=(n, 3))
    r = rng.uniform(0.5, 1.1, size=n)
    return make_packing(c, r, side, side)


@pytest.mark.parametrize("mappings", [[], [Stretch(1.0, 1.0, 1.4)], [Inflate(1.1)],
                                      [Trigonometric(c_range=(-0.15, 0.15))]],
                         ids=["spheres", "stretched", "inflated", "trigonometric"])
def test_wall_fractions_match_brute_force(mappings):
    grains = map_grains(_bed(), mappings, seed=2)
    top = grains.top()
    img = void_indicator(grains, voxel_size=6.0 / 20, region=((0, 0, 0.6), (6.0, 6.0, top - 0.6)))
    assert img.periodic == (True, True, False)
    links = wall_distances(grains, img)
    assert links.boundary == ("periodic", "periodic", "mirror")
    assert links.provenance["unresolved"] == 0
    assert np.all((links.q > 0) & (links.q <= 1))
    # every link starts in a pore voxel and ends in a grain voxel, or is a tunnel link
    assert np.all(img.alpha.reshape(-1)[links.node] == 1)
    idx = np.stack(np.unravel_index(links.node.astype(np.int64), img.shape))
    tgt = idx + C[links.direction.astype(np.int64)].T
    tgt[:2] %= np.array(img.shape[:2])[:, None]
    tgt[2] = np.clip(tgt[2], 0, img.shape[2] - 1)  # the mirror copy of the face voxel
    assert np.array_equal(img.alpha[tuple(tgt)] == 1, links.tunnel)
    rng = np.random.default_rng(1)
    pick = rng.choice(links.n_links, size=60, replace=False)
    # include links folded at the mirror faces
    iz = np.unravel_index(links.node.astype(np.int64), img.shape)[2]
    cz = C[links.direction.astype(np.int64), 2]
    folded = np.flatnonzero(((iz == 0) & (cz < 0)) | ((iz == img.shape[2] - 1) & (cz > 0)))
    assert folded.size > 0
    pick = np.concatenate([pick, folded[:20]])
    for p in pick:
        ref = _naive_q(grains, img, links.node[p], int(links.direction[p]), links.boundary)
        # the reference grid step is 2.5e-4 of the link
        assert ref - 3e-4 <= links.q[p] <= ref + 1e-6, (p, links.q[p], ref)


def test_walls_faces_meet_at_half_link():
    grains = map_grains(_bed(3), [])
    img = void_indicator(grains, voxel_size=0.3, region=((0.9, 0.9, 1.2), (5.1, 5.1, 4.8)))
    links = wall_distances(grains, img, boundary=("walls", "walls", "mirror"))
    idx = np.stack(np.unravel_index(links.node.astype(np.int64), img.shape))
    tgt = idx + C[links.direction.astype(np.int64)].T
    out = (tgt[0] < 0) | (tgt[0] >= img.shape[0])
    assert out.any()
    assert np.all(links.q[out] <= 0.5 + 1e-7)
    for p in np.flatnonzero(out)[:20]:
        ref = _naive_q(grains, img, links.node[p], int(links.direction[p]), links.boundary)
        assert ref - 3e-4 <= links.q[p] <= ref + 1e-6


def test_links_agree_with_the_image_rule():
    # the links are exactly the pore -> grain voxel pairs of the (mirrored / periodic) image
    grains = map_grains(_bed(4), [])
    img = void_indicator(grains, voxel_size=0.25, region=((0, 0, 1.0), (6.0, 6.0, 5.0)))
    node, d = boundary_links(img.alpha, ("periodic", "periodic", "mirror"))
    a = np.concatenate([img.alpha, img.alpha[:, :, ::-1]], axis=2)  # the solver's mirror
    idx = np.stack(np.unravel_index(node.astype(np.int64), img.shape))
    tgt = (idx + C[d.astype(np.int64)].T) % np.array(a.shape)[:, None]
    assert np.all(a[tgt[0], tgt[1], tgt[2]] == 0)
    assert len(node) == sum(
        int(np.count_nonzero(img.alpha.astype(bool) & (np.roll(a, -C[q], axis=(0, 1, 2))
                                                       [:, :, : img.shape[2]] == 0)))
        for q in range(1, 19))
    assert np.all(np.diff(node.astype(np.int64) * 19 + d) > 0)  # sorted, no duplicates


def test_single_sphere_exact_distance():
    # a sphere of radius 1 at the origin-centred cell: the +x link from the voxel centre at
    # distance 1.15 on the x axis meets the sphere at 1.0, q = 0.15 / h
    p = make_packing([[2.0, 2.0, 2.0]], [1.0], 4.0, 4.0)
    g = map_grains(p, [])
    h = 0.2
    img = void_indicator(g, voxel_size=h, region=((0.0, 0.0, 0.0), (4.0, 4.0, 4.0)))
    links = wall_distances(g, img)
    # voxel centre at x = 0.9 (2 - 1.1), y = z = 2.1: links along +x (d = 1)
    i, j, k = 4, 10, 10
    v = (i * img.shape[1] + j) * img.shape[2] + k
    sel = (links.node == v) & (links.direction == 1)
    assert sel.sum() == 1
    x0 = np.array([0.9, 2.1, 2.1]) - 2.0
    # |x0 + t h e_x| = 1  ->  t = (-x0_x - sqrt(1 - 0.01)) / h
    expect = (-x0[0] - np.sqrt(1 - 0.1**2 - 0.1**2)) / h
    assert links.q[sel][0] == pytest.approx(expect, abs=1e-6)


def _brute_tunnels(grains, img):
    """Tunnel links of spheres or spheroids by the exact segment-ellipsoid test: in coordinates
    divided by the stretch the grain is a ball and the link a segment, which meets the ball iff
    its distance from the centre is below the radius (links leaving along z are skipped, as the
    tunnels are defined)."""
    a = img.alpha.astype(bool)
    h, org = img.voxel_size, np.asarray(img.origin)
    s = np.asarray(grains.scale, float)
    shifts = np.array([[sx * grains.lx, sy * grains.ly, 0.0] for sx in (-1, 0, 1)
                       for sy in (-1, 0, 1)])
    cen = (grains.centres[None, :, :] + shifts[:, None, :]).reshape(-1, 3) / s
    rad = np.tile(grains.radii * grains.inflation, len(shifts))
    pore = np.argwhere(a)
    found = set()
    for d in range(1, 19):
        tgt = pore + C[d]
        ok = (tgt[:, 2] >= 0) & (tgt[:, 2] < a.shape[2])
        tgt = tgt % np.array(a.shape)
        ok &= a[tuple(tgt.T)]
        x0 = (org + (pore[ok] + 0.5) * h) / s
        b = C[d] * h / s
        for lo in range(0, len(x0), 2000):
            x = x0[lo:lo + 2000]
            w = cen[None, :, :] - x[:, None, :]
            t = np.clip(w @ b / (b @ b), 0.0, 1.0)
            dist = np.linalg.norm(w - t[:, :, None] * b, axis=2)
            hit = np.flatnonzero((dist < rad[None, :]).any(axis=1))
            for v in np.ravel_multi_index(tuple(pore[ok][lo + hit].T), a.shape):
                found.add((int(v), d))
    return found


@pytest.mark.parametrize("mappings", [[], [Stretch(1.0, 1.0, 1.4)]], ids=["spheres", "stretched"])
def test_tunnel_links_match_brute_force(mappings):
    # pore-to-pore links through a grain: the same set as the exact segment-ellipsoid test, and
    # the q of their first entry as the sampled path's (reference step 2.5e-4 of the link)
    grains = map_grains(_bed(5), mappings, seed=2)
    img = void_indicator(grains, voxel_size=0.3,
                         region=((0, 0, 0.6), (6.0, 6.0, grains.top() - 0.6)))
    links = wall_distances(grains, img)
    tun = np.flatnonzero(links.tunnel)
    got = {(int(links.node[p]), int(links.direction[p])) for p in tun}
    assert len(got) > 50
    assert got == _brute_tunnels(grains, img)
    for p in tun[:: max(1, len(tun) // 40)]:
        ref = _naive_q(grains, img, links.node[p], int(links.direction[p]), links.boundary)
        assert ref - 3e-4 <= links.q[p] <= ref + 1e-6, (p, links.q[p], ref)
    # without tunnels: the boundary links alone, with the same q
    plain = wall_distances(grains, img, tunnels=False)
    assert plain.n_links == links.n_links - len(tun)
    assert np.array_equal(plain.q, links.q[~links.tunnel])
