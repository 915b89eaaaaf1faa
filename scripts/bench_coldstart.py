"""Cold start: what a first run compiles, and how long a run takes with an empty and a warm cache.

Usage: python scripts/bench_coldstart.py [configs/quick.yaml] [--src SRC ...] [--report false]

Runs the config end to end in fresh interpreters, first with an empty kernel cache (a new
``NUMBA_CACHE_DIR`` directory: what every new user, CI run and Dask worker on a fresh node pays)
and then again with the cache that run left (warm); ``--src`` runs each given source tree (e.g. a
git worktree of an older commit, ``/tmp/old/src``) the same way, side by side.  Each child
prints, per stage, its wall time, and per Numba dispatcher the seconds spent compiling
(``numba:compile`` events of Numba's event API, inclusive of nested compilations, so inner
kernels also appear under their callers), the signatures compiled and the cache hits.  Also
``import sedflow`` alone (fresh interpreter, warm OS file cache), beside ``import numpy``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import textwrap
import time

_CHILD = textwrap.dedent("""
    import json, sys, time
    t0 = time.perf_counter()
    from numba.core import event
    compiles = {}

    starts = {}

    class Timer(event.Listener):
        def on_start(self, ev):
            starts[id(ev.data["dispatcher"]), str(ev.data["args"])] = time.perf_counter()

        def on_end(self, ev):
            d = ev.data["dispatcher"]
            key = (id(d), str(ev.data["args"]))
            name = f"{d.py_func.__module__}.{d.py_func.__qualname__}"
            c = compiles.setdefault(name, {"seconds": 0.0, "signatures": []})
            c["seconds"] += time.perf_counter() - starts.pop(key)
            c["signatures"].append(str(ev.data["args"]))

    event.register("numba:compile", Timer())
    import sedflow
    from sedflow.pipeline.config import load_config
    from sedflow.pipeline.run import run
    cfg = load_config(sys.argv[1], ["output.report=" + sys.argv[3]])
    t1 = time.perf_counter()
    res = run(cfg, out_dir=sys.argv[2], force=True)
    t2 = time.perf_counter()
    import gc
    from numba.core.registry import CPUDispatcher
    hits = {}
    for obj in gc.get_objects():
        if isinstance(obj, CPUDispatcher) and obj.py_func.__module__.startswith("sedflow"):
            st = obj.stats
            n_hit, n_miss = sum(st.cache_hits.values()), sum(st.cache_misses.values())
            if n_hit or n_miss:
                hits[f"{obj.py_func.__module__}.{obj.py_func.__qualname__}"] = [n_hit, n_miss]
    print(json.dumps({"import_s": t1 - t0, "run_s": t2 - t1, "timing": res.summary["timing"],
                      "compiles": compiles, "cache": hits}))
""")


def _env(cache_base, src):
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_base)
    env.pop("SEDFLOW_NUMBA_CACHE_BASE", None)
    if src:
        env["PYTHONPATH"] = os.pathsep.join([src, env.get("PYTHONPATH", "")])
    return env


def _child(config, out, cache_base, report, src):
    env = _env(cache_base, src)
    t = time.perf_counter()
    p = subprocess.run([sys.executable, "-c", _CHILD, config, out, report], env=env,
                       capture_output=True, text=True)
    wall = time.perf_counter() - t
    if p.returncode:
        raise SystemExit(p.stderr)
    data = json.loads(p.stdout.strip().splitlines()[-1])
    data["process_s"] = wall
    return data


def _import_time(module: str, cache_base: str, src) -> float:
    env = _env(cache_base, src)
    code = f"import time; t = time.perf_counter(); import {module}; print(time.perf_counter() - t)"
    best = min(float(subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                                    text=True, check=True).stdout) for _ in range(3))
    return best


def _show(name, d):
    t = d["timing"]
    stages = ", ".join(f"{k.removesuffix('_s')} {v:.2f}" for k, v in t.items())
    print(f"\n{name}: whole process {d['process_s']:.1f} s (imports {d['import_s']:.2f} s, run "
          f"{d['run_s']:.1f} s); stages [s]: {stages}")
    comp = sorted(d["compiles"].items(), key=lambda kv: -kv[1]["seconds"])
    if comp:
        print("  compiled (inclusive seconds, signatures):")
        for k, v in comp:
            print(f"    {v['seconds']:6.2f}  {k}  x{len(v['signatures'])}")
    hits = sum(v[0] for v in d["cache"].values())
    misses = sum(v[1] for v in d["cache"].values())
    print(f"  cache: {hits} hits, {misses} misses over {len(d['cache'])} dispatchers")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("config", nargs="?", default="configs/quick.yaml")
    p.add_argument("--report", default="true", choices=["true", "false"])
    p.add_argument("--src", nargs="+", default=[None],
                   help="source trees to put first on PYTHONPATH (default: the installed one)")
    args = p.parse_args(argv)
    print(subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip())
    for src in args.src:
        print(f"\n=== sedflow from {src or 'the installed package'}")
        with tempfile.TemporaryDirectory() as tmp:
            base, out = os.path.join(tmp, "cache"), os.path.join(tmp, "run")
            print(f"import numpy {_import_time('numpy', base, src):.3f} s, import sedflow "
                  f"{_import_time('sedflow', base, src):.3f} s (best of 3, fresh interpreters)")
            cold = _child(args.config, out, base, args.report, src)
            _show("cold (empty kernel cache)", cold)
            warm = _child(args.config, out, base, args.report, src)
            _show("warm (cache of the cold run)", warm)
        print(subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip())


if __name__ == "__main__":
    main()
