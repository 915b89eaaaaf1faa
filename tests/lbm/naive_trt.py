"""Naive, independent reference for the D3Q19 TRT + Guo forcing + CLI bounce-back scheme.

Written from the scheme's definition only (not from ``sedflow.lbm``'s kernels); only the lattice
constants are imported.  It returns the *exact discrete steady state* of the scheme by solving the
steady equations ``f = B(f) = stream(collide(f))`` directly with a sparse LU factorisation, not by
time stepping, so that a fast solver can be checked against it to ~1e-9.

Scheme (lattice units, rho0 = 1, uniform body-force density ``F``)::

    rho = sum_q f_q,  u = sum_q c_q f_q + F/2
    e_q = w_q [rho + 3 c_q.u + 4.5 (c_q.u)^2 - 1.5 u.u]                     (incompressible)
    ft_q = f_q - wp (f+_q - e+_q) - wm (f-_q - e-_q) + (1 - wp/2) S+_q + (1 - wm/2) S-_q
    S+_q = w_q [9 (c_q.u)(c_q.F) - 3 u.F],  S-_q = 3 w_q c_q.F
    wp = 1/tau, wm = 1/tau_minus, tau_minus = 1/2 + Lambda / (tau - 1/2)
    f_q(x + c_q) = ft_q(x)                                 (periodic wrap on every axis)
    link x -> x + c_d cut by a wall at x + delta c_d (x + c_d solid), qb = OPP[d]:
    f_qb(x) = ft_d(x) + kappa [ft_d(x - c_d) - ft_qb(x)],  kappa = (1 - 2 delta)/(1 + 2 delta)
      (Ginzburg's CLI) if x - c_d is fluid and the link x - c_d -> x is not cut, else
      f_qb(x) = ft_d(x) (halfway bounce-back).
    A link between two fluid nodes may be cut too (``cut``: a wall between them, e.g. a thin
    solid cap); it then takes the same rule, and nothing streams along it.

How the steady state is computed
--------------------------------
* Everything is written for the deviation ``g = f - w`` (w = the rest state, rho = 1, u = 0).
  ``w`` is an exact fixed point of the force-free scheme (the CLI rule maps w_d + kappa (w_d -
  w_qb) to w_qb because w_d == w_qb), so ``B(w + g) - w`` contains no O(1) terms and ``g`` and
  ``u`` are obtained with *relative* round-off, independent of how small the force is.
* Picard: the terms of second order in (u, F) -- ``4.5 (c.u)^2 - 1.5 u.u`` in the equilibrium and
  the whole Guo term ``S+ = w [9 (c.u)(c.F) - 3 u.F]`` -- are evaluated with the previous iterate's
  velocity (starting from u = 0); everything else is exact.  With them frozen,
  ``B(w + g) - w = L g + b(u_frozen)`` is affine; ``L = P K`` with K the node-independent 19x19
  force-free collision block, obtained by applying the collision to unit vectors, and P the sparse
  streaming / boundary matrix.  Each iteration contracts the error by a factor ~|u| (< 1e-3 in
  the tests), so a few iterations reach ``tol``.  Because L depends neither on the force nor on
  the iterate, its factorisation is computed once and reused (also across calls that differ only
  in the force: a one-entry cache keyed by geometry, wall fractions, tau and Lambda).
* Mass.  ``I - L`` is singular: the uniform density shift ``w`` is a right null vector (for every
  kappa).  When the boundaries conserve mass (halfway bounce-back) the left null vector is ``1``
  and ``1.b = 0`` (the collision conserves mass), so the steady state exists up to a multiple of w.
  With CLI the streaming does not conserve mass, the left null vector ``l`` is not ``1``, and
  ``l.b`` is in general nonzero: *no exact steady state exists*.  What exists instead is an exact
  solution of the time stepping that drifts uniformly in density,
  ``f(t) = f* + alpha t w``, i.e. ``B(f*) - f* = alpha w``; its velocity (which does not see
  ``w``, and the incompressible equilibrium's quadratic terms do not involve rho) is steady.
  We therefore solve the square *bordered* system

      [ I - L   w ] [ g     ]   [ b ]
      [ 1^T     0 ] [ alpha ] = [ 0 ]

  which is nonsingular when the eigenvalue 1 of L is simple (l.w != 0, 1.w != 0), with one step of
  iterative refinement.  The constraint ``sum(f - w) = 0`` fixes the free multiple of w; alpha is
  the uniform per-step density drift (zero when mass is conserved).  This is the same as the
  least-squares-free "replace one equation by the mass constraint" idea, but without dumping the
  whole inconsistency into one arbitrary equation.
* Reported diagnostics are recomputed on the returned state with the *full nonlinear* collision
  (u from the state itself) and an array streaming written separately from P:
  ``residual = max |B(f) - f|`` (includes the drift ``alpha w``, so it is ~|alpha|/3 when mass
  is not conserved), ``residual_modulo_mass = max |B(f) - f - (mass_defect/n_fluid) w|`` and
  ``mass_defect = sum_x sum_q [B(f) - f]`` (= alpha * n_fluid, the per-step total-mass change).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from sedflow.lbm.lattice import OPP, C, W

__all__ = ["steady_state", "collide_dev", "stream_dev"]

_Q = 19
_Cf = C.astype(np.float64)
_CACHE: dict = {}   # last factorised bordered matrix (see the module docstring)


def _tau_minus(tau, Lambda):
    return 0.5 + Lambda / (tau - 0.5)


def collide_dev(g, force, tau, tau_minus, u_frozen=None, stokes=True):
    """Post-collision deviation ``ft - w`` for pre-collision deviation ``g = f - w``.

    ``g``: (19, n) populations minus weights at n nodes.  ``u_frozen``: (3, n) velocity used in
    the quadratic equilibrium terms and in S+; ``None`` uses the node's own velocity (the full
    nonlinear scheme).  ``stokes`` (the solver's scheme): the terms of second order in (u, F)
    are dropped, the equilibrium is linear in u and S+ = 0.
    """
    F = np.asarray(force, dtype=np.float64)
    wp, wm = 1.0 / tau, 1.0 / tau_minus
    wq = W[:, None]
    drho = g.sum(axis=0)                       # rho - 1
    u = _Cf.T @ g + 0.5 * F[:, None]           # (3, n)
    uq = u if u_frozen is None else u_frozen   # velocity in the terms of 2nd order in (u, F)
    cu = _Cf @ u                               # (19, n)
    cuq = _Cf @ uq
    e_dev = wq * (drho + 3.0 * cu + 4.5 * cuq ** 2 - 1.5 * (uq ** 2).sum(axis=0))   # e - w
    cF = (_Cf @ F)[:, None]
    uF = (F[:, None] * uq).sum(axis=0)
    s_plus = wq * (9.0 * cuq * cF - 3.0 * uF)
    if stokes:
        e_dev = wq * (drho + 3.0 * cu)
        s_plus = 0.0 * s_plus
    s_minus = 3.0 * wq * cF * np.ones_like(drho)
    g_p, g_m = 0.5 * (g + g[OPP]), 0.5 * (g - g[OPP])
    e_p, e_m = 0.5 * (e_dev + e_dev[OPP]), 0.5 * (e_dev - e_dev[OPP])
    return (g - wp * (g_p - e_p) - wm * (g_m - e_m)
            + (1.0 - 0.5 * wp) * s_plus + (1.0 - 0.5 * wm) * s_minus)


def _kappa(delta):
    return (1.0 - 2.0 * delta) / (1.0 + 2.0 * delta)


def _boundary_links(solid, delta, cut=frozenset()):
    """List of (x, d, delta, x_minus_cd_or_None) for every fluid x with x + c_d solid or the
    link (x, d) in ``cut`` (keys ``(ix, iy, iz, d)``, both directions listed)."""
    shape = solid.shape
    links = []
    seen = set()
    for x in zip(*np.nonzero(~solid), strict=True):
        x = tuple(int(i) for i in x)
        for d in range(1, _Q):
            xp = tuple((x[a] + C[d, a]) % shape[a] for a in range(3))
            if not solid[xp] and (*x, d) not in cut:
                continue
            if callable(delta):
                dl = float(delta(x, d))
            else:
                dl = float(delta.get((*x, d), 0.5))
            if not (0.0 < dl <= 1.0):
                raise ValueError(f"wall fraction {dl} outside (0, 1] at link {x}, d={d}")
            xm = tuple((x[a] - C[d, a]) % shape[a] for a in range(3))
            links.append((x, d, dl, None if solid[xm] or (*x, OPP[d]) in cut else xm))
            seen.add((*x, d))
    if not callable(delta):
        extra = set(delta) - seen
        if extra:
            raise ValueError(f"delta given for links that are not boundary links: "
                             f"{sorted(extra)[:5]}")
    return links


def stream_dev(gt3, solid, links):
    """Streaming + boundary rule on (19, nx, ny, nz) arrays (deviation from w; NaN at solid)."""
    out = np.empty_like(gt3)
    for q in range(_Q):
        out[q] = np.roll(gt3[q], shift=tuple(int(c) for c in C[q]), axis=(0, 1, 2))
    for x, d, dl, xm in links:
        qb = OPP[d]
        val = gt3[(d, *x)]
        if xm is not None:
            val = val + _kappa(dl) * (gt3[(d, *xm)] - gt3[(qb, *x)])
        out[(qb, *x)] = val
    out[:, solid] = np.nan
    return out


def _stream_matrix(solid, node_id, nf, links):
    """Sparse P with (stream g)[q*nf + n] = sum P[., p*nf + m] g[p*nf + m], on fluid nodes only."""
    shape = solid.shape
    rows, cols, vals = [], [], []
    bl = {(x, OPP[d]): (d, dl, xm) for x, d, dl, xm in links}   # keyed by (x, incoming q)
    for x in zip(*np.nonzero(~solid), strict=True):
        x = tuple(int(i) for i in x)
        n = node_id[x]
        for q in range(_Q):
            src = tuple((x[a] - C[q, a]) % shape[a] for a in range(3))
            r = q * nf + n
            if (x, q) not in bl:
                entries = [(q * nf + node_id[src], 1.0)]
            else:
                d, dl, xm = bl[(x, q)]
                entries = [(d * nf + n, 1.0)]
                if xm is not None:
                    k = _kappa(dl)
                    entries += [(d * nf + node_id[xm], k), (q * nf + n, -k)]
            for col, val in entries:
                rows.append(r)
                cols.append(col)
                vals.append(val)
    return sp.csr_matrix((vals, (rows, cols)), shape=(_Q * nf, _Q * nf))


def steady_state(solid, delta, force, tau=1.0, Lambda=3.0 / 16.0, picard=8, tol=1e-14,
                 stokes=True, cut=frozenset()):
    """Exact discrete steady state (see the module docstring).

    ``solid``: (nx, ny, nz) bool.  ``delta``: dict ``(ix, iy, iz, d) -> wall fraction`` for
    boundary links (d points from the fluid node to the solid one; missing links -> 0.5), or a
    callable ``(x_index_tuple, d) -> delta``.  ``force``: body-force density 3-vector.
    ``cut``: links ``(ix, iy, iz, d)`` between two fluid nodes that a wall crosses (both
    directions listed; their fractions in ``delta``).

    Returns a dict with ``f`` (19, nx, ny, nz; NaN at solid), ``u`` (3, ...; 0 at solid), ``rho``
    (NaN at solid), ``mean_u`` (sum of u over fluid nodes / all nodes), ``k`` (nu mean_u.F/|F|^2),
    ``residual``, ``mass_defect``, and extras ``f_minus_w`` (f - w without the round-off of forming
    f, NaN at solid), ``residual_modulo_mass``, ``alpha`` (density drift
    per step), ``picard_iterations``, ``picard_change``, ``picard_converged``, ``n_fluid``,
    ``nu``, ``tau_minus``.  ``stokes`` (default, the solver's scheme): linear equilibrium and no
    S+ (one Picard iteration is exact); False: the full scheme with the terms of second order.
    """
    solid = np.asarray(solid, dtype=bool)
    if solid.ndim != 3:
        raise ValueError("solid must be a 3-D array")
    F = np.asarray(force, dtype=np.float64).reshape(3)
    taum = _tau_minus(tau, Lambda)
    nu = (tau - 0.5) / 3.0
    fluid = ~solid
    nf = int(fluid.sum())
    node_id = -np.ones(solid.shape, dtype=np.int64)
    node_id[fluid] = np.arange(nf)
    cut = frozenset(cut)
    if any((*((np.array(k[:3]) + C[k[3]]) % solid.shape), OPP[k[3]]) not in cut for k in cut):
        raise ValueError("cut: every cut link must be listed from both ends")
    links = _boundary_links(solid, delta if callable(delta) else dict(delta), cut)

    # collision: g -> K g + s(force, u_frozen), K force-free (from unit vectors, one node)
    K = collide_dev(np.eye(_Q), np.zeros(3), tau, taum, np.zeros((3, _Q)))
    n = _Q * nf
    key = (solid.shape, solid.tobytes(), tuple(links), float(tau), float(Lambda))
    if _CACHE.get("key") != key:
        P = _stream_matrix(solid, node_id, nf, links)
        L = P @ sp.kron(sp.csr_matrix(K), sp.identity(nf, format="csr"), format="csr")
        wvec = np.repeat(W, nf)
        A = sp.bmat([[sp.identity(n, format="csr") - L, sp.csr_matrix(wvec[:, None])],
                     [sp.csr_matrix(np.ones((1, n))), None]], format="csc")
        _CACHE.clear()
        _CACHE.update(key=key, P=P, A=A, lu=spla.splu(A))
    P, A, lu = _CACHE["P"], _CACHE["A"], _CACHE["lu"]

    def solve(rhs):
        x = lu.solve(rhs)
        return x + lu.solve(rhs - A @ x)       # one step of iterative refinement

    uq = np.zeros((3, nf))
    change, n_iter, converged = np.inf, 0, False
    for n_iter in range(1, max(1, int(picard)) + 1):  # noqa: B007 (reported after the loop)
        s = collide_dev(np.zeros((_Q, nf)), F, tau, taum, uq, stokes)
        x = solve(np.concatenate([P @ s.ravel(), [0.0]]))
        g = x[:n].reshape(_Q, nf)
        u = _Cf.T @ g + 0.5 * F[:, None]
        change = float(np.abs(u - uq).max()) if nf else 0.0
        uq = u
        if change <= tol * max(float(np.abs(u).max()) if nf else 0.0, 1e-300):
            converged = True
            break
    alpha = float(x[n])

    # diagnostics with the full nonlinear collision and array streaming
    shape = solid.shape
    g3 = np.full((_Q, *shape), np.nan)
    g3[:, fluid] = g
    gt3 = np.full((_Q, *shape), np.nan)
    gt3[:, fluid] = collide_dev(g, F, tau, taum, None, stokes)
    res = (stream_dev(gt3, solid, links) - g3)[:, fluid]
    mass_defect = float(res.sum())
    a_est = mass_defect / nf if nf else 0.0
    residual = float(np.abs(res).max()) if nf else 0.0
    residual_mm = float(np.abs(res - a_est * W[:, None]).max()) if nf else 0.0

    f = g3 + W[:, None, None, None]
    u3 = np.zeros((3, *shape))
    u3[:, fluid] = u
    rho = np.full(shape, np.nan)
    rho[fluid] = 1.0 + g.sum(axis=0)
    mean_u = u.sum(axis=1) / solid.size
    fn = float(np.linalg.norm(F))
    k = nu * float(mean_u @ F) / fn ** 2 if fn > 0 else float("nan")
    return {"f": f, "f_minus_w": g3, "u": u3, "rho": rho, "mean_u": mean_u, "k": k,
            "residual": residual, "mass_defect": mass_defect,
            "residual_modulo_mass": residual_mm, "alpha": alpha,
            "picard_iterations": n_iter, "picard_change": change, "picard_converged": converged,
            "n_fluid": nf, "nu": nu, "tau_minus": taum}
