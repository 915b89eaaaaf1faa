"""``permeability()``: D3Q19 TRT lattice-Boltzmann Stokes solver returning a :class:`FlowResult`.

Units: lattice units are voxels and time steps; ``voxel_size`` (metres) converts the permeability
to m^2 (``k_m2 = k_lu * voxel_size**2``) and darcy (1 darcy = 9.869233e-13 m^2).
"""

from __future__ import annotations

import hashlib
import math
import os
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from . import _kernels as K
from . import sparse
from .lattice import CS2, Q

__all__ = ["DARCY", "FlowResult", "permeability", "memory_estimate", "VELOCITY_DEFINITION"]

DARCY = 9.869233e-13  # m^2
VELOCITY_DEFINITION = (
    "superficial velocity: sum of u over all fluid nodes divided by the number of voxels of the "
    "sample (fluid and grain; a mirrored copy counts, appended wall layers do not)"
)
REYNOLDS_DEFINITION = (
    "Re = U_i d_h / nu with U_i the mean interstitial speed (L1 norm of the velocity summed over "
    "fluid nodes / fluid nodes) and d_h = 4 * fluid voxels / pore-grain faces (voxels)"
)
MACH_DEFINITION = "Ma = max over fluid nodes of |u| / c_s, c_s = 1/sqrt(3)"
RE_LIMIT = 0.1
MA_LIMIT = 0.05
_DIRECTIONS = ("x", "y", "z", "xyz")
_COLLISIONS = ("trt", "bgk")
_DTYPES = ("float32", "float64")
_DEFAULT_BOUNDARY = ("periodic", "periodic", "mirror")


@dataclass(frozen=True, eq=False)
class FlowResult:
    """Permeability of a voxel image and how it was obtained.

    ``tensor_lu[i, j]`` is the permeability (lattice units, voxel^2) from the superficial velocity
    component ``i`` under a body force along ``j``; columns of directions that were not run are NaN,
    columns of directions without a percolating path are 0.  If the run did not converge the tensor
    is NaN and the last estimate is kept in ``tensor_last_lu`` (it is not a valid permeability).
    ``history`` rows are ``(axis, steps, residual, mean velocity along the force)`` after every
    convergence window (the convergence history; not stored in ``to_attrs``).
    """

    direction: str
    tensor_lu: np.ndarray
    tensor_last_lu: np.ndarray
    voxel_size: float
    porosity: float
    connected_porosity: float
    percolates: bool
    reason: str
    converged: bool
    steps: tuple
    residual: tuple
    reynolds: float
    mach: float
    tau: float
    tau_minus: float
    collision: str
    magic: float
    dtype: str
    force: float
    nu: float
    wall_time_s: float
    mlups: float
    n_pore: int
    bytes_per_node: float
    boundary: tuple
    boundary_note: str
    velocity: np.ndarray | None = field(default=None, repr=False)
    history: np.ndarray | None = field(default=None, repr=False)
    velocity_definition: str = VELOCITY_DEFINITION
    reynolds_definition: str = REYNOLDS_DEFINITION
    mach_definition: str = MACH_DEFINITION

    @property
    def k_lu(self) -> float:
        """Permeability along ``direction`` (voxel^2); for ``"xyz"`` the mean of the diagonal."""
        if self.direction == "xyz":
            return float(np.mean(np.diag(self.tensor_lu)))
        a = "xyz".index(self.direction)
        return float(self.tensor_lu[a, a])

    @property
    def k_m2(self) -> float:
        """Permeability in m^2."""
        return self.k_lu * self.voxel_size**2

    @property
    def k_darcy(self) -> float:
        """Permeability in darcy (1 darcy = 9.869233e-13 m^2)."""
        return self.k_m2 / DARCY

    @property
    def tensor_m2(self) -> np.ndarray:
        return self.tensor_lu * self.voxel_size**2

    @property
    def tensor_darcy(self) -> np.ndarray:
        return self.tensor_m2 / DARCY

    def to_attrs(self) -> dict:
        """Flat dict of scalars, strings and small arrays for HDF5 attributes (no velocity)."""
        out = {}
        for name in self.__dataclass_fields__:
            if name in ("velocity", "history"):
                continue
            v = getattr(self, name)
            if isinstance(v, tuple):
                v = np.asarray(v) if not (v and isinstance(v[0], str)) else ",".join(v)
            out[name] = v
        out.update(
            k_lu=self.k_lu,
            k_m2=self.k_m2,
            k_darcy=self.k_darcy,
            tensor_m2=self.tensor_m2,
            tensor_darcy=self.tensor_darcy,
        )
        return out


