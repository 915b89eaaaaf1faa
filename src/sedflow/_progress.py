"""One rule for progress bars (no physics, no I/O).

``progress=None`` (the default everywhere) shows a bar only when stderr is a terminal or a
notebook widget can draw it (``tqdm.auto``), so logs of CI jobs, schedulers and Dask workers do
not fill with carriage returns; ``True``/``False`` force it. ``SEDFLOW_PROGRESS=0`` (what
``pipeline --quiet`` sets) switches every bar off and ``SEDFLOW_PROGRESS=1`` on, whatever the
argument.
"""

from __future__ import annotations

import os
import sys

ENV = "SEDFLOW_PROGRESS"


def show_progress(progress: bool | None) -> bool:
    """Whether to draw a progress bar for a call made with ``progress``."""
    forced = os.environ.get(ENV, "").strip()
    if forced in ("0", "1"):
        return forced == "1"
    if progress is not None:
        return bool(progress)
    try:
        return sys.stderr.isatty() or "ipykernel" in sys.modules
    except (AttributeError, ValueError):
        return False


def bar(**kwargs):
    """A ``tqdm.auto`` bar on stderr (call only when :func:`show_progress` said yes)."""
    from tqdm.auto import tqdm

    return tqdm(dynamic_ncols=True, **kwargs)
