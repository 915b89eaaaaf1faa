"""Grain mappings (Pilotti 1998, section 2, eqs. 6-7) and the ``Grains`` artifact.

A mapping turns the settled spheres of a :class:`~sedflow.deposition.Packing` into other
shapes while keeping an *analytic* description of every grain, so that any point can be
classified exactly as inside or outside a grain (:mod:`sedflow.grains.voxelize`).

Mappings
--------
``Stretch(n, m, p)`` -- equation (6): ``X = n x, Y = m y, Z = p z`` applied to the whole
    packing *and* its box. Spheres become axis-aligned spheroids with semi-axes
    ``(n r, m r, p r)``; a linear map sends tangent spheres to tangent spheroids (the contact
    point maps to a common boundary point with parallel normals), so the contacts of the
    settling survive, and every volume fraction (porosity) of a mapped region is unchanged.

``Trigonometric(...)`` -- equation (7) with the paper's trigonometric shape function.
    In spherical coordinates about the grain centre, latitude ``phi`` in ``[-pi/2, pi/2]``
    (angle above the horizontal plane) and longitude ``theta`` in ``[0, 2 pi)`` about the
    vertical axis, the grain surface is ``r_bar = r S(phi, theta)`` with::

        S = 1 + (pi/2 - |phi|) * sum_j C_j cos(w_j (theta - theta_0))**a sin(w_j (theta - theta_0))

    *Reading of the printed formula.* Printed literally, the factor ``(pi/2 - |phi|)``
    multiplies the whole bracket ``[1 + sum ...]``; that surface collapses to a point at the
    poles, is ``pi/2`` times the sphere at the equator when every ``C_j = 0`` (so it is not
    the identity) and changes the grain volume by a factor of about 0.6. We read it, as the
    issue does, as multiplying the perturbation only. That reading is the one that makes
    the surface well defined: at the poles the longitude ``theta`` is undefined and the
    perturbation must vanish there for ``S`` to be single-valued; ``(pi/2 - |phi|)`` does
    exactly that. The remaining conditions, all validated:

    * ``w_j`` are positive integers, so ``S`` is ``2 pi`` periodic in ``theta`` (closed);
    * ``a`` is a non-negative integer (``cos(.)**a`` of a negative base is otherwise not
      real);
    * ``S > 0`` everywhere: since ``|cos^a x sin x| <= g(a) = (a/(a+1))**(a/2) (a+1)**-0.5``,
      ``S >= 1 - (pi/2) g(a) sum |C_j|``; drawn parameters must keep this bound ``>= 0.05``
      (a sufficient condition; the map rejects ranges that could break it).

    A radial graph ``r_bar = r S`` with ``S > 0`` is a closed, single-valued (star-shaped)
    surface, so "is the point inside" is the exact test ``|x - c| <= r S(phi, theta)``.

    Volume: each ``cos^a(w t) sin(w t)`` is odd in ``t`` and has zero mean over a period, so
    the first- and third-order terms of ``S^3`` integrate to zero and, exactly,
    ``V / V_sphere = 1 + 3 (pi - 2) / (2 pi) * integral_0^{2 pi} P(theta)^2 dtheta`` with
    ``P = sum_j C_j cos^a(w_j t) sin(w_j t)`` (:func:`trig_volume_factor`). The mean radius
    over the sphere's solid angle is unchanged (the paper: "does not change the average grain
    radius"). The default ranges (``|C_j| <= 0.1``, ``a = 1``, ``w_j`` in 2..6) change the
    mean grain volume by about +0.4 %; :func:`map_grains` reports the realised mean volume
    factor in the mapping record (``chain[i]["mean_volume_factor"]``).

    ``theta_0`` is a per-grain phase (an extension of the paper's formula, which has none:
    give ``phase=(0, 0)`` for the printed form).

``Inflate(factor)`` -- every grain grows about its centre by ``factor`` (e.g. 1.15, pressure
    solution, Figure 10(a)); grains overlap.

Order
-----
Mappings apply in the order given, each kind at most once. Inflation commutes with both
others (it is a scaling about the grain centre). The stretch and the trigonometric map do not
commute: ``[Trigonometric, Stretch]`` stretches trigonometric grains; ``[Stretch,
Trigonometric]`` applies the radial map (in the stretched space) to spheroids. ``Grains``
records which (``trig_after_stretch``).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

MAPPING_KINDS = ("stretch", "trigonometric", "inflate")
S_MIN_BOUND = 0.05  # smallest admissible lower bound of the shape function S


def _cos_sin_max(a: int) -> float:
    """``max_x |cos(x)**a sin(x)|`` for integer ``a >= 0``."""
    if a == 0:
        return 1.0
    return (a / (a + 1.0)) ** (0.5 * a) * (a + 1.0) ** -0.5


def _check_range(name, rng, lo_allowed=-math.inf, hi_allowed=math.inf):
    try:
        lo, hi = (float(v) for v in rng)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: {rng!r} must be a (low, high) pair of numbers") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
        raise ValueError(f"{name}: {rng!r} must be finite with low <= high")
    if lo < lo_allowed or hi > hi_allowed:
        raise ValueError(f"{name}: {rng!r} must lie within [{lo_allowed}, {hi_allowed}]")
    return lo, hi


@dataclasses.dataclass(frozen=True)
class Stretch:
    """Equation (6): ``X = n x, Y = m y, Z = p z`` (dimensionless factors > 0)."""

    n: float = 1.0
    m: float = 1.0
    p: float = 1.0
    kind: str = dataclasses.field(default="stretch", init=False)

    def __post_init__(self):
        for name in ("n", "m", "p"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"mappings.stretch.{name}: {v!r} must be a positive number")

    def to_dict(self) -> dict:
        return {"kind": "stretch", "n": float(self.n), "m": float(self.m), "p": float(self.p)}


@dataclasses.dataclass(frozen=True)
class Trigonometric:
    """Per-grain trigonometric radial map (equation 7 with the paper's ``S``; module doc).

    Parameters
    ----------
    c_range : (float, float)
        Range of the uniform draws of each amplitude ``C_j`` (dimensionless).
    omega : tuple of int
        Frequencies ``w_j`` are drawn uniformly from these positive integers.
    a : tuple of int
        Exponent ``a`` drawn uniformly (per grain) from these non-negative integers.
    n_terms : int
        Number of terms ``j`` (the paper uses 3).
    phase : (float, float)
        Range of the uniform per-grain phase ``theta_0`` [rad]; ``(0, 0)`` is the printed form.
    """

    c_range: tuple = (-0.1, 0.1)
    omega: tuple = (2, 3, 4, 5, 6)
    a: tuple = (1,)
    n_terms: int = 3
    phase: tuple = (0.0, 2.0 * math.pi)
    kind: str = dataclasses.field(default="trigonometric", init=False)

    def __post_init__(self):
        lo, hi = _check_range("mappings.trigonometric.c_range", self.c_range)
        _check_range("mappings.trigonometric.phase", self.phase)
        if not (isinstance(self.n_terms, (int, np.integer)) and 1 <= self.n_terms <= 8):
            raise ValueError(
                f"mappings.trigonometric.n_terms: {self.n_terms!r} must be an integer in 1..8")
        om = tuple(self.omega)
        if not om or any(not float(w).is_integer() or w < 1 for w in om):
            raise ValueError(
                f"mappings.trigonometric.omega: {self.omega!r} must be positive integers "
                "(a non-integer frequency leaves a seam at theta = 0: the surface is not closed)")
        aa = tuple(self.a)
        if not aa or any(not float(v).is_integer() or v < 0 for v in aa):
            raise ValueError(
                f"mappings.trigonometric.a: {self.a!r} must be non-negative integers "
                "(cos(.)**a of a negative base is not real otherwise)")
        cmax = max(abs(lo), abs(hi))
        worst = 1.0 - 0.5 * math.pi * self.n_terms * cmax * max(_cos_sin_max(int(v)) for v in aa)
        if worst < S_MIN_BOUND:
            raise ValueError(
                f"mappings.trigonometric.c_range: {self.c_range!r} allows S = 1 - (pi/2) g(a) "
                f"sum|C_j| down to {worst:.3g} < {S_MIN_BOUND} (the surface could reach the "
                f"centre or turn inside out); use |C| <= "
                f"{(1 - S_MIN_BOUND) / (0.5 * math.pi * self.n_terms * max(_cos_sin_max(int(v)) for v in aa)):.3g}")  # noqa: E501

    def to_dict(self) -> dict:
        return {"kind": "trigonometric", "c_range": [float(v) for v in self.c_range],
                "omega": [int(v) for v in self.omega], "a": [int(v) for v in self.a],
                "n_terms": int(self.n_terms), "phase": [float(v) for v in self.phase]}


@dataclasses.dataclass(frozen=True)
class Inflate:
    """Grow every grain about its centre by ``factor`` (> 0; e.g. 1.15)."""

    factor: float = 1.15
    kind: str = dataclasses.field(default="inflate", init=False)

    def __post_init__(self):
        v = self.factor
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ValueError(f"mappings.inflate.factor: {v!r} must be a positive number")

    def to_dict(self) -> dict:
        return {"kind": "inflate", "factor": float(self.factor)}


def mapping_from_dict(d: dict):
    """Build a mapping from ``{"kind": ..., **parameters}`` (the config form)."""
    if not isinstance(d, dict) or "kind" not in d:
        raise ValueError(f"mappings: {d!r} must be a dict with a 'kind' key, one of "
                         f"{', '.join(MAPPING_KINDS)}")
    kw = {k: v for k, v in d.items() if k != "kind"}
    cls = {"stretch": Stretch, "trigonometric": Trigonometric, "inflate": Inflate}.get(d["kind"])
    if cls is None:
        raise ValueError(f"mappings.kind: {d['kind']!r} is not one of {', '.join(MAPPING_KINDS)}")
    names = {f.name for f in dataclasses.fields(cls) if f.init}
    bad = sorted(set(kw) - names)
    if bad:
        raise ValueError(f"mappings.{d['kind']}: unknown parameter(s) {bad}; allowed "
                         f"{sorted(names)}")
    for k in ("c_range", "omega", "a", "phase"):
        if k in kw:
            kw[k] = tuple(kw[k])
    return cls(**kw)


def trig_volume_factor(c: np.ndarray, omega: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Exact ``V / V_sphere`` of trigonometric grains (module docstring).

    Parameters
    ----------
    c, omega : (N, J) arrays
        Amplitudes ``C_j`` (dimensionless) and integer frequencies ``w_j``.
    a : (N,) int array
        Exponents.

    Returns
    -------
    (N,) float64
        Volume ratio to the sphere of the same ``r`` (the phase does not matter).
    """
    c = np.atleast_2d(np.asarray(c, float))
    omega = np.atleast_2d(np.asarray(omega, float))
    a = np.atleast_1d(np.asarray(a))
    # P^2 is a trigonometric polynomial of degree <= 2 w_max (a + 1): the trapezoid rule with
    # more nodes than that degree integrates it exactly.
    deg = int(2 * (omega.max(initial=1) * (a.max(initial=0) + 1))) + 2
    t = np.arange(2 * deg + 2) * (2.0 * math.pi / (2 * deg + 2))
    out = np.empty(c.shape[0])
    for i0 in range(0, c.shape[0], 4096):
        sl = slice(i0, i0 + 4096)
        wt = omega[sl, :, None] * t[None, None, :]
        p = np.sum(c[sl, :, None] * np.cos(wt) ** a[sl, None, None] * np.sin(wt), axis=1)
        out[sl] = 1.0 + 3.0 * (math.pi - 2.0) / (2.0 * math.pi) * (
            np.mean(p * p, axis=1) * 2.0 * math.pi)
    return out


@dataclasses.dataclass(frozen=True, eq=False)
class Grains:
    """Analytic description of every grain after the mappings.

    A point ``x`` [m] is inside grain ``i`` when, with ``d = x - centres[i]`` (nearest
    periodic image laterally) and ``u = d / scale`` (undo the stretch),
    ``|u| <= inflation * radii[i] * S_i(phi, theta)``, where the angles are those of ``d``
    when ``trig_after_stretch`` and of ``u`` otherwise, and ``S_i = 1`` without a
    trigonometric map.

    Attributes
    ----------
    centres : (N, 3) float64
        Mapped centres [m] (stretched), ``0 <= x < lx``, ``0 <= y < ly``.
    radii : (N,) float64
        Radii of the settled spheres [m] (before stretch and inflation).
    scale : (3,) float64
        Stretch factors ``(n, m, p)`` (dimensionless).
    inflation : float
        Radius inflation factor.
    trig_c, trig_omega : (N, J) float64, int64
        Amplitudes and integer frequencies of the trigonometric map (``J = 0`` columns when
        there is none).
    trig_a : (N,) int64
        Exponents ``a``.
    trig_phase : (N,) float64
        Phases ``theta_0`` [rad].
    trig_after_stretch : bool
        The trigonometric map was applied after the stretch (to spheroids).
    lx, ly : float
        Lateral size of the mapped box [m].
    boundary : str
        ``"periodic"`` or ``"walls"`` (from the packing).
    interior_lo, interior_hi : tuple or None
        The packing's interior region (:meth:`Packing.interior`), mapped; ``None`` when the
        bed is too thin for one.
    chain : tuple of dict
        The mappings applied, in order, with the realised statistics.
    seed : int or None
        Seed of the per-grain parameters.
    source : dict
        Provenance of the packing (seed, grading, config).
    n_crystals : int
        Cement crystals appended after the settled grains (the last rows; spheres of one
        radius, :func:`sedflow.cement.cemented_grains`); not counted in :meth:`median_radius`.
    """

    centres: np.ndarray
    radii: np.ndarray
    scale: np.ndarray
    inflation: float
    trig_c: np.ndarray
    trig_omega: np.ndarray
    trig_a: np.ndarray
    trig_phase: np.ndarray
    trig_after_stretch: bool
    lx: float
    ly: float
    boundary: str
    interior_lo: tuple | None
    interior_hi: tuple | None
    chain: tuple
    seed: int | None
    source: dict
    n_crystals: int = 0

    def __repr__(self) -> str:
        from .._repr import text_line

        maps = [m.get("kind", "?") for m in self.chain] if self.chain else []
        return text_line("Grains", [("grains", f"{len(self.radii):,}"),
                                    ("box", f"{self.lx:.4g} x {self.ly:.4g} m {self.boundary}"),
                                    ("mappings", ", ".join(maps) or "none"),
                                    ("seed", str(self.seed))])

    @property
    def n_grains(self) -> int:
        return int(self.radii.shape[0])

    @property
    def periodic(self) -> bool:
        return self.boundary == "periodic"

    @property
    def has_trig(self) -> bool:
        return self.trig_c.shape[1] > 0

    @property
    def is_spheres(self) -> bool:
        """Plain spheres: no stretch, no trigonometric map (inflation allowed)."""
        return bool(np.all(self.scale == 1.0)) and not self.has_trig

    def shape_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Per-grain bounds ``(s_min, s_max)`` of ``S`` (``S_min`` a guaranteed lower bound)."""
        if not self.has_trig:
            one = np.ones(self.n_grains)
            return one, one
        g = np.array([_cos_sin_max(int(v)) for v in self.trig_a])
        amp = 0.5 * math.pi * g * np.abs(self.trig_c).sum(axis=1)
        return 1.0 - amp, 1.0 + amp

    def extents(self) -> np.ndarray:
        """(N, 3) half-widths [m] of each grain's axis-aligned bounding box."""
        _, smax = self.shape_bounds()
        return (self.inflation * self.radii * smax)[:, None] * self.scale[None, :]

    def top(self) -> float:
        """Height of the highest grain point bound [m]."""
        return float((self.centres[:, 2] + self.extents()[:, 2]).max())

    def median_radius(self) -> float:
        """Median radius R50 of the settled spheres [m] (before the mappings; cement crystals
        not counted)."""
        return float(np.median(self.radii[: self.n_grains - self.n_crystals]))

    def volumes(self) -> np.ndarray:
        """(N,) exact volume of each grain [m^3] (overlaps not removed).

        Closed form without a trigonometric map or when it preceded the stretch; otherwise
        a product quadrature (Gauss-Legendre in latitude, split at the equator kink,
        trapezoid in longitude), accurate to ~1e-9 relative.
        """
        v0 = 4.0 / 3.0 * math.pi * (self.inflation * self.radii) ** 3 * float(np.prod(self.scale))
        if not self.has_trig:
            return v0
        if not self.trig_after_stretch or np.all(self.scale == self.scale[0]):
            return v0 * trig_volume_factor(self.trig_c, self.trig_omega, self.trig_a)
        # spheroid (semi-axes scale * f r) mapped radially in the stretched space:
        # V = 1/3 int (f r rho(u) S(u))^3 dOmega, rho(u) = 1 / |u / scale|
        x, w = np.polynomial.legendre.leggauss(48)
        phi = np.concatenate([0.25 * math.pi * (x - 1.0), 0.25 * math.pi * (x + 1.0)])
        wphi = np.concatenate([w, w]) * 0.25 * math.pi
        nt = int(4 * (self.trig_omega.max() * (self.trig_a.max() + 1))) + 64
        th = np.arange(nt) * (2.0 * math.pi / nt)
        P, T = np.meshgrid(phi, th, indexing="ij")
        ux = np.cos(P) * np.cos(T)
        uy = np.cos(P) * np.sin(T)
        uz = np.sin(P)
        rho3 = ((ux / self.scale[0]) ** 2 + (uy / self.scale[1]) ** 2
                + (uz / self.scale[2]) ** 2) ** -1.5
        wgt = (wphi[:, None] * np.cos(phi)[:, None]) * (2.0 * math.pi / nt) * rho3 / 3.0
        out = np.empty(self.n_grains)
        for i in range(self.n_grains):
            tt = T - self.trig_phase[i]
            pert = np.zeros_like(P)
            for j in range(self.trig_c.shape[1]):
                wt = self.trig_omega[i, j] * tt
                pert += self.trig_c[i, j] * np.cos(wt) ** self.trig_a[i] * np.sin(wt)
            s = 1.0 + (0.5 * math.pi - np.abs(P)) * pert
            out[i] = np.sum(wgt * s**3)
        return out * (self.inflation * self.radii) ** 3

    def shape_function(self, i: int, phi, theta) -> np.ndarray:
        """``S_i(phi, theta)`` of grain ``i`` (latitude, longitude [rad])."""
        phi = np.asarray(phi, float)
        theta = np.asarray(theta, float)
        pert = np.zeros(np.broadcast(phi, theta).shape)
        for j in range(self.trig_c.shape[1]):
            wt = self.trig_omega[i, j] * (theta - self.trig_phase[i])
            pert = pert + self.trig_c[i, j] * np.cos(wt) ** self.trig_a[i] * np.sin(wt)
        return 1.0 + (0.5 * math.pi - np.abs(phi)) * pert

    def contains(self, points: np.ndarray, i: int) -> np.ndarray:
        """Exact test: which ``points`` (K, 3) [m] are inside grain ``i`` (periodic images
        included). Vectorised reference of the voxel kernel's test."""
        d = np.asarray(points, float) - self.centres[i]
        if self.periodic:
            d[:, 0] -= self.lx * np.round(d[:, 0] / self.lx)
            d[:, 1] -= self.ly * np.round(d[:, 1] / self.ly)
        u = d / self.scale
        q = np.sqrt(np.sum(u * u, axis=1))
        v = d if self.trig_after_stretch else u
        nv = np.sqrt(np.sum(v * v, axis=1))
        with np.errstate(invalid="ignore", divide="ignore"):
            phi = np.where(nv > 0, np.arcsin(np.clip(v[:, 2] / np.where(nv > 0, nv, 1), -1, 1)),
                           0.0)
        theta = np.arctan2(v[:, 1], v[:, 0])
        s = self.shape_function(i, phi, theta) if self.has_trig else 1.0
        return q <= self.inflation * self.radii[i] * s

    def unstretched_region(self, lo, hi) -> tuple[np.ndarray, np.ndarray]:
        """A mapped region's bounds in the settled (unstretched) coordinates [m]."""
        return np.asarray(lo, float) / self.scale, np.asarray(hi, float) / self.scale

    def exact_porosity(self, lo, hi) -> float:
        """Exact porosity of the box ``lo <= x < hi`` [m] (mapped coordinates).

        Available for spheres and spheroids that do not overlap (no trigonometric map, no
        inflation): a linear stretch keeps volume fractions, so this is the settled spheres'
        exact sphere-box porosity (:func:`sedflow._sphere_volumes.solid_volume`) of the
        unstretched region.
        """
        if self.has_trig or self.inflation != 1.0:
            raise ValueError(
                "exact_porosity: grains with a trigonometric map or inflation may overlap; the "
                "exact porosity is only available for (stretched) spheres; use the voxel one")
        from .. import _sphere_volumes as sv

        ulo, uhi = self.unstretched_region(lo, hi)
        solid = sv.solid_volume(self.centres / self.scale, self.radii, ulo, uhi,
                                self.lx / self.scale[0], self.ly / self.scale[1],
                                self.periodic, sv.GL_X, sv.GL_W)
        return 1.0 - solid / float(np.prod(uhi - ulo))


def _as_mapping(m):
    if isinstance(m, (Stretch, Trigonometric, Inflate)):
        return m
    if isinstance(m, dict):
        return mapping_from_dict(m)
    raise ValueError(f"mappings: {m!r} is not a Stretch, Trigonometric, Inflate or a dict")


def map_grains(packing, mappings=(), seed: int | None = 0) -> Grains:
    """Apply ``mappings`` (in order) to the settled spheres of ``packing``.

    Parameters
    ----------
    packing : Packing
        Stage 1 output (centres and radii in metres).
    mappings : sequence
        :class:`Stretch`, :class:`Trigonometric`, :class:`Inflate` instances or their dict
        form ``{"kind": "stretch", "n": 1, "m": 1, "p": 1.5}``; each kind at most once.
    seed : int, optional
        Seed of the ``numpy.random.Generator`` that draws the per-grain trigonometric
        parameters (the same seed gives the same grains).

    Returns
    -------
    Grains
    """
    maps = [_as_mapping(m) for m in mappings]
    kinds = [m.kind for m in maps]
    for k in MAPPING_KINDS:
        if kinds.count(k) > 1:
            raise ValueError(f"mappings: '{k}' is listed {kinds.count(k)} times; each kind may "
                             "appear at most once (combine the factors into one)")
    n = packing.n_grains
    scale = np.ones(3)
    inflation = 1.0
    trig_c = np.zeros((n, 0))
    trig_omega = np.zeros((n, 0), dtype=np.int64)
    trig_a = np.zeros(n, dtype=np.int64)
    trig_phase = np.zeros(n)
    trig_after_stretch = False
    chain = []
    rng = np.random.default_rng(seed)
    for m in maps:
        rec = m.to_dict()
        if m.kind == "stretch":
            scale = np.array([m.n, m.m, m.p], float)
        elif m.kind == "inflate":
            inflation = float(m.factor)
        else:  # trigonometric
            trig_after_stretch = "stretch" in [c["kind"] for c in chain]
            lo, hi = (float(v) for v in m.c_range)
            trig_c = rng.uniform(lo, hi, size=(n, m.n_terms))
            trig_omega = rng.choice(np.asarray(m.omega, np.int64), size=(n, m.n_terms))
            trig_a = rng.choice(np.asarray(m.a, np.int64), size=n)
            trig_phase = rng.uniform(float(m.phase[0]), float(m.phase[1]), size=n)
            vf = trig_volume_factor(trig_c, trig_omega, trig_a) if n else np.ones(0)
            w = packing.radii**3
            rec["mean_volume_factor"] = float(np.sum(w * vf) / np.sum(w)) if n else 1.0
        chain.append(rec)
    try:
        reg = packing.interior()
        ilo = tuple(float(v) for v in np.asarray(reg.lo) * scale)
        ihi = tuple(float(v) for v in np.asarray(reg.hi) * scale)
    except ValueError:  # bed too thin for the default interior margins
        ilo = ihi = None
    return Grains(
        centres=packing.centres * scale[None, :], radii=packing.radii.copy(), scale=scale,
        inflation=inflation, trig_c=trig_c, trig_omega=trig_omega, trig_a=trig_a,
        trig_phase=trig_phase, trig_after_stretch=trig_after_stretch,
        lx=float(packing.box.lx * scale[0]), ly=float(packing.box.ly * scale[1]),
        boundary=packing.box.boundary, interior_lo=ilo, interior_hi=ihi, chain=tuple(chain),
        seed=None if seed is None else int(seed),
        source={"packing_seed": int(packing.seed), "grading": packing.grading,
                "n_grains": n, "box": [packing.box.lx, packing.box.ly, packing.box.boundary],
                "config": packing.config})
