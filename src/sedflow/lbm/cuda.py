"""GPU driver of the flow solver: device choice, device arrays and the CUDA step pair.

``permeability(..., device="cuda")`` runs the step loop of :mod:`.stepping` with
:class:`CudaStepper` instead of the CPU stepper: the populations stay on the GPU during
stepping; each convergence check copies five numbers back; the populations come back once at
the end (velocity field) or on an interrupt (checkpoint). The kernels are
:mod:`._cuda_kernels` (numba.cuda; ``pip install 'sedflow[cuda]'`` for a GPU, nothing extra for
Numba's CUDA simulator).
"""

from __future__ import annotations

import functools

import numpy as np

from ._kernels import B
from .lattice import W

__all__ = ["DEVICES", "cuda_status", "resolve_device", "gpu_count", "select_gpu",
           "device_bytes", "check_gpu_memory", "node_lists", "gap_tables", "grad_tables",
           "CudaStepper"]

DEVICES = ("auto", "cpu", "cuda")


@functools.lru_cache(maxsize=1)
def _probe() -> tuple[bool, str]:
    """Whether numba.cuda imports and finds a driver and a GPU (once per process; creates no
    CUDA context, so a study worker can still choose its GPU first)."""
    try:
        from numba import config, cuda
    except Exception as err:  # pragma: no cover - numba without its CUDA target
        return False, f"numba.cuda cannot be imported ({err}); pip install 'sedflow[cuda]'"
    if config.ENABLE_CUDASIM:
        return True, "Numba CUDA simulator (NUMBA_ENABLE_CUDASIM=1)"
    try:
        if not cuda.is_available():
            return False, "no usable CUDA GPU or driver (numba.cuda.is_available() is False)"
    except Exception as err:  # pragma: no cover - driver present but unusable
        return False, f"CUDA is not usable ({type(err).__name__}: {err})"
    return True, ""


def cuda_status() -> tuple[bool, str]:
    """``(usable, what)``: whether ``device="cuda"`` can run here, and on what (the current
    GPU of this process) or why not.

    The simulator (``NUMBA_ENABLE_CUDASIM=1``) counts as usable, for tests; ``device="auto"``
    never picks it (:func:`resolve_device`)."""
    ok, what = _probe()
    if not ok or what:
        return ok, what
    from numba import cuda

    try:
        dev = cuda.get_current_device()
    except Exception as err:  # pragma: no cover - driver present but unusable
        return False, f"CUDA is not usable ({type(err).__name__}: {err})"
    name = dev.name.decode() if isinstance(dev.name, bytes) else str(dev.name)
    cc = dev.compute_capability
    return True, f"GPU {dev.id}: {name} (compute capability {cc[0]}.{cc[1]})"


def resolve_device(device: str) -> tuple[str, str]:
    """``("cpu" | "cuda", what)`` for a requested ``device`` (one of :data:`DEVICES`).

    ``auto``: CUDA when a real GPU is usable (not the simulator), else the CPU. ``cuda`` where
    none is usable is an error naming the reason."""
    if device not in DEVICES:
        raise ValueError(f"device={device!r} is not one of {', '.join(map(repr, DEVICES))}")
    if device == "cpu":
        return "cpu", "CPU"
    from numba import config

    ok, what = cuda_status()
    if device == "auto":
        if ok and not config.ENABLE_CUDASIM:
            return "cuda", what
        return "cpu", "CPU"
    if not ok:
        raise ValueError(f"device='cuda': {what}; use device='cpu' or 'auto'")
    return "cuda", what


def gpu_count() -> int:
    """Real CUDA GPUs visible to this process (0 without one, and under the simulator)."""
    from numba import config

    ok, _ = _probe()
    if not ok or config.ENABLE_CUDASIM:
        return 0
    from numba import cuda

    return len(cuda.gpus)  # enumerates the devices without creating a context


def select_gpu(index: int) -> str:
    """Make GPU ``index`` the current device of this process (one worker per GPU in a
    study); returns its name."""
    from numba import cuda

    dev = cuda.select_device(int(index))
    name = dev.name.decode() if isinstance(dev.name, bytes) else str(dev.name)
    return f"GPU {int(index)}: {name}"


