"""The results table (one row per realisation) and the per-point aggregate, written as
CSV and Parquet."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

from .spec import AGGREGATED, METRICS, TAIL, Realisation, Study


def _identity(study: Study, real: Realisation) -> dict:
    row = {"study": study.name, "point": real.point_id, "name": real.config.get("name")}
    row.update(real.params)
    row["seed"] = real.seed
    return row


def columns(study: Study) -> list[str]:
    """Column order of the realisation table."""
    return ["study", "point", *study.keys, "seed", *METRICS, *TAIL]


def results_table(study: Study, rows: list[dict]):
    """The tidy table: one row per realisation, columns from :func:`columns`."""
    import pandas as pd

    cols = columns(study)
    table = pd.DataFrame([{c: r.get(c) for c in cols} for r in rows], columns=cols)
    for c in METRICS:
        if c not in ("converged", "percolates"):
            table[c] = pd.to_numeric(table[c], errors="coerce")
    for c in study.keys:  # parquet needs one type per column
        table[c] = _uniform(table[c])
    return table


def _uniform(col):
    vals = list(col)
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
        return col
    if all(isinstance(v, (str, bool)) for v in vals) and len({type(v) for v in vals}) == 1:
        return col
    return col.map(lambda v: v if isinstance(v, str) else json.dumps(v))


def aggregate_table(study: Study, table):
    """Mean, std and count of :data:`AGGREGATED` per point (successful realisations)."""
    import pandas as pd

    ok = table[table["status"] == "ok"]
    out = []
    for pid, group in table.groupby("point", sort=False):
        g_ok = ok[ok["point"] == pid]
        rec = {"point": pid}
        rec.update({k: group[k].iloc[0] for k in study.keys})
        rec.update(realisations=len(group), n_ok=len(g_ok), n_failed=len(group) - len(g_ok))
        for m in AGGREGATED:
            vals = pd.to_numeric(g_ok[m], errors="coerce").dropna()
            rec[f"{m}_mean"] = float(vals.mean()) if len(vals) else math.nan
            rec[f"{m}_std"] = float(vals.std(ddof=1)) if len(vals) > 1 else math.nan
            rec[f"{m}_count"] = int(len(vals))
        out.append(rec)
    return pd.DataFrame(out)


def write_tables(table, agg, study_dir: Path) -> dict:
    """``results.{csv,parquet}`` and ``aggregate.{csv,parquet}``, each written atomically."""
    files = {}
    for stem, df in (("results", table), ("aggregate", agg)):
        for ext in ("csv", "parquet"):
            path = study_dir / f"{stem}.{ext}"
            tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
            if ext == "csv":
                df.to_csv(tmp, index=False)
            else:
                df.to_parquet(tmp, index=False)
            os.replace(tmp, path)
            files[f"{stem}_{ext}"] = path
    return files


def kozeny_carman(phi, d32):
    """Kozeny-Carman permeability [m^2]: d32^2 phi^3 / (180 (1 - phi)^2)."""
    return d32**2 * phi**3 / (180.0 * (1.0 - phi) ** 2)