# ----------------------------------------------------------------------------- validation


def _check_choice(name, value, allowed):
    if not isinstance(value, str) or value not in allowed:
        raise ValueError(f"{name}={value!r} is not one of {', '.join(map(repr, allowed))}")
    return value


def _check_positive(name, value, *, above=0.0, integer=False):
    ok = (
        isinstance(value, (int, np.integer))
        if integer
        else isinstance(value, (int, float, np.integer, np.floating))
    )
    if isinstance(value, bool) or not ok or not math.isfinite(float(value)) or value <= above:
        kind = "an integer" if integer else "a finite number"
        raise ValueError(f"{name}={value!r} must be {kind} > {above}")
    return int(value) if integer else float(value)


def _normalise_boundary(boundary) -> tuple:
    if boundary is None:
        return _DEFAULT_BOUNDARY
    if isinstance(boundary, str):
        _check_choice("boundary", boundary, sparse.BOUNDARIES)
        return (boundary,) * 3
    if isinstance(boundary, dict):
        bad = set(boundary) - set("xyz")
        if bad:
            raise ValueError(f"boundary keys {sorted(bad)} are not axes; use 'x', 'y', 'z'")
        out = list(_DEFAULT_BOUNDARY)
        for a, kind in boundary.items():
            out["xyz".index(a)] = _check_choice(f"boundary[{a!r}]", kind, sparse.BOUNDARIES)
        return tuple(out)
    if isinstance(boundary, (tuple, list)) and len(boundary) == 3:
        return tuple(
            _check_choice(f"boundary[{a!r}]", k, sparse.BOUNDARIES)
            for a, k in zip("xyz", boundary, strict=True)
        )
    raise ValueError(
        f"boundary={boundary!r} must be None, one of {sparse.BOUNDARIES}, a 3-tuple of them "
        "(x, y, z) or a dict such as {'z': 'mirror'}"
    )


def _check_image(alpha) -> np.ndarray:
    a = np.asarray(alpha)
    if a.ndim != 3:
        raise ValueError(f"alpha must be a 3-D image alpha[ix, iy, iz], got shape {a.shape}")
    if a.dtype != np.bool_ and not np.issubdtype(a.dtype, np.integer):
        raise ValueError(f"alpha must be an integer or boolean image of 0/1, got dtype {a.dtype}")
    if a.size and (a.min() < 0 or a.max() > 1):
        raise ValueError(
            f"alpha must contain only 0 (grain) and 1 (pore), found values in "
            f"[{a.min()}, {a.max()}]"
        )
    return a.astype(np.uint8, copy=False)


# ----------------------------------------------------------------------------- memory


