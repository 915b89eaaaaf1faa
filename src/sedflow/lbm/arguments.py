"""Checks of :func:`sedflow.lbm.solver.permeability`'s arguments: each bad value is refused with
its name, the value and what was expected, before any large allocation."""

from __future__ import annotations

import math

import numpy as np

from . import sparse
from .links import GAP_SCHEMES, LINK_SCHEMES
from .sparse import _check_choice, normalise_boundary

__all__ = ["check_image", "check_positive", "check_run_arguments"]

_DIRECTIONS = ("x", "y", "z", "xyz")
_COLLISIONS = ("trt", "bgk")
_DTYPES = ("float32", "float64")


def check_positive(name, value, *, above=0.0, integer=False):
    """``value`` as a float (an int with ``integer``) if it is a finite number above ``above``,
    else a ValueError naming ``name``."""
    ok = (
        isinstance(value, (int, np.integer))
        if integer
        else isinstance(value, (int, float, np.integer, np.floating))
    )
    if isinstance(value, bool) or not ok or not math.isfinite(float(value)) or value <= above:
        kind = "an integer" if integer else "a finite number"
        raise ValueError(f"{name}={value!r} must be {kind} > {above}")
    return int(value) if integer else float(value)


def check_image(alpha) -> np.ndarray:
    """The void indicator as uint8 if it is a 3-D image of 0/1, else a ValueError."""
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


def check_run_arguments(a, direction, collision, dtype, window, max_steps, force, boundary,
                         mirror, initial_velocity, initial_k, walls, gap_scheme, link_scheme,
                         interior_margin) -> tuple:
    """The checks of the solver's arguments that are not a single positive number: returns
    ``(window, max_steps, force, boundary per axis, interior margins, flow axes)``."""
    _check_choice("direction", direction, _DIRECTIONS)
    _check_choice("collision", collision, _COLLISIONS)
    _check_choice("dtype", dtype, _DTYPES)
    window = check_positive("window", window, integer=True, above=1)
    if window % 2:
        raise ValueError(f"window={window} must be even (the AA pattern advances in step pairs)")
    max_steps = check_positive("max_steps", max_steps, integer=True)
    if max_steps < window:
        raise ValueError(f"max_steps={max_steps} must be >= window={window}")
    if force is not None:
        force = check_positive("force", force)
    bnd = normalise_boundary(boundary)
    _check_choice("mirror", mirror, sparse.MIRROR_MODES)
    _check_initial(initial_velocity, initial_k, a.shape, direction)
    _check_walls(walls, a.shape, bnd)
    _check_choice("gap_scheme", gap_scheme, GAP_SCHEMES)
    _check_choice("link_scheme", link_scheme, LINK_SCHEMES)
    if interior_margin is not None:
        pair = np.ndim(interior_margin) == 1 and len(interior_margin) == 2
        interior_margin = tuple(check_positive("interior_margin", m, integer=True, above=-1)
                                for m in (interior_margin if pair else [interior_margin] * 2))
    axes = [0, 1, 2] if direction == "xyz" else ["xyz".index(direction)]
    for ax in axes:
        if bnd[ax] == "walls":
            raise ValueError(
                f"boundary[{'xyz'[ax]!r}]='walls' closes the flow direction {'xyz'[ax]!r}; "
                "use 'mirror' or 'periodic' along the flow axis"
            )
    return window, max_steps, force, bnd, interior_margin, axes


def _check_walls(walls, shape, bnd) -> None:
    if walls is None:
        return
    for name in ("node", "direction", "q"):
        if not hasattr(walls, name):
            raise ValueError(f"walls={type(walls).__name__} has no array {name!r}; pass a "
                             "WallLinks (sedflow.grains.wall_distances) or None")
    if tuple(getattr(walls, "shape", shape)) != tuple(shape):
        raise ValueError(f"walls were computed for an image of shape {tuple(walls.shape)}, "
                         f"not {tuple(shape)}")
    wb = getattr(walls, "boundary", None)
    if wb is not None and tuple(wb) != tuple(bnd):
        raise ValueError(f"walls were computed for boundary={tuple(wb)!r} but the run uses "
                         f"boundary={tuple(bnd)!r}; recompute them for this face treatment")


def _check_initial(field, k, shape, direction) -> None:
    if field is None:
        if k is not None:
            raise ValueError("initial_k is given without initial_velocity")
        return
    if direction == "xyz":
        raise ValueError("initial_velocity starts one force direction; use direction='x', 'y' "
                         "or 'z'")
    f = np.asarray(field)
    if f.shape != (3, *shape):
        raise ValueError(f"initial_velocity has shape {f.shape}, expected {(3, *shape)} (3 "
                         "components on the sample grid)")
    check_positive("initial_k", k)
