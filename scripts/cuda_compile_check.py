"""What the real CUDA compiler makes of the flow kernels, without a GPU: per kernel and
precision, registers, stack, spills, shared memory (ptxas -v) and the SASS instruction mix
(cuobjdump -sass): global loads and stores, local-memory traffic, integer against
floating-point instructions.  ``--before REV`` prints the same for a git revision side by side.

Set-up once (pip wheels; nothing needs a GPU or a driver)::

    bash scripts/cuda_tools.sh   # numba-cuda + NVVM/ptxas 12.9 into /tmp/cudaenv (kept apart,
                                 # so the tests' simulator stays Numba's), cuobjdump into
                                 # /tmp/cudatools

(or ``pip install -e ".[cuda]"`` into the environment and ``--site`` a missing folder).

Usage::

    python scripts/cuda_compile_check.py [--before HEAD~1] [--arch 90]

How: the kernels take different arguments from one version to the next, so their signatures
are recorded first by launching one step pair and one convergence check of a small problem
under Numba's CUDA simulator (a subprocess), then each kernel is compiled for the recorded
signature with numba-cuda (``cuda.compile_ptx``), assembled with ptxas and disassembled.  The
problem: a periodic-mirror bed of random spheres with exact wall fractions (the simulator
cases of ``tests/lbm/cuda_sim_cases.py``), one configuration per wall rule.  The figures are
static counts of the compiled code (the instructions of one thread's path through every
branch, not a profile); what a GPU makes of them needs ``scripts/gpu_check.sh``.

NVVM 12.9 (numba-cuda 0.30) labels its PTX ``.version 9.0`` while ptxas 12.9 reads up to 8.8;
the kernels use nothing newer, so the label is rewritten before assembling.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: (label, gap scheme, link scheme): the configurations compiled (the gap rule is a runtime
#: branch of the same kernels as halfway gaps and CLI; the gradient rule has kernels of its own)
CONFIGS = (("cli + gaps", "parabolic", "cli"), ("gradient", "parabolic", "gradient"))
KERNELS = ("even", "odd", "stats", "finish", "shift")

# ----------------------------------------------------------------------------- phase 1: record


def _record(dtype: str, gap: str, link: str) -> dict:
    """Under the simulator: the ``build`` arguments and every kernel's argument types."""
    import numpy as np

    sys.path.insert(0, str(Path.cwd() / "tests" / "lbm"))
    from cuda_sim_cases import _image, _problem

    from sedflow.lbm import _cuda_kernels as CK
    from sedflow.lbm.stepping import make_stepper

    calls = {}
    real_build = CK.build

    def spy_build(*args):
        calls["build"] = list(args)
        kernels = real_build(*args)
        return {name: _Spy(name, kern, calls) for name, kern in kernels.items()}

    CK.build = spy_build
    alpha, walls = _image(True)
    try:
        prob = _problem(alpha, ("periodic", "periodic", "mirror"), "half", walls, dtype, "cuda",
                        gap, link)[0]
    except TypeError:  # a version without link_scheme
        if link != "cli":
            return {"skip": "this version has no link_scheme"}
        prob = _problem(alpha, ("periodic", "periodic", "mirror"), "half", walls, dtype, "cuda",
                        gap)[0]
    n_store = getattr(prob.walls, "store_size", 0)
    # force along x: across the mirror axis, so no sign reversal and the mass shift runs
    stp = make_stepper(prob, (1e-6, 0.0, 0.0), np.zeros(19 * prob.n + n_store, dtype), 0)
    stp.even()
    stp.odd()
    stp.stats(swapped=True)
    stp.correct_mass(1e-9)
    return calls


class _Spy:
    def __init__(self, name, kern, calls):
        self.name, self.kern, self.calls = name, kern, calls

    def __getitem__(self, config):
        launch = self.kern[config]

        def call(*args):
            self.calls[self.name] = [_spec(a) for a in args]
            return launch(*args)
        return call


def _spec(a):
    import numpy as np

    if hasattr(a, "copy_to_host"):
        a = a.copy_to_host()
    if isinstance(a, np.ndarray):
        return ["array", a.dtype.name, a.ndim]
    if isinstance(a, (bool, np.bool_)):
        return ["scalar", "boolean"]
    if isinstance(a, (int, np.integer)):
        return ["scalar", "int64"]
    return ["scalar", "float64"]