def mem_available() -> int | None:
    """``MemAvailable`` of /proc/meminfo in bytes, or None where it cannot be read."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        return None
    return None


def bytes_per_node(n: int, dtype: str) -> int:
    """Persistent bytes per pore node: populations (19 x itemsize), AA addresses (18 x 4 or 8),
    node index (4 or 8)."""
    item = np.dtype(dtype).itemsize
    idx = 4 if Q * n < 2**31 else 8
    return Q * item + (Q - 1) * idx + idx


def memory_estimate(n_pore: int, n_voxels: int, dtype: str, return_velocity: bool) -> int:
    """Peak bytes of a run: persistent per-node arrays plus the box-sized temporaries of the
    table build (uint8 domain + index map) or of the velocity export (3 float32 per voxel)."""
    idx = 4 if Q * n_pore < 2**31 else 8
    box = n_voxels * (1 + idx + 4)  # domain, index map, labels / distance temporaries
    if return_velocity:
        box = max(box, n_voxels * 12)
    return n_pore * bytes_per_node(n_pore, dtype) + box


# ----------------------------------------------------------------------------- checkpoint


def _fingerprint(nodes, shape, params) -> str:
    h = hashlib.sha1(np.ascontiguousarray(nodes).tobytes())
    h.update(repr((tuple(shape), params)).encode())
    return h.hexdigest()


def _load_checkpoint(path, fingerprint):
    import h5py

    if path is None or not os.path.exists(path):
        return {}
    with h5py.File(path, "r") as fh:
        if fh.attrs.get("fingerprint") != fingerprint:
            raise ValueError(
                f"checkpoint={os.fspath(path)!r} was written for a different image or parameters; "
                "delete it or pass another checkpoint path"
            )
        out = {}
        for d in fh:
            g = fh[d]
            out[d] = {k: g.attrs[k] for k in g.attrs}
            if "f" in g:
                out[d]["f"] = g["f"][...]
        return out


def _save_checkpoint(path, fingerprint, state):
    import h5py

    path = os.fspath(path)
    tmp = f"{path}.tmp-{os.getpid()}"
    with h5py.File(tmp, "w") as fh:
        fh.attrs["fingerprint"] = fingerprint
        for d, st in state.items():
            g = fh.create_group(d)
            for k, v in st.items():
                if k == "f":
                    g.create_dataset("f", data=v)
                else:
                    g.attrs[k] = v
    os.replace(tmp, path)


# ----------------------------------------------------------------------------- main entry


def permeability(
    alpha,
    voxel_size: float,
    direction: str = "z",
    *,
    tau: float = 1.0,
    collision: str = "trt",
    magic: float = 3.0 / 16.0,
    dtype: str = "float32",
    tol: float = 1e-6,
    window: int = 100,
    max_steps: int = 100_000,
    boundary=None,
    force: float | None = None,
    progress: bool = True,
    return_velocity: bool = False,
    checkpoint=None,
) -> FlowResult:
    """Darcy permeability of a voxel image by a D3Q19 lattice-Boltzmann Stokes-flow simulation.

    Parameters
    ----------
    alpha : (nx, ny, nz) array of 0/1
        Void indicator ``alpha[ix, iy, iz]``: 1 pore, 0 grain.
    voxel_size : float
        Edge of one voxel in metres.
    direction : {"z", "x", "y", "xyz"}
        Force (and permeability) direction; ``"xyz"`` runs the three and returns the full tensor.
    tau : float
        Symmetric relaxation time (> 0.5); kinematic viscosity ``nu = (tau - 1/2) / 3``.
    collision : {"trt", "bgk"}
        TRT with ``(tau - 1/2)(tau_minus - 1/2) = magic``, or BGK (``tau_minus = tau``).
    magic : float
        TRT magic parameter Lambda; 3/16 puts halfway bounce-back walls exactly midway for any tau.
    dtype : {"float32", "float64"}
        Storage and arithmetic precision of the populations (stored as ``f - w``).
    tol, window : float, int
        Converged when ``|U(t) - U(t - window)| / |U(t)| < tol`` (U the mean velocity vector);
        ``window`` is an even number of steps.
    max_steps : int
        Stop unconverged after this many steps (the result then has ``converged=False`` and NaN k).
    boundary : None, str, 3-tuple or dict
        Per-axis treatment of the box faces, each ``"periodic"``, ``"mirror"`` or ``"walls"``
        (see :func:`sedflow.lbm.sparse.prepare_domain`).  Default: x, y periodic, z mirrored.
        ``"walls"`` is not allowed on a flow axis.
    force : float or None
        Body-force density magnitude (lattice units).  None chooses it from the largest inscribed
        pore radius so that the expected Ma <= 0.01 and Re <= 0.01.
    progress : bool
        Show a tqdm bar with the residual and MLUPS.
    return_velocity : bool
        Return the velocity (lattice units, float32, shape (3, nx, ny, nz), or (3, 3, nx, ny, nz)
        for ``"xyz"``, first index the force direction) on the sample grid.
    checkpoint : path or None
        HDF5 file: on Ctrl-C the populations are saved there (atomically) and the run resumes from
        it when called again with the same arguments.

    Returns
    -------
    FlowResult
        k in lattice units (``k_lu``, ``tensor_lu``), m^2 and darcy, convergence and regime data.

    Raises
    ------
    ValueError
        Bad arguments (the message names the parameter and the allowed values).
    MemoryError
        The estimated memory exceeds MemAvailable (the message gives the estimate).
    FloatingPointError
        The run diverged (NaN/Inf or Mach blow-up).
    """
    t_start = time.perf_counter()
    a = _check_image(alpha)
    voxel_size = _check_positive("voxel_size", voxel_size)
    _check_choice("direction", direction, _DIRECTIONS)
    tau = _check_positive("tau", tau, above=0.5)
    _check_choice("collision", collision, _COLLISIONS)
    magic = _check_positive("magic", magic)
    _check_choice("dtype", dtype, _DTYPES)
    tol = _check_positive("tol", tol)
    window = _check_positive("window", window, integer=True, above=1)
    if window % 2:
        raise ValueError(f"window={window} must be even (the AA pattern advances in step pairs)")
    max_steps = _check_positive("max_steps", max_steps, integer=True)
    if max_steps < window:
        raise ValueError(f"max_steps={max_steps} must be >= window={window}")
    if force is not None:
        force = _check_positive("force", force)
    bnd = _normalise_boundary(boundary)
    axes = [0, 1, 2] if direction == "xyz" else ["xyz".index(direction)]
    for ax in axes:
        if bnd[ax] == "walls":
            raise ValueError(
                f"boundary[{'xyz'[ax]!r}]='walls' closes the flow direction {'xyz'[ax]!r}; "
                "use 'mirror' or 'periodic' along the flow axis"
            )

    nu = (tau - 0.5) / 3.0
    tau_minus = 0.5 + magic / (tau - 0.5) if collision == "trt" else tau
    factor = 2 ** sum(b == "mirror" for b in bnd)
    n_sample = a.size * factor
    porosity = float(a.mean()) if a.size else 0.0

    # memory: refuse before any large allocation (upper bound: every pore voxel is kept)
    n_upper = int(np.count_nonzero(a)) * factor
    vox_dom = int(np.prod([s + (b == "walls") for s, b in zip(a.shape, bnd, strict=True)])) * factor
    need = memory_estimate(n_upper, vox_dom, dtype, return_velocity)
    avail = mem_available()
    if avail is not None and need > avail:
        raise MemoryError(
            f"permeability() needs an estimated {need / 2**30:.2f} GiB ({n_upper} pore nodes x "
            f"{bytes_per_node(n_upper, dtype)} B + box temporaries for {vox_dom} voxels) but only "
            f"{avail / 2**30:.2f} GiB is available (MemAvailable); crop the image or use "
            "dtype='float32'"
        )

    common = dict(
        direction=direction,
        voxel_size=voxel_size,
        porosity=porosity,
        tau=tau,
        tau_minus=tau_minus,
        collision=collision,
        magic=magic,
        dtype=dtype,
        nu=nu,
        boundary=bnd,
    )

    # percolation (face connectivity on the sample)
    periodic_axes = [i for i, b in enumerate(bnd) if b == "periodic"]
    keep = np.zeros(a.shape, dtype=bool)
    perc = {}
    for ax in axes:
        m = sparse.percolating_mask(a, ax, periodic_axes)
        perc[ax] = bool(m.any())
        keep |= m
    connected = float(keep.mean()) if a.size else 0.0
    not_perc = [("xyz"[ax]) for ax in axes if not perc[ax]]
    reason = (
        f"no face-connected pore path joins the two faces normal to {', '.join(not_perc)}: "
        "k = 0 there"
        if not_perc
        else ""
    )
    tensor = np.full((3, 3), np.nan)
    for ax in axes:
        if not perc[ax]:
            tensor[:, ax] = 0.0
    run_axes = [ax for ax in axes if perc[ax]]
    if not run_axes:
        return FlowResult(
            tensor_lu=tensor,
            tensor_last_lu=tensor.copy(),
            connected_porosity=connected,
            percolates=False,
            reason=reason,
            converged=True,
            steps=(),
            residual=(),
            reynolds=0.0,
            mach=0.0,
            force=0.0,
            wall_time_s=time.perf_counter() - t_start,
            mlups=0.0,
            n_pore=0,
            bytes_per_node=float(bytes_per_node(0, dtype)),
            boundary_note="not run",
            **common,
        )

    domain, note = sparse.prepare_domain(keep.astype(np.uint8), bnd)
    del keep
    if domain.all():
        raise ValueError(
            "the domain has no grain voxel and every axis wraps: the permeability is unbounded; "
            "use boundary='walls' on a transverse axis or a real porous image"
        )
    nodes = sparse.pore_nodes(domain)
    n = len(nodes)
    faces = sparse.interface_faces(domain)
    d_h = 4.0 * n / faces
    radius = max(sparse.inscribed_radius_bound(domain), 0.5)
    cs = math.sqrt(CS2)
    if force is None:
        g = min(0.01 * cs * 2.0 * nu / radius**2, 0.01 * nu**2 / radius**3)
    else:
        g = force
        ma_est = g * radius**2 / (2.0 * nu) / cs
        if ma_est > MA_LIMIT:
            raise ValueError(
                f"force={force!r} gives an expected Mach number {ma_est:.3g} > {MA_LIMIT} for the "
                f"largest pore (radius {radius:.1f} voxels); use force=None (automatic) or a force "
                f"<= {MA_LIMIT * cs * 2 * nu / radius**2:.3g}"
            )
    aa = sparse.aa_addresses(domain, nodes)
    shape = domain.shape
    del domain

    params = (direction, tau, collision, magic, dtype, g, bnd)
    fp = _fingerprint(nodes, shape, params)
    state = _load_checkpoint(checkpoint, fp)
    steps_all, res_all, conv_all, ma_all, re_all, hist = [], [], [], [], [], []
    last = np.full((3, 3), np.nan)
    velocity = [] if return_velocity else None
    updates = 0
    t_steps = 0.0
    for ax in axes:
        if not perc[ax]:
            continue
        fvec = np.zeros(3)
        fvec[ax] = g
        st = state.get("xyz"[ax], {})
        if st.get("done", False) and not return_velocity:
            U, steps, res, conv = st["U"], int(st["steps"]), float(st["residual"]), bool(st["conv"])
            ma = float(st["ma"])
            ff = None
        else:
            U, steps, res, conv, ma, ff, dt = _run_direction(
                aa,
                n,
                n_sample,
                nu,
                tau,
                tau_minus,
                fvec,
                dtype,
                tol,
                window,
                max_steps,
                progress,
                st,
                checkpoint,
                fp,
                state,
                "xyz"[ax],
                hist,
            )
            updates += (steps - int(st.get("steps", 0))) * n
            t_steps += dt
        last[:, ax] = nu * U / g
        if conv:
            tensor[:, ax] = last[:, ax]
        u_int = float(np.abs(U).sum()) * n_sample / n
        re_all.append(u_int * d_h / nu)
        ma_all.append(ma)
        steps_all.append(steps)
        res_all.append(res)
        conv_all.append(conv)
        if return_velocity:
            out = np.zeros((3, int(np.prod(shape))), dtype=np.float32)
            K.velocity_field(ff, n, 0.5 * fvec[0], 0.5 * fvec[1], 0.5 * fvec[2], nodes, out)
            out = out.reshape((3, *shape))[:, : a.shape[0], : a.shape[1], : a.shape[2]]
            velocity.append(np.ascontiguousarray(out))
        state["xyz"[ax]] = dict(U=U, steps=steps, residual=res, conv=conv, ma=ma, done=True)
        del ff

    converged = all(conv_all)
    re_max, ma_max = max(re_all), max(ma_all)
    if not converged:
        warnings.warn(
            f"LBM run not converged after {max(steps_all)} steps (residual {max(res_all):.3g} >= "
            f"tol {tol}); the permeability is reported as NaN (last estimate in tensor_last_lu)",
            RuntimeWarning,
            stacklevel=2,
        )
    if re_max > RE_LIMIT or ma_max > MA_LIMIT:
        warnings.warn(
            f"flow is outside the Stokes regime: Re = {re_max:.3g} (limit {RE_LIMIT}), "
            f"Ma = {ma_max:.3g} (limit {MA_LIMIT}); reduce force",
            RuntimeWarning,
            stacklevel=2,
        )
    if velocity is not None:
        velocity = (
            velocity[0]
            if direction != "xyz"
            else np.stack(
                [
                    velocity[run_axes.index(ax)] if perc[ax] else np.zeros_like(velocity[0])
                    for ax in axes
                ]
            )
        )
    return FlowResult(
        tensor_lu=tensor,
        tensor_last_lu=last,
        connected_porosity=connected,
        percolates=not not_perc,
        reason=reason,
        converged=converged,
        steps=tuple(steps_all),
        residual=tuple(res_all),
        history=np.asarray(hist, dtype=np.float64).reshape(-1, 4),
        reynolds=re_max,
        mach=ma_max,
        force=g,
        wall_time_s=time.perf_counter() - t_start,
        mlups=updates / t_steps / 1e6 if t_steps > 0 else 0.0,
        n_pore=n,
        bytes_per_node=float(bytes_per_node(n, dtype)),
        boundary_note=note,
        velocity=velocity,
        **common,
    )


def _run_direction(
    aa,
    n,
    n_sample,
    nu,
    tau,
    tau_minus,
    fvec,
    dtype,
    tol,
    window,
    max_steps,
    progress,
    st,
    checkpoint,
    fp,
    state,
    name,
    hist,
):
    """Step one force direction to convergence: U, steps, residual, converged, Ma, ff, dt.

    Appends ``(axis, steps, residual, U_axis)`` to ``hist`` after every window."""
    cst, kp, km = K.make_constants(1.0 / tau, 1.0 / tau_minus, fvec, dtype)
    hf = 0.5 * fvec
    if "f" in st:
        ff = np.ascontiguousarray(st["f"], dtype=dtype)
        if ff.shape != (Q * n,):
            raise ValueError("checkpoint population array does not match the image")
        steps = int(st["steps"])
        prev = np.asarray(st["prev"]) if bool(st.get("has_prev", False)) else None
    else:
        ff = np.zeros(Q * n, dtype=dtype)
        steps, prev = 0, None
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=max_steps, initial=steps, desc=f"LBM {name}", unit="step", leave=False)
    res, conv, ma = math.inf, False, 0.0
    U = np.zeros(3)
    pending_odd = False
    t0 = time.perf_counter()
    start_steps = steps
    try:
        while steps < max_steps:
            for _ in range(window // 2):
                K.step_even(ff, n, cst, kp, km)
                pending_odd = True
                K.step_odd(ff, aa, n, cst, kp, km)
                pending_odd = False
            steps += window
            s = K.velocity_stats(ff, n, hf[0], hf[1], hf[2])
            if not np.all(np.isfinite(s)):
                raise FloatingPointError(
                    f"LBM run diverged (NaN/Inf in the populations) at step {steps}; "
                    "lower force or raise tau"
                )
            U = s[:3] / n_sample
            ma = math.sqrt(s[3] / CS2)
            if ma > 0.5:
                raise FloatingPointError(
                    f"LBM run diverged: Mach number {ma:.3g} at step {steps}; lower force"
                )
            if prev is not None:
                norm = float(np.linalg.norm(U))
                res = float(np.linalg.norm(U - prev)) / norm if norm > 0 else math.inf
            hist.append(("xyz".index(name), steps, res, float(U["xyz".index(name)])))
            if prev is not None and res < tol:
                conv = True
                break
            prev = U
            if bar is not None:
                el = time.perf_counter() - t0
                bar.update(window)
                bar.set_postfix(
                    residual=f"{res:.2e}", MLUPS=f"{(steps - start_steps) * n / el / 1e6:.1f}"
                )
    except KeyboardInterrupt:
        if pending_odd:
            K.step_odd(ff, aa, n, cst, kp, km)
        if checkpoint is not None:
            state[name] = dict(
                f=ff,
                steps=steps,
                prev=prev if prev is not None else np.zeros(3),
                has_prev=prev is not None,
                done=False,
            )
            _save_checkpoint(checkpoint, fp, state)
        raise
    finally:
        if bar is not None:
            bar.close()
    return U, steps, res, conv, ma, ff, time.perf_counter() - t0
