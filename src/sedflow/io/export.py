"""Exports of voxel images and sphere lists for external codes (``pipeline export``).

Not yet implemented: each format lands with a read-back test.
"""

from __future__ import annotations


def add_export_parser(sub) -> None:
    """Register ``pipeline export`` on the CLI's subparsers."""
    e = sub.add_parser("export", help="export a run's voxels or spheres for external codes")
    e.add_argument("source", help="run folder or HDF5 product")
    e.add_argument("--format", required=True)
    e.set_defaults(func=_not_yet)


def _not_yet(args) -> int:
    raise ValueError(f"export --format {args.format}: exports are not implemented yet")