# ----------------------------------------------------------------------------- phase 2: compile


def _numba_type(spec):
    from numba import types

    if spec[0] == "array":
        return types.Array(getattr(types, spec[1]), spec[2], "C")
    return getattr(types, spec[1])


_INT = re.compile(r"^(I|U?IMAD|IADD|LOP|SHF|LEA|ISETP|IMNMX|SEL|IABS|POPC|FLO|BREV|PRMT|SGXT|"
                  r"BMSK|IDP|VIADD|VIMNMX|MOV|UIADD|UIMAD|ULOP|USHF|ULEA|UISETP|USEL|UMOV|"
                  r"UPRMT|ULDC)")
_FP = re.compile(r"^(FADD|FMUL|FFMA|FSETP|FMNMX|FSEL|FCHK|FRND|MUFU|DADD|DMUL|DFMA|DSETP|"
                 r"DMNMX|F2F|HADD|HMUL|HFMA)")


def _sass_counts(sass: str) -> dict:
    ops = []
    for line in sass.splitlines():
        m = re.match(r"\s+/\*[0-9a-f]{4,}\*/\s+(?:@!?U?P\w+\s+)?([A-Z0-9_.]+)", line)
        if m:
            ops.append(m.group(1))
    base = [o.split(".")[0] for o in ops]
    return {"instructions": len(ops),
            "LDG": sum(b == "LDG" for b in base), "STG": sum(b == "STG" for b in base),
            "LDS/STS": sum(b in ("LDS", "STS") for b in base),
            "LDL/STL": sum(b in ("LDL", "STL") for b in base),
            "int": sum(bool(_INT.match(b)) for b in base),
            "fp": sum(bool(_FP.match(b)) for b in base),
            "f64": sum(b.startswith("D") and bool(_FP.match(b)) for b in base)}


