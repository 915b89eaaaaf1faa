"""Permeability-versus-grading studies on dask.distributed (``pipeline sweep``).

Not yet implemented.
"""

from __future__ import annotations


def add_sweep_parser(sub) -> None:
    """Register ``pipeline sweep`` on the CLI's subparsers."""
    s = sub.add_parser("sweep", help="run a study (many realisations) on dask.distributed")
    s.add_argument("study")
    s.set_defaults(func=_not_yet)


def _not_yet(args) -> int:
    raise ValueError("sweep: studies are not implemented yet")
