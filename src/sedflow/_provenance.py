"""Provenance attached to every data product: code version, package versions, time, host."""

from __future__ import annotations

import datetime as _dt
import platform
from importlib import metadata


def package_version(name: str) -> str:
    """Installed version of distribution ``name``, or ``"not installed"``."""
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return "not installed"


def provenance() -> dict[str, str]:
    """Return a flat, HDF5-attribute friendly provenance record."""
    return {
        "sedflow_version": package_version("sedflow"),
        "numpy_version": package_version("numpy"),
        "numba_version": package_version("numba"),
        "h5py_version": package_version("h5py"),
        "python_version": platform.python_version(),
        "created_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "host": platform.node(),
    }