def _compile(calls: dict, dtype: str, arch: int, ptxas: str, cuobjdump: str) -> dict:
    from numba import cuda

    from sedflow.lbm import _cuda_kernels as CK

    kernels = CK.build(*calls["build"])
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in KERNELS:
            if name not in calls:
                continue
            sig = tuple(_numba_type(s) for s in calls[name])
            ptx, _ = cuda.compile_ptx(kernels[name].py_func, sig, cc=(arch // 10, arch % 10))
            ptx = re.sub(r"^\.version 9\.\d", ".version 8.8", ptx, flags=re.M)
            src, cubin = Path(tmp, f"{name}.ptx"), Path(tmp, f"{name}.cubin")
            src.write_text(ptx)
            cap = getattr(kernels[name], "targetoptions", {}).get("max_registers")
            opts = [f"-maxrregcount={cap}"] if cap else []
            info = subprocess.run([ptxas, f"-arch=sm_{arch}", "-v", *opts, str(src), "-o",
                                   str(cubin)], capture_output=True, text=True,
                                  check=True).stderr
            r = {}
            for key, pat in (("registers", r"Used (\d+) registers"),
                             ("stack B", r"(\d+) bytes stack frame"),
                             ("spill B", r"(\d+) bytes spill stores"),
                             ("smem B", r"(\d+) bytes smem")):
                m = re.search(pat, info)
                r[key] = int(m.group(1)) if m else 0
            sass = subprocess.run([cuobjdump, "-sass", str(cubin)], capture_output=True,
                                  text=True, check=True).stdout
            r.update(_sass_counts(sass))
            out[name] = r
    return out


def _phase(args) -> dict:
    """One version (the current ``sys.path``): record under the simulator, compile for real."""
    res = {}
    for dtype in ("float32", "float64"):
        for label, gap, link in CONFIGS:
            env = dict(os.environ, NUMBA_ENABLE_CUDASIM="1", PYTHONWARNINGS="ignore")
            rec = subprocess.run([sys.executable, __file__, "--record", dtype, gap, link],
                                 capture_output=True, text=True, env=env, cwd=Path.cwd())
            if rec.returncode != 0:
                raise SystemExit(rec.stderr[-3000:])
            calls = json.loads(rec.stdout.strip().splitlines()[-1])
            if "skip" in calls:
                continue
            res[f"{dtype} {label}"] = _compile(calls, dtype, args.arch, args.ptxas,
                                               args.cuobjdump)
    return res


def _load_tools(site_dir: str) -> None:
    """numba-cuda and the CUDA libraries of a ``pip install --target`` folder: the folder's
    ``.pth`` redirects (numba.cuda -> numba_cuda) and NVRTC/NVVM loaded by path."""
    import ctypes
    import site

    if not Path(site_dir).is_dir():
        return  # numba-cuda and the wheels in this environment (pip install -e ".[cuda]")
    site.addsitedir(site_dir)
    for pat in ("nvidia/cuda_nvrtc/lib/libnvrtc.so.*", "nvidia/cuda_nvcc/nvvm/lib64/libnvvm.so"):
        for lib in sorted(Path(site_dir).glob(pat)):
            if "alt" not in lib.name and "builtins" not in lib.name:
                ctypes.CDLL(str(lib), mode=ctypes.RTLD_GLOBAL)


def _table(results: dict, before: dict | None) -> None:
    cols = ("registers", "stack B", "spill B", "smem B", "instructions", "LDG", "STG",
            "LDL/STL", "int", "fp", "f64")
    print("| config | kernel | " + " | ".join(cols) + " |")
    print("|---|---|" + "---|" * len(cols))
    for conf, kernels in results.items():
        for name, r in kernels.items():
            old = (before or {}).get(conf, {}).get(name)
            cells = [f"{old[c]} → {r[c]}" if old is not None and old[c] != r[c] else str(r[c])
                     for c in cols]
            print(f"| {conf} | {name} | " + " | ".join(cells) + " |")


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--record", nargs=3, metavar=("DTYPE", "GAP", "LINK"), help=argparse.SUPPRESS)
    p.add_argument("--phase", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--before", help="git revision compiled beside the working tree")
    p.add_argument("--arch", type=int, default=90, help="SM architecture (90: H100)")
    p.add_argument("--site", default="/tmp/cudaenv", help="pip --target folder with numba-cuda")
    p.add_argument("--ptxas", default=None)
    dumps = sorted(Path("/tmp/cudatools").glob("nvidia/cu*/bin/cuobjdump"))
    p.add_argument("--cuobjdump", default=str(dumps[-1]) if dumps else "cuobjdump")
    args = p.parse_args(argv)
    if args.record:
        print(json.dumps(_record(*args.record)))
        return
    if args.ptxas is None:
        found = [Path(d, "nvidia/cuda_nvcc/bin/ptxas") for d in (args.site, *sys.path)]
        args.ptxas = str(next((f for f in found if f.is_file()), "ptxas"))
    if args.phase:
        _load_tools(args.site)
        print(json.dumps(_phase(args)))
        return
    versions = {"now": ROOT}
    tmp = None
    if args.before:
        tmp = tempfile.mkdtemp(prefix="sedflow_before_")
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "-q", "--detach", tmp,
                        args.before], check=True)
        versions = {"before": Path(tmp), **versions}
    results = {}
    try:
        for key, tree in versions.items():
            env = dict(os.environ, PYTHONPATH=str(tree / "src"),
                       NUMBA_CACHE_DIR=str(Path(tempfile.gettempdir(), f"ccc_cache_{key}")))
            run = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--phase",
                                  "--arch", str(args.arch), "--site", args.site, "--ptxas",
                                  args.ptxas, "--cuobjdump", args.cuobjdump],
                                 capture_output=True, text=True, env=env, cwd=tree)
            if run.returncode != 0:
                raise SystemExit(f"{key}: {run.stderr[-3000:]}")
            results[key] = json.loads(run.stdout.strip().splitlines()[-1])
    finally:
        if tmp is not None:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", tmp],
                           check=False)
    print(f"sm_{args.arch}; static counts of the compiled kernels"
          + (f" ({args.before} → working tree)" if args.before else ""))
    _table(results["now"], results.get("before"))


if __name__ == "__main__":
    main()
