"""Short text and HTML summaries of the data products for terminals and notebooks (no I/O)."""

from __future__ import annotations

import html


def html_table(title: str, rows: list[tuple[str, str]]) -> str:
    """A two-column HTML table (``_repr_html_`` of the products)."""
    body = "".join(f"<tr><th style='text-align:left'>{html.escape(k)}</th>"
                   f"<td style='text-align:left'>{html.escape(v)}</td></tr>" for k, v in rows)
    return f"<table><caption><b>{html.escape(title)}</b></caption>{body}</table>"


def text_line(title: str, rows: list[tuple[str, str]]) -> str:
    """``Title(key value, key value, ...)``: a one-line ``__repr__``."""
    return f"{title}(" + ", ".join(f"{k} {v}" for k, v in rows) + ")"
