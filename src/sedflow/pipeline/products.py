"""Cached stage products in a run folder: reuse what can be read, recompute what cannot."""

from __future__ import annotations

import warnings
from pathlib import Path

__all__ = ["CorruptProductWarning", "cached_product"]


class CorruptProductWarning(UserWarning):
    """A cached product could not be read (truncated, a failed checksum): it is recomputed."""


def cached_product(path: Path, load, force: bool):
    """The product cached at ``path``, or None: absent, ``force``, or unreadable (then a
    warning names the file and the product is removed and recomputed)."""
    if force or not path.exists():
        return None
    try:
        return load(path)
    except (OSError, KeyError, ValueError) as err:
        warnings.warn(f"{path}: the cached product cannot be read ({err}); recomputing it",
                      CorruptProductWarning, stacklevel=3)
        path.unlink(missing_ok=True)
        return None
