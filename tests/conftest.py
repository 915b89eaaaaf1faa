"""Shared fixtures: reference data from ../shared/reference and small packings."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

REFERENCE = Path(__file__).resolve().parents[1].parent / "shared" / "reference"


def _read_csv(name):
    path = REFERENCE / name
    if not path.exists():
        pytest.skip(f"reference data {path} not available")
    rows = [r for r in csv.reader(line for line in path.open() if not line.startswith("#"))]
    return rows[0], rows[1:]


@pytest.fixture(scope="session")
def table1():
    """Table I of Pilotti (1998): radii [m] and cumulative number fractions per mixture."""
    header, rows = _read_csv("table1_mixtures.csv")
    radii = np.array([float(r[0]) for r in rows])
    return {name: (radii, np.array([float(r[k + 1]) for r in rows]))
            for k, name in enumerate(header[1:])}


@pytest.fixture(scope="session")
def table1_measured():
    _, rows = _read_csv("table1_measured.csv")
    return {r[0]: (float(r[1]), float(r[2])) for r in rows}


@pytest.fixture(scope="session")
def table2():
    _, rows = _read_csv("table2_pilotti.csv")
    return {r[0]: dict(porosity=float(r[1]), S=float(r[2]), C=float(r[3]), M=int(r[4]))
            for r in rows}
