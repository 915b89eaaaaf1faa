"""Packaged reference data: Pilotti (1998) Tables I and II, Dexter and Tanner's measurements.

* ``table1_mixtures.csv`` — Table I: cumulative number fraction F(r) of the six mixtures at
  the discrete radii [m] (what ``grading: {kind: table1}`` builds);
* ``table1_measured.csv`` — Table I: porosity and specific surface [1/m] measured by Dexter
  and Tanner (1972) on loose packings of those mixtures;
* ``table2_pilotti.csv`` — Table II: Pilotti's computed porosity, specific surface [1/m], mean
  coordination and maximum contacts (mean of four realisations).

Copied verbatim from the paper's tables; the tests and ``scripts/reproduce_pilotti1998.py``
compare against them.
"""

from __future__ import annotations

import csv
from importlib import resources

TABLES = ("table1_mixtures.csv", "table1_measured.csv", "table2_pilotti.csv")


def read_table(name: str) -> tuple[list[str], list[list[str]]]:
    """Header and rows (strings) of the packaged CSV ``name`` (``#`` lines are comments)."""
    if name not in TABLES:
        raise ValueError(f"unknown reference table {name!r}; expected one of {TABLES}")
    text = resources.files(__name__).joinpath(name).read_text()
    rows = list(csv.reader(ln for ln in text.splitlines() if ln and not ln.startswith("#")))
    return rows[0], rows[1:]
