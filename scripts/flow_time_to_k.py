"""Time to a converged permeability: the flow stage of a config with the previous settings and with
the current ones, side by side in one run.

Usage: python scripts/flow_time_to_k.py [configs/mixtureD.yaml] [--out /tmp/flow_time_to_k]
       [--only previous|current]

Both variants share the run folder's packing and voxels (computed once) and differ only in the
flow section.  "previous" is the flow stage as shipped before the time-to-k work: the z mirror
stored as a doubled domain, tol 1e-6, a window of 100 steps, every rung started from rest.
"current" is the config as given (mirror solved between symmetry planes, its tol and window,
rungs started from the base rung's solution).  Both run the current kernels (linear Stokes
equilibrium; the previous kernels' quadratic terms changed k by O(Ma) ~ 1e-6).  Printed per
rung: steps, flow seconds, k and its convergence-error estimate; then k_inf +- uncertainty, the
flow-stage wall time and its ratio, with the machine's STREAM triad bandwidth and ``uptime``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from bench_lbm import stream_triad  # noqa: E402
from sedflow.pipeline.config import load_config  # noqa: E402
from sedflow.pipeline.run import run  # noqa: E402

PREVIOUS = ["flow.mirror=doubled", "flow.tol=1e-6", "flow.window=100", "flow.ladder_start=rest"]


def _uptime() -> str:
    return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()


def _variant(config: str, out: Path, overrides: list[str]) -> dict:
    for old in out.glob("flow-*.h5"):  # time the flow stage, not the cache
        old.unlink()
    cfg = load_config(config, [*overrides, "flow.progress=false", "output.report=false"])
    t = time.perf_counter()
    res = run(cfg, out_dir=out)
    wall = time.perf_counter() - t
    summary = json.loads((out / "summary.json").read_text())
    flow = summary["flow"]
    return {"flow_s": summary["timing"]["flow_s"], "wall_s": wall, "flow": flow,
            "hash": res.summary["hashes"]["flow"], "tol": cfg.flow.tol,
            "window": cfg.flow.window, "start": cfg.flow.ladder_start}


def _print(name: str, v: dict) -> None:
    f = v["flow"]
    print(f"\n{name}: flow stage {v['flow_s']:.1f} s (whole run {v['wall_s']:.1f} s), "
          f"mirror {f.get('mirror', 'doubled')}, tol {v['tol']:g}, window {v['window']}, "
          f"rungs start from {v['start']}")
    print("  rung  shape          steps   k [m^2]         conv. error  solver")
    for r in f.get("ladder", []):
        print(f"  {r['voxels_per_radius']:4g}  {'x'.join(map(str, r['shape'])):<13} "
              f"{r['steps']:>6}  {r['k_m2']:.6e}    {r['convergence_error']:.1e}   "
              f"{r['wall_time_s']:6.1f} s")
    ex = f.get("extrapolation")
    if ex:
        print(f"  k_inf = {ex['k_inf']:.6e} +- {ex['uncertainty']:.2e} "
              f"({100 * ex['relative_uncertainty']:.2f} %)")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("config", nargs="?", default="configs/mixtureD.yaml")
    p.add_argument("--out", type=Path, default=Path("/tmp/flow_time_to_k"))
    p.add_argument("--only", choices=["previous", "current"])
    args = p.parse_args(argv)
    print(_uptime())
    print(f"STREAM triad (2 arrays read, 1 written, all threads): "
          f"{stream_triad(2**28, 5):.1f} GB/s")
    # shared stages first, so that neither variant's flow time includes them
    run(load_config(args.config, ["output.report=false"]), out_dir=args.out, until="voxels")
    variants = {}
    if args.only != "current":
        variants["previous"] = _variant(args.config, args.out, PREVIOUS)
        _print("previous", variants["previous"])
        print(_uptime())
    if args.only != "previous":
        variants["current"] = _variant(args.config, args.out, [])
        _print("current", variants["current"])
        print(_uptime())
    if len(variants) == 2:
        a, b = variants["previous"], variants["current"]
        ka, kb = (v["flow"]["extrapolation"]["k_inf"] for v in (a, b))
        ua = a["flow"]["extrapolation"]["uncertainty"]
        print(f"\nflow stage: {a['flow_s']:.1f} s -> {b['flow_s']:.1f} s "
              f"({a['flow_s'] / b['flow_s']:.2f}x less wall time); k_inf differs by "
              f"{kb / ka - 1:+.2e} (previous uncertainty {ua / ka:.2e}); base rung k differs by "
              f"{b['flow']['k_m2'] / a['flow']['k_m2'] - 1:+.2e}")


if __name__ == "__main__":
    main()