def node_lists(ptr: np.ndarray, offsets: np.ndarray, n: int, *values) -> tuple:
    """Regroup per-block link offsets (``q B + j`` of block ``b``, :mod:`._kernels`) by node.

    Returns ``(node_ptr, q (L,) uint8, *values reordered)``: the links of node ``i`` are
    ``node_ptr[i] .. node_ptr[i + 1]``, in their table order (a stable sort), so a thread that
    walks its node's list does what the CPU block loop does for that node. ``node_ptr`` is
    int32 (int64 from 2**31 links) of length ``n + 1``, or ``[0]`` when there is no link at
    all (the kernels then skip the list without reading it).
    """
    ptr = np.asarray(ptr, np.int64)
    off = np.asarray(offsets, np.int64)
    if off.size == 0:
        return (np.zeros(1, np.int32), np.zeros(0, np.uint8),
                *(np.asarray(v)[:0] for v in values))
    block = np.repeat(np.arange(len(ptr) - 1, dtype=np.int64), np.diff(ptr))
    node = block * B + off % B
    order = np.argsort(node, kind="stable")
    node_ptr = np.zeros(n + 1, np.int32 if off.size < 2**31 else np.int64)
    np.cumsum(np.bincount(node, minlength=n)[:n], out=node_ptr[1:])
    return (node_ptr, (off // B)[order].astype(np.uint8),
            *(np.asarray(v)[order] for v in values))


def gap_tables(gaps, n: int, dtype) -> tuple:
    """Device layout of the two-sided links (:class:`sedflow.lbm.gaps.GapLinks` or None):
    ``(gidx, gmat, glptr, glmid, gq, gc, glimp)``, ``gidx`` the gap-node index of every node
    (-1: none; ``[-1]`` when there is no gap link at all); the implicit links of gap node ``g``
    are ``glptr[g] .. glmid[g]``, those with mass return ``glptr[g] .. glimp[g]``."""
    if gaps is None or len(gaps.gj) == 0:
        z = np.zeros(0, dtype)
        return (np.full(1, -1, np.int32), z, np.zeros(1, np.int32), np.zeros(0, np.int32),
                np.zeros(0, np.uint8), z, np.zeros(0, np.int32))
    return (_node_index(gaps.gptr, gaps.gj, n), np.ascontiguousarray(gaps.gmat, dtype=dtype),
            gaps.glptr.astype(np.int32),
            gaps.glmid.astype(np.int32), (gaps.gwa // B).astype(np.uint8),
            np.ascontiguousarray(gaps.gcoef, dtype=dtype), gaps.mass_end.astype(np.int32))


def _node_index(ptr: np.ndarray, offsets: np.ndarray, n: int) -> np.ndarray:
    """Per node of the domain (length ``n + 1``) the position of its entry in a per-block
    table (block ``b``: entries ``ptr[b] .. ptr[b + 1]``, offsets in the block), -1 for
    none; ``[-1]`` for an empty table (the kernels then skip it without traffic)."""
    if len(offsets) == 0:
        return np.full(1, -1, np.int32)
    block = np.repeat(np.arange(len(ptr) - 1, dtype=np.int64), np.diff(ptr))
    idx = np.full(n + 1, -1, np.int32)
    idx[block * B + np.asarray(offsets, np.int64)] = np.arange(len(offsets), dtype=np.int32)
    return idx


def grad_tables(grad, n: int, dtype) -> tuple:
    """Device layout of the gradient rule's links (:class:`sedflow.lbm.gradient.GradLinks`
    or None) but their per-axis coefficients: ``(ridx, rlptr, rq, rw, rk, sidx, beta)``,
    ``ridx`` the gradient-node index of every node, ``sidx`` its index in the velocity
    store (-1: none; ``[-1]`` when there is none)."""
    if grad is None or grad.n_links == 0:
        return (np.full(1, -1, np.int32), np.zeros(1, np.int32), np.zeros(0, np.uint8),
                np.zeros(0, dtype), np.zeros(0, np.int32), np.full(1, -1, np.int32),
                np.ones(1, dtype))
    return (_node_index(grad.rptr, grad.rj, n), grad.rlptr.astype(np.int32),
            (grad.rwa // B).astype(np.uint8), np.ascontiguousarray(grad.rw, dtype=dtype),
            grad.rk.astype(np.int32), _node_index(grad.sptr, grad.sj, n),
            np.asarray(grad.beta, dtype=dtype))


def device_bytes(n: int, dtype: str, aa_itemsize: int, n_links: int, n_planes: int,
                 n_gap_nodes: int = 0, n_gap_links: int = 0, n_grad_nodes: int = 0,
                 n_grad_links: int = 0, n_second_nodes: int = 0) -> int:
    """GPU memory of a run [bytes]: populations, address table, per-node link lists, the gap
    and gradient rules' node indices and tables, the gradient rule's velocity store."""
    item = np.dtype(dtype).itemsize
    gaps = (4 * (n + 1) + n_gap_nodes * (6 * item + 12) + n_gap_links * (1 + item)
            if n_gap_links else 0)
    grad = (8 * (n + 1) + 4 * n_grad_nodes + n_grad_links * (1 + 4 * item + 4)
            + 6 * n_second_nodes * item if n_grad_links else 0)
    return int(19 * n * item + 18 * n * aa_itemsize + 3 * 4 * (n + 1)
               + n_links * (1 + item) + 2 * n_planes + (n // B + 1) * 5 * 8 + gaps + grad)


def check_gpu_memory(need: int) -> None:
    """Refuse a run whose device arrays exceed the GPU's free memory (numbers in the message)."""
    from numba import config, cuda

    if config.ENABLE_CUDASIM:
        return
    ctx = cuda.current_context()
    ctx.deallocations.clear()  # frees Numba still holds back count as used otherwise
    free, total = ctx.get_memory_info()
    if need > 0.95 * free:
        raise MemoryError(f"the flow needs ~{need / 2**30:.2f} GiB on the GPU, which has "
                          f"{free / 2**30:.2f} GiB free of {total / 2**30:.2f} GiB; use "
                          "device='cpu', float32 or a smaller image")


class _DeviceTables:
    """Device copies of what does not change between force directions (aa, wall lists)."""

    def __init__(self, prob):
        from numba import cuda

        n = prob.n
        w = prob.walls.kernel_tuple(None)
        wp, wq, wk = node_lists(w[0], w[1], n, w[3])
        self.aa = cuda.to_device(np.ascontiguousarray(prob.aa))
        self.walls = (cuda.to_device(wp), cuda.to_device(wq),
                      cuda.to_device(np.ascontiguousarray(wk, dtype=prob.dtype)),
                      *(cuda.to_device(a) for a in gap_tables(prob.walls.gaps, n, prob.dtype)),
                      *(cuda.to_device(a) for a in grad_tables(prob.walls.grad, n, prob.dtype)))
        grad = prob.walls.grad
        self.n_second = 0 if grad is None or grad.n_links == 0 else len(grad.sj)
        self.planes = {}
        self.coef = {}

    def planes_for(self, prob, ax: int) -> tuple:
        """(own ptr, own q, read ptr, read q) device arrays of the sign-reversing plane slots
        (those of one force axis at a time are kept: the memory estimate counts one)."""
        if ax not in self.planes:
            from numba import cuda

            self.planes.clear()
            t = prob.walls.kernel_tuple(ax)
            own = node_lists(t[4], t[5], prob.n)
            read = node_lists(t[6], t[7], prob.n)
            self.planes[ax] = tuple(cuda.to_device(a) for a in (*own, *read))
        return self.planes[ax]

    def grad_coefficients(self, prob, ax: int):
        """The gradient rule's ``rnv`` (3 L) for a force along ``ax`` (the signs of second
        nodes across symmetry planes depend on it: GradLinks.second_coefficients)."""
        if ax not in self.coef:
            from numba import cuda

            self.coef.clear()
            grad = prob.walls.grad
            rnv = (np.zeros(0, prob.dtype) if grad is None or grad.n_links == 0
                   else grad.second_coefficients(ax))
            self.coef[ax] = cuda.to_device(np.ascontiguousarray(rnv, dtype=prob.dtype))
        return self.coef[ax]


class CudaStepper:
    """The AA step pair and the window measurements of one force direction, on the GPU.

    Same interface as the CPU stepper of :mod:`.stepping` (``even``, ``odd``, ``stats``,
    ``correct_mass``, ``pending_odd``) plus :meth:`populations` (host copy)."""

    def __init__(self, prob, fvec, ff, ax: int, cst, km, shift: bool):
        from numba import cuda

        from ._cuda_kernels import build, n_blocks

        self.p = prob
        self.k = build(prob.dtype, prob.walls.n_grad > 0, np.dtype(prob.aa.dtype).itemsize)
        self.grid = n_blocks(prob.n)
        if getattr(prob, "_device_tables", None) is None:
            prob._device_tables = _DeviceTables(prob)
        tables = prob._device_tables
        self.aa = tables.aa
        # wall tables, the gradient rule's coefficients for this axis and its store size
        self.walls = (*tables.walls, tables.grad_coefficients(prob, ax), tables.n_second)
        self.own = tables.planes_for(prob, ax)[:2]
        self.read = tables.planes_for(prob, ax)[2:]
        self.cst = cuda.to_device(np.asarray(cst))
        self.km = cuda.to_device(np.asarray(km))
        self.hf = cuda.to_device(0.5 * np.asarray(fvec, dtype=np.float64))
        self.w = cuda.to_device(W.astype(prob.dtype))
        self.ff = cuda.to_device(np.ascontiguousarray(ff))
        self.part = cuda.device_array((self.grid, 5), np.float64)
        self.out = cuda.device_array(5, np.float64)
        self.shift = shift
        self.pending_odd = False

    def even(self):
        self.k["even"][self.grid, B](self.ff, self.p.n, self.cst, self.km, *self.walls,
                                     *self.own)
        self.pending_odd = True

    def odd(self):
        self.k["odd"][self.grid, B](self.ff, self.aa, self.p.n, self.cst, self.km, *self.walls,
                                    *self.read)
        self.pending_odd = False

    def stats(self, swapped: bool) -> np.ndarray:
        """(sum u (3), max |u|^2, total density deviation): reduced on the device."""
        from ._cuda_kernels import FINISH_THREADS

        signs = self.read if swapped else self.own
        self.k["stats"][self.grid, B](self.ff, self.aa, self.p.n, self.hf, bool(swapped),
                                      *self.walls, *signs, self.part)
        self.k["finish"][1, FINISH_THREADS](self.part, self.grid, self.out)
        return self.out.copy_to_host()

    def correct_mass(self, mass: float) -> None:
        if self.shift:
            self.k["shift"][self.grid, B](self.ff, self.p.n, self.w, float(mass / self.p.n),
                                          *self.walls[:3])

    def populations(self) -> np.ndarray:
        """The populations on the host (natural layout after an odd step)."""
        return self.ff.copy_to_host()
