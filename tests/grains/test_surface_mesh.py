"""Grain surface meshes (the stl export) against closed-form areas and volumes and the grains'
own inside test."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sedflow.deposition.packing import Box, Packing
from sedflow.grains import map_grains
from sedflow.grains.surface_mesh import exact_grain_surface, image_surface, sphere_interface_area
from sedflow.grains.voxelize import void_indicator

pv = pytest.importorskip("pyvista")
R = 1e-3  # grain radius [m]


def _packing(centres, radii, lx=8e-3, ly=8e-3, boundary="walls"):
    centres = np.atleast_2d(np.asarray(centres, float))
    n = len(centres)
    return Packing(centres=centres, radii=np.asarray(radii, float) * np.ones(n),
                   supports=np.full((n, 3), -100, np.int32), drop_index=np.arange(n),
                   box=Box(lx, ly, boundary), grading={"kind": "test"}, seed=0,
                   stats={"n_settled": n}, config={})


def _poly(mesh):
    return pv.PolyData.from_regular_faces(mesh.vertices, mesh.faces)


@pytest.mark.parametrize("k", [3, 4, 5])
def test_sphere_cut_by_a_face_has_the_zone_and_disc_areas(k):
    """A sphere cut by the plane x = x0 (distance d = 0.4 R from its centre): the interface is
    the spherical zone 2 pi R (R - d), the cap the disc pi (R^2 - d^2). An inscribed polyhedron
    with edge angle 1.107 / 2^k rad has an area deficit of about (1.107 / 2^k)^2 / 4: 0.48,
    0.12, 0.03 % for k = 3, 4, 5 (pyvista's icosphere measures 0.9952, 0.9988, 0.9997), so
    the tolerance is twice that."""
    c = np.array([4e-3, 4e-3, 4e-3])
    g = map_grains(_packing(c, R), [])
    lo = np.array([c[0] + 0.4 * R, 0.0, 0.0])
    hi = np.array([8e-3, 8e-3, 8e-3])
    mesh = exact_grain_surface(g, lo, hi, subdivisions=k)
    a = mesh.areas()
    tol = 2 * (1.107 / 2**k) ** 2 / 4
    assert a["interface_m2"] == pytest.approx(2 * math.pi * R * 0.6 * R, rel=tol)
    assert a["caps_m2"] == pytest.approx(math.pi * R**2 * (1 - 0.16), rel=tol)
    # the exact kernel integrates in z by Gauss-Legendre: 6e-5 here
    assert sphere_interface_area(g, lo, hi) == pytest.approx(2 * math.pi * R * 0.6 * R,
                                                             rel=2e-4)
    poly = _poly(mesh).clean()
    assert poly.n_open_edges == 0  # closed: capped on the face
    assert mesh.vertices[:, 0].min() == lo[0]  # the cap lies on the face exactly
    # outward normals: the enclosed volume (divergence theorem) is positive and matches the
    # spherical segment pi h^2 (3R - h) / 3, h = 0.6 R, to the polyhedron's deficit
    h = 0.6 * R
    assert poly.volume == pytest.approx(math.pi * h * h * (3 * R - h) / 3, rel=2 * tol)


def test_prolate_spheroid_area_and_every_vertex_on_the_surface():
    """Stretch (1, 1, 1.6): a prolate spheroid a = R, c = 1.6 R, area
    2 pi a^2 (1 + c asin(e) / (a e)), e^2 = 1 - a^2 / c^2; vertices on the ellipsoid."""
    c = np.array([4e-3, 4e-3, 3e-3])
    g = map_grains(_packing(c, R), [{"kind": "stretch", "n": 1.0, "m": 1.0, "p": 1.6}])
    mesh = exact_grain_surface(g, (0, 0, 0), (8e-3, 8e-3, 12e-3), subdivisions=5)
    a, cc = R, 1.6 * R
    e = math.sqrt(1 - a * a / (cc * cc))
    area = 2 * math.pi * a * a * (1 + cc * math.asin(e) / (a * e))
    assert mesh.areas()["caps_m2"] == 0.0
    assert mesh.areas()["interface_m2"] == pytest.approx(area, rel=1e-3)
    u = (mesh.vertices - g.centres[0]) / np.array([a, a, cc])
    np.testing.assert_allclose(np.sum(u * u, axis=1), 1.0, rtol=1e-12)


@pytest.mark.parametrize("after", [False, True])
def test_trigonometric_grains_vertices_on_the_surface_and_volume(after):
    """Every vertex of a trigonometric grain (stretched before or after the radial map) is on
    the grain by its own inside test (Grains.contains, the voxel kernel's reference): a point
    1e-9 inside is in, 1e-9 outside is out. The mesh volume matches the exact volume
    (Grains.volumes, closed form or quadrature) within the polyhedron's deficit."""
    c = np.array([4e-3, 4e-3, 4e-3])
    trig = {"kind": "trigonometric", "c_range": [-0.1, 0.1]}
    stretch = {"kind": "stretch", "n": 1.0, "m": 1.3, "p": 0.8}
    g = map_grains(_packing(c, R), [stretch, trig] if after else [trig, stretch], seed=5)
    assert g.trig_after_stretch is after
    mesh = exact_grain_surface(g, (0, 0, 0), (8e-3, 8e-3, 8e-3), subdivisions=5)
    d = mesh.vertices - g.centres[0]
    assert np.all(g.contains(g.centres[0] + d * (1 - 1e-9), 0))
    assert not np.any(g.contains(g.centres[0] + d * (1 + 1e-9), 0))
    assert _poly(mesh).volume == pytest.approx(g.volumes()[0], rel=2e-3)


def test_periodic_bed_interface_matches_the_exact_sphere_area():
    """Spheres of a periodic bed crossing the lateral period appear on both sides: the
    interface of the exact mesh in the whole period equals the exact sphere-box area to the
    icosphere's deficit (k = 4: -0.12 %)."""
    rng = np.random.default_rng(1)
    L = 6e-3
    cen = np.column_stack([rng.uniform(0, L, 12), rng.uniform(0, L, 12),
                           rng.uniform(2e-3, 5e-3, 12)])
    g = map_grains(_packing(cen, 0.4 * R, lx=L, ly=L, boundary="periodic"), [])
    lo, hi = np.array([0, 0, 2.5e-3]), np.array([L, L, 4.5e-3])
    mesh = exact_grain_surface(g, lo, hi, subdivisions=4)
    exact = sphere_interface_area(g, lo, hi)
    assert mesh.areas()["interface_m2"] == pytest.approx(exact * 0.9988, rel=1e-3)
    assert np.all(mesh.vertices >= lo) and np.all(mesh.vertices <= hi)


def test_voxel_and_smooth_surfaces_of_a_resolved_sphere():
    """A sphere of 8 voxels radius. Marching cubes of a binary image does not converge to the
    sphere's area: it overstates it by about 10 % at any resolution (+10.5, +11.6, +9.4 % at
    4, 8, 16 voxels per radius, measured), the steps being cut at 45 degrees only. Taubin
    smoothing (non-shrinking; 20 iterations, pass band 0.1) brings it within 3 % (+1.6 %) and
    keeps the mesh closed."""
    c = np.array([4e-3, 4e-3, 4e-3])
    g = map_grains(_packing(c, R), [])
    image = void_indicator(g, voxel_size=R / 8, region=((2.5e-3,) * 3, (5.5e-3,) * 3))
    sphere = 4 * math.pi * R * R
    vox = image_surface(image)
    smooth = image_surface(image, smoothing_iterations=20)
    assert vox.kind == "voxel" and smooth.kind == "smooth"
    assert 1.05 < vox.areas()["interface_m2"] / sphere < 1.15
    assert smooth.areas()["interface_m2"] == pytest.approx(sphere, rel=0.03)
    assert _poly(smooth).clean().n_open_edges == 0


def test_bad_parameters_are_refused():
    g = map_grains(_packing([4e-3, 4e-3, 4e-3], R), [])
    with pytest.raises(ValueError, match="subdivisions: 9 must be an integer in 1..6"):
        exact_grain_surface(g, (0, 0, 0), (8e-3,) * 3, subdivisions=9)
    with pytest.raises(ValueError, match="no grain meets the box"):
        exact_grain_surface(g, (0, 0, 6e-3), (8e-3,) * 3)
