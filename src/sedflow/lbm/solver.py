"""``permeability()``: D3Q19 TRT lattice-Boltzmann Stokes solver returning a :class:`FlowResult`.

Units: lattice units are voxels and time steps; ``voxel_size`` (metres) converts the permeability
to m^2 (``k_m2 = k_lu * voxel_size**2``) and darcy (1 darcy = 9.869233e-13 m^2).
"""

from __future__ import annotations

import math
import time
import warnings

import numpy as np

from . import sparse
from .arguments import check_image, check_positive, check_run_arguments
from .checkpoint import fingerprint, load_checkpoint, remove_checkpoint, save_checkpoint
from .fields import profile_on_sample, velocity_on_sample
from .interior import interior_permeability
from .lattice import CS2
from .links import DomainWalls, domain_walls
from .memory import bytes_per_node, check_memory, memory_estimate
from .notes import MA_LIMIT, setup_notes, warn_run
from .result import DARCY, VELOCITY_DEFINITION, FlowResult
from .stepping import Problem, run_direction

__all__ = ["DARCY", "FlowResult", "permeability", "memory_estimate", "VELOCITY_DEFINITION"]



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
    walls=None,
    gap_scheme: str = "halfway",
    link_scheme: str = "cli",
    mirror: str = "half",
    initial_velocity=None,
    initial_k: float | None = None,
    progress: bool | None = None,
    return_velocity: bool = False,
    interior_margin: int | None = None,
    checkpoint=None,
    keep_checkpoint: bool = False,
    device: str = "auto",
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
        Symmetric relaxation time (> 0.5); kinematic viscosity ``nu = (tau - 1/2) / 3``. With
        TRT the steady k does not depend on it, the steps do: 0.6 needs ~2.4x fewer on dense,
        coarsely resolved beds (mixture D at 3-6 voxels per R50), but open pores of many voxels
        relax as d^2/nu and stall there (a phi = 0.05 sphere cell did not converge in 30 000
        steps at 0.6, 11 300 at 1.0), so the default is 1.0 (docs/lbm.md).
    collision : {"trt", "bgk"}
        TRT with ``(tau - 1/2)(tau_minus - 1/2) = magic``, or BGK (``tau_minus = tau``).
    magic : float
        TRT magic parameter Lambda; 3/16 puts halfway bounce-back walls exactly midway for any tau.
        CLI, the gradient rule and the parabolic gap rule keep their exact cases at every
        Lambda, but with the gap rule the mixture D plug ran only from 1/8 to 1/4 (diverged at
        1/12 and 3/8; docs/lbm.md, "The gap rule and Lambda").
    dtype : {"float32", "float64"}
        Storage and arithmetic precision of the populations (stored as ``f - w``).
    tol : float
        Stop when the estimated relative error of k still left is below ``tol``
        (:mod:`sedflow.lbm.convergence`: geometric tail of the window changes of the mean
        velocity, averaged over two consecutive steps).
    window : int
        Steps between convergence checks (even: the AA pattern advances in step pairs).
    max_steps : int
        Stop unconverged after this many steps (the result then has ``converged=False`` and NaN k).
    boundary : None, str, 3-tuple or dict
        Per-axis treatment of the box faces, each ``"periodic"``, ``"mirror"`` or ``"walls"``
        (see :func:`sedflow.lbm.sparse.prepare_domain`).  Default: x, y periodic, z mirrored.
        ``"walls"`` is not allowed on a flow axis.
    force : float or None
        Body-force density magnitude (lattice units).  None chooses it from the largest inscribed
        pore radius so that the expected Ma <= 0.01 and Re <= 0.01.
    walls : WallLinks-like or None
        An object with arrays ``node``, ``direction``, ``q`` (:class:`sedflow.grains.WallLinks`).
        Wall fractions of the image's boundary links (flat voxel index, D3Q19 direction towards
        the wall, fraction of the link at the wall), computed for the same face treatment
        (``walls.boundary``, when present, must equal ``boundary``).  Given: interpolated
        bounce-back (central linear interpolation, :mod:`sedflow.lbm._kernels`); links without
        a second fluid node (two-sided, narrow gaps) get ``gap_scheme``; links without a
        fraction fall back to halfway bounce-back (counted in ``FlowResult.links``).  None:
        halfway bounce-back everywhere.
    gap_scheme : {"parabolic", "halfway"}
        Rule of the two-sided links (:mod:`sedflow.lbm.gaps`): halfway bounce-back (default), or
        the parabolic gap rule (exact for a slit of any width holding one node; not the default:
        docs/lbm.md, "Two-sided links").
    link_scheme : {"cli", "gradient"}
        Rule of the one-sided links (those with a second fluid node): central linear
        interpolation (default), or the gradient rule of :mod:`sedflow.lbm.gradient` (exact for
        quadratic flows at any wall orientation; CPU and CUDA kernels).
    mirror : {"half", "doubled"}
        How a ``"mirror"`` axis is solved.  ``"doubled"`` stores the image and its mirror copy
        (twice the nodes).  ``"half"`` (default) solves the same doubled, periodic problem on
        the image alone: by symmetry its two faces are planes across which every population is
        its mirror partner, with the sign of its deviation reversed when the force is along the
        mirrored axis (a pressure plane) and unchanged otherwise (free slip); same k and
        velocity on the sample to round-off (tested), half the memory and work.
    initial_velocity : (3, nx, ny, nz) array or None
        Start from the Stokes equilibrium of this velocity field (sample grid, any scale, e.g.
        a coarser rung's solution resampled) instead of from rest; it is scaled so that its
        superficial velocity along ``direction`` is the Darcy value of ``initial_k``.  The
        steady state, hence k, does not depend on the start; fewer steps are needed when the
        guess is close.  One direction only (not ``"xyz"``).
    initial_k : float
        Permeability guess (m^2) that sets the scale of ``initial_velocity`` (required with it).
    progress : bool
        tqdm bar with the error estimate and MLUPS: None (default) in a terminal or notebook
        only, True/False force it; ``SEDFLOW_PROGRESS=0/1`` overrides.
    return_velocity : bool
        Return the velocity (lattice units, float32, shape (3, nx, ny, nz), or (3, 3, nx, ny, nz)
        for ``"xyz"``, first index the force direction) on the sample grid.
    interior_margin : int, (int, int) or None
        Slices (voxels) left out at each end of the flow axis (or at its start and its end) for
        the interior permeability
        (:mod:`sedflow.lbm.interior`: the end effect of mirror planes removed with the pressure
        gradient it leaves; ``FlowResult.k_interior_m2``).  None: not computed.
    checkpoint : path or None
        HDF5 file: on SIGINT/SIGTERM the run stops after the current step pair, saves its state
        there (atomically) and raises ``KeyboardInterrupt``; called again with the same
        arguments it resumes to the same result as an uninterrupted run.  Removed when the run
        completes, unless ``keep_checkpoint`` (the pipeline removes it once the flow product is
        saved, so that a failure while saving does not lose a resumed run).
    device : {"auto", "cpu", "cuda"}
        Where the steps run. ``"cuda"``: the same kernels on a GPU (:mod:`sedflow.lbm.cuda`;
        ``pip install 'sedflow[cuda]'``), refused with the reason where none is usable, and
        refused when the device arrays exceed the GPU's free memory. ``"auto"`` (default):
        CUDA when a GPU is usable, else the CPU. ``FlowResult.device`` says which ran.

    Returns
    -------
    FlowResult
        k in lattice units (``k_lu``, ``tensor_lu``), m^2 and darcy, convergence and regime data.

    Raises
    ------
    ValueError
        Bad arguments (the message names the parameter and the allowed values).
    MemoryError
        The estimated memory exceeds the available memory (psutil; the message gives both).
    FloatingPointError
        The run diverged (NaN/Inf or Mach blow-up).
    """
    t_start = time.perf_counter()
    a = check_image(alpha)
    voxel_size = check_positive("voxel_size", voxel_size)
    tau = check_positive("tau", tau, above=0.5)
    magic = check_positive("magic", magic)
    tol = check_positive("tol", tol)
    window, max_steps, force, bnd, interior_margin, axes = check_run_arguments(
        a, direction, collision, dtype, window, max_steps, force, boundary, mirror,
        initial_velocity, initial_k, walls, gap_scheme, link_scheme, interior_margin)
    from .cuda import resolve_device

    requested_device = device
    device, device_name = resolve_device(device)

    nu = (tau - 0.5) / 3.0
    tau_minus = 0.5 + magic / (tau - 0.5) if collision == "trt" else tau
    factor = 2 ** sum(b == "mirror" and mirror == "doubled" for b in bnd)
    n_sample = a.size * factor
    porosity = float(a.mean()) if a.size else 0.0
    check_memory(a, bnd, dtype, return_velocity, walls, mirror, initial_velocity is not None,
                 link_scheme)
    notes, warn = setup_notes(a.shape, collision, tau, bnd)
    for msg in warn:
        warnings.warn(msg, RuntimeWarning, stacklevel=2)
    common = dict(
        notes="; ".join(notes),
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
        mirror=mirror,
        wall_scheme="halfway" if walls is None else "interpolated",
        gap_scheme="halfway" if walls is None else gap_scheme,
        link_scheme="halfway" if walls is None else link_scheme,
        device="not run",  # set below, once the domain fits a device
    )

    keep, perc, connected, reason = _percolation(a, axes, bnd)
    tensor = np.full((3, 3), np.nan)
    for ax in axes:
        if not perc[ax]:
            tensor[:, ax] = 0.0
    run_axes = [ax for ax in axes if perc[ax]]
    if not run_axes:
        return FlowResult(
            tensor_lu=tensor, tensor_last_lu=tensor.copy(), connected_porosity=connected,
            percolates=False, reason=reason, converged=True, steps=(), residual=(),
            reynolds=0.0, mach=0.0, force=0.0, wall_time_s=time.perf_counter() - t_start,
            mlups=0.0, n_pore=0, bytes_per_node=float(bytes_per_node(0, dtype)),
            boundary_note="not run", **common,
        )

    sample = dict(n_sample=n_sample, nu=nu, tau=tau, tau_minus=tau_minus, dtype=dtype, tol=tol,
                  window=window, max_steps=max_steps, progress=progress, device=device,
                  cpu_if_too_big=requested_device == "auto", gap_scheme=gap_scheme,
                  link_scheme=link_scheme if walls is not None else "cli")
    prob, nodes, shape, note, g, d_h = prepare_problem(keep, bnd, mirror, walls, a.shape, force,
                                                       **sample)
    prob.keep_populations = bool(return_velocity) or interior_margin is not None
    common["device"] = "cpu" if prob.device == "cpu" else f"cuda: {device_name}"
    if prob.device != device:
        common["notes"] = "; ".join(filter(None, [common["notes"], prob.device_note]))
    del keep
    n = prob.n
    dwalls = prob.walls
    if initial_velocity is not None:
        prob.initial = _initial_start(initial_velocity, initial_k, voxel_size, g, nodes, shape,
                                      a.shape, bnd, axes[0], prob)

    params = (direction, tau, collision, magic, dtype, g, bnd, tol, window,
              _walls_digest(dwalls), mirror, _initial_digest(prob.initial))
    fp = fingerprint(nodes, shape, params)
    state = load_checkpoint(checkpoint, fp)
    resumed = [f"{d} at step {int(v['steps'])}" for d, v in sorted(state.items())
               if isinstance(v, dict) and "steps" in v]
    if resumed:  # said in the result and the run summary ("flow notes")
        note = "resumed from the checkpoint (" + ", ".join(resumed) + ")"
        common["notes"] = "; ".join(filter(None, [common["notes"], note]))
    out, hist, last, velocity, interior, profiles, updates, t_steps = _solve_directions(
        prob, run_axes, state, checkpoint, fp, tensor, g=g, nu=nu, n_sample=n_sample, d_h=d_h,
        nodes=nodes, shape=shape, sample_shape=a.shape, return_velocity=return_velocity,
        interior_margin=interior_margin)
    if not keep_checkpoint:
        remove_checkpoint(checkpoint)

    converged = all(out["conv"])
    re_max, ma_max = max(out["re"]), max(out["ma"])
    warn_run(converged, out, tol, re_max, ma_max)
    if velocity is not None:
        velocity = velocity[0] if direction != "xyz" else np.stack(
            [velocity[run_axes.index(ax)] if perc[ax] else np.zeros_like(velocity[0])
             for ax in axes])
    return FlowResult(
        tensor_lu=tensor,
        tensor_last_lu=last,
        connected_porosity=connected,
        percolates=not reason,
        reason=reason,
        converged=converged,
        steps=tuple(out["steps"]),
        residual=tuple(out["res"]),
        convergence_error=tuple(out["err"]),
        history=np.asarray(hist, dtype=np.float64).reshape(-1, 4),
        reynolds=re_max,
        mach=ma_max,
        force=g,
        wall_time_s=time.perf_counter() - t_start,
        mlups=updates / t_steps / 1e6 if t_steps > 0 else 0.0,
        n_pore=n,
        bytes_per_node=float(bytes_per_node(n, dtype))
        + (dwalls.n_interpolated * (4 + np.dtype(dtype).itemsize) / n if n else 0.0),
        boundary_note=note,
        links=dwalls.counts(),
        interior_lu=tuple(interior),
        profiles=tuple(profiles),
        velocity=velocity,
        **common,
    )


def _solve_directions(prob, run_axes, state, checkpoint, fp, tensor, *, g, nu, n_sample, d_h,
                      nodes, shape, sample_shape, return_velocity, interior_margin) -> tuple:
    """Run each force direction of ``run_axes`` (or take it, done, from the checkpoint
    ``state``): fills the converged columns of ``tensor`` and returns ``(out, hist, last,
    velocity, interior, profiles, updates, t_steps)``, the per-direction figures, the history
    rows, the last columns whether converged or not, the velocity fields, the interior k rows,
    the slice profiles, the node updates stepped and the stepping time [s]."""
    n = prob.n
    out = dict(steps=[], res=[], conv=[], ma=[], re=[], err=[])
    hist = []
    last = np.full((3, 3), np.nan)
    velocity = [] if return_velocity else None
    interior, profiles = [], []
    updates, t_steps = 0, 0.0
    for ax in run_axes:
        fvec = np.zeros(3)
        fvec[ax] = g
        name = "xyz"[ax]
        st = state.get(name, {})
        if st.get("done", False) and not return_velocity and (
                interior_margin is None or "profile" in st):
            run = dict(U=st["U"], steps=int(st["steps"]), res=float(st["residual"]),
                       conv=bool(st["conv"]), ma=float(st["ma"]), err=float(st["err"]), ff=None,
                       dt=0.0, hist=[tuple(r) for r in st["hist"]], profile=st.get("profile"))
        else:
            run = run_direction(prob, fvec, ax, st, checkpoint, fp, state)
            updates += (run["steps"] - int(st.get("steps", 0))) * n
            t_steps += run["dt"]
        hist.extend(run["hist"])
        U = run["U"]
        last[:, ax] = nu * U / g
        if run["conv"]:
            tensor[:, ax] = last[:, ax]
        out["re"].append(float(np.abs(U).sum()) * n_sample / n * d_h / nu)
        for key in ("steps", "res", "conv", "ma", "err"):
            out[key].append(run[key])
        if return_velocity:
            velocity.append(velocity_on_sample(run["ff"], prob, fvec, nodes, shape, sample_shape))
        done = dict(U=U, steps=run["steps"], residual=run["res"], conv=run["conv"],
                    ma=run["ma"], err=run["err"], done=True,
                    hist=np.asarray(run["hist"], np.float64).reshape(-1, 4))
        if interior_margin is not None:
            prof = run.get("profile")
            if prof is None:
                prof = profile_on_sample(run["ff"], prob, fvec, nodes, shape, sample_shape[ax])
            done["profile"] = prof
            profiles.append(prof)
            cross = int(np.prod(sample_shape)) // sample_shape[ax]  # voxels per slice
            ik = interior_permeability(prof, cross, g, nu, interior_margin)
            interior.append((ik.k_lu if run["conv"] else math.nan, *ik.window,
                             ik.pressure_gradient))
        state[name] = done
        if checkpoint is not None and len(run_axes) > 1:
            save_checkpoint(checkpoint, fp, state)
    return out, hist, last, velocity, interior, profiles, updates, t_steps


def prepare_problem(keep, bnd, mirror, walls, image_shape, force, *, n_sample, nu, tau,
                    tau_minus, dtype, tol, window, max_steps, progress, device="cpu",
                    cpu_if_too_big=False, gap_scheme="halfway", link_scheme="cli"):
    """The solver's domain and the :class:`~sedflow.lbm.stepping.Problem` of a pore mask.

    ``keep`` is the image's percolating pore mask; returns ``(prob, nodes, domain shape,
    boundary note, body force g, hydraulic diameter d_h)``. With ``device="cuda"`` the device
    arrays are checked against the GPU's free memory first: too big is a MemoryError, or,
    with ``cpu_if_too_big`` (``device="auto"``), a CPU run (``prob.device_note`` says why).
    """
    symmetric = tuple(b == "mirror" and mirror == "half" for b in bnd)
    domain, note = sparse.prepare_domain(keep.astype(np.uint8), bnd, mirror)
    if domain.all():
        raise ValueError(
            "the domain has no grain voxel and every axis wraps: the permeability is unbounded; "
            "use boundary='walls' on a transverse axis or a real porous image"
        )
    nodes = sparse.pore_nodes(domain)
    n = len(nodes)
    d_h = 4.0 * n / sparse.interface_faces(domain)
    g = _body_force(domain, nu, force, symmetric)
    aa = sparse.aa_addresses(domain, nodes, symmetric)
    planes = sparse.plane_links(domain, nodes, symmetric)
    shape = domain.shape
    del domain
    dwalls = domain_walls(walls, image_shape, bnd, shape, nodes, aa, dtype, planes, gap_scheme,
                          link_scheme, tau, magic=(tau - 0.5) * (tau_minus - 0.5))
    device_note = ""
    if device == "cuda":
        from .cuda import check_gpu_memory, device_bytes

        try:
            gl, gr = dwalls.gaps, dwalls.grad
            check_gpu_memory(device_bytes(n, dtype, aa.dtype.itemsize, dwalls.n_interpolated,
                                          0 if planes is None else len(planes),
                                          0 if gl is None else len(gl.gj),
                                          0 if gl is None else len(gl.gwa),
                                          0 if gr is None else len(gr.rj),
                                          0 if gr is None else gr.n_links,
                                          0 if gr is None else len(gr.sj)))
        except MemoryError as err:
            if not cpu_if_too_big:
                raise
            device, device_note = "cpu", f"ran on the CPU (device='auto'): {err}"
            warnings.warn(device_note, RuntimeWarning, stacklevel=3)
    prob = Problem(aa, n, n_sample, nu, tau, tau_minus, dtype, dwalls, tol, window, max_steps,
                   progress, symmetric=symmetric, device=device, device_note=device_note)
    return prob, nodes, shape, note, g, d_h


def _initial_start(field, k_m2, voxel_size, g, nodes, shape, sample_shape, bnd, ax, prob):
    """Node velocities (3, n) float32 of the start: the field scaled to the Darcy velocity of
    ``k_m2`` (superficial, lattice units ``U = k g / nu``)."""
    from .initial import node_velocity

    u = node_velocity(np.asarray(field, np.float32), nodes, shape, sample_shape, bnd, ax)
    mean = float(u[ax].sum(dtype=np.float64)) / prob.n_sample
    if not (math.isfinite(mean) and mean > 0):
        raise ValueError(f"initial_velocity has a superficial mean {mean:.3g} along the force; "
                         "it must be positive (a flow in the force direction)")
    target = k_m2 / voxel_size**2 * g / prob.nu
    u *= np.float32(target / mean)
    return u


def _initial_digest(u) -> str:
    import hashlib

    return "rest" if u is None else hashlib.sha1(np.ascontiguousarray(u).tobytes()).hexdigest()


def _walls_digest(dw: DomainWalls) -> str:
    import hashlib

    h = hashlib.sha1(dw.wptr.tobytes())
    h.update(dw.wa.tobytes())
    h.update(dw.wkappa.tobytes())
    if dw.gaps is not None:
        for arr in dw.gaps.node_arrays():
            h.update(arr.tobytes())
    return h.hexdigest()


def _percolation(a, axes, bnd):
    """Mask of the pore voxels kept (clusters percolating in a requested direction), the
    per-axis percolation flags, the kept fraction and the reason for blocked directions."""
    periodic_axes = [i for i, b in enumerate(bnd) if b == "periodic"]
    keep = np.zeros(a.shape, dtype=bool)
    perc = {}
    for ax in axes:
        m = sparse.percolating_mask(a, ax, periodic_axes)
        perc[ax] = bool(m.any())
        keep |= m
    connected = float(keep.mean()) if a.size else 0.0
    blocked = ["xyz"[ax] for ax in axes if not perc[ax]]
    reason = (
        f"no face-connected pore path joins the two faces normal to {', '.join(blocked)}: "
        "k = 0 there" if blocked else ""
    )
    return keep, perc, connected, reason


def _body_force(domain, nu, force, symmetric) -> float:
    radius = max(sparse.inscribed_radius_bound(domain, symmetric), 0.5)
    cs = math.sqrt(CS2)
    if force is None:
        return min(0.01 * cs * 2.0 * nu / radius**2, 0.01 * nu**2 / radius**3)
    ma_est = force * radius**2 / (2.0 * nu) / cs
    if ma_est > MA_LIMIT:
        raise ValueError(
            f"force={force!r} gives an expected Mach number {ma_est:.3g} > {MA_LIMIT} for the "
            f"largest pore (radius {radius:.1f} voxels); use force=None (automatic) or a force "
            f"<= {MA_LIMIT * cs * 2 * nu / radius**2:.3g}"
        )
    return force
