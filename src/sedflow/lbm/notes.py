"""Warnings about a flow run: its set-up (kept in ``FlowResult.notes``) and its outcome."""

from __future__ import annotations

import math
import warnings

__all__ = ["MA_LIMIT", "RE_LIMIT", "TAU_BGK_EXACT", "setup_notes", "warn_run"]

RE_LIMIT = 0.1
MA_LIMIT = 0.05
#: BGK's halfway walls sit where TRT's do only at Lambda = (tau - 1/2)^2 = 3/16
TAU_BGK_EXACT = 0.5 + math.sqrt(3.0) / 4.0


def setup_notes(shape, collision, tau, boundary) -> tuple[list[str], list[str]]:
    """Notes about the run's set-up that do not stop it (kept in ``FlowResult.notes``), and
    those of them that deserve a ``RuntimeWarning``.

    An axis fewer than 3 voxels thick is unresolved when it is closed by walls (a gap of one
    or two lattice nodes: warned); periodic or mirrored, it makes the medium invariant along
    that axis (a 2-D medium extruded, as in channel checks: noted only).
    """
    notes, warn = [], []
    if collision == "bgk" and abs(tau - TAU_BGK_EXACT) > 0.02:
        warn.append(f"BGK at tau={tau:g}: its permeability depends on tau (the bounce-back wall "
                    f"position is viscosity-dependent; exact only near tau = "
                    f"{TAU_BGK_EXACT:.3f}, e.g. far below TRT's at tau = 0.51); use "
                    "collision='trt'")
    for ax, n in enumerate(shape):
        if n >= 3:
            continue
        what = f"{'xyz'[ax]} ({n} voxel{'s' if n > 1 else ''})"
        if boundary[ax] == "walls":
            warn.append(f"the image is very thin along {what} between walls: the flow across "
                        "that gap is not resolved and k is a lattice artefact")
        else:
            notes.append(f"the image is {n} voxel{'s' if n > 1 else ''} thick along {what[0]} "
                         f"({boundary[ax]}): the medium is taken as invariant along that axis")
    return warn + notes, warn


def warn_run(converged, out, tol, re_max, ma_max) -> None:
    if not converged:
        warnings.warn(
            f"LBM run not converged after {max(out['steps'])} steps (estimated remaining error "
            f"{max(out['err']):.3g} >= tol {tol}); the permeability is reported as NaN (last "
            "estimate in tensor_last_lu)",
            RuntimeWarning,
            stacklevel=3,
        )
    if re_max > RE_LIMIT or ma_max > MA_LIMIT:
        warnings.warn(
            f"flow is outside the Stokes regime: Re = {re_max:.3g} (limit {RE_LIMIT}), "
            f"Ma = {ma_max:.3g} (limit {MA_LIMIT}); reduce force",
            RuntimeWarning,
            stacklevel=3,
        )
