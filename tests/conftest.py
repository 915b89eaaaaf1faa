"""Shared fixtures: the packaged reference tables (``sedflow.data``) and small packings.

Also: a skipped test fails the run unless it is marked ``gpu`` (CI has no GPU; every other test
must run on a plain clone with the ``test`` extra installed)."""

from __future__ import annotations

import numpy as np
import pytest

from sedflow.data import read_table


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """Turn a skip into a failure unless the test is marked ``gpu``."""
    outcome = yield
    rep = outcome.get_result()
    if rep.skipped and not getattr(rep, "wasxfail", None) \
            and item.get_closest_marker("gpu") is None:
        reason = rep.longrepr[2] if isinstance(rep.longrepr, tuple) else str(rep.longrepr)
        rep.outcome = "failed"
        rep.longrepr = (f"unexpected skip ({reason}): only tests marked 'gpu' may skip; install "
                        "the test extra (pip install -e '.[test]')")


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    """A whole module skipped at import (``importorskip``) fails too, unless it is a GPU one."""
    outcome = yield
    rep = outcome.get_result()
    if rep.skipped and "gpu" not in rep.nodeid.lower():
        rep.outcome = "failed"


@pytest.fixture(scope="session")
def table1():
    """Table I of Pilotti (1998): radii [m] and cumulative number fractions per mixture."""
    header, rows = read_table("table1_mixtures.csv")
    radii = np.array([float(r[0]) for r in rows])
    return {name: (radii, np.array([float(r[k + 1]) for r in rows]))
            for k, name in enumerate(header[1:])}


@pytest.fixture(scope="session")
def table1_measured():
    _, rows = read_table("table1_measured.csv")
    return {r[0]: (float(r[1]), float(r[2])) for r in rows}


@pytest.fixture(scope="session")
def table2():
    _, rows = read_table("table2_pilotti.csv")
    return {r[0]: dict(porosity=float(r[1]), S=float(r[2]), C=float(r[3]), M=int(r[4]))
            for r in rows}
