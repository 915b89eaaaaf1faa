"""Key paths of a study (``section.key`` into the run configuration): checked against the
configuration's models, read and written in nested mappings (no I/O)."""

from __future__ import annotations

import copy
import difflib
import types
import typing
from typing import Any

from pydantic import BaseModel

from ..config import RunConfig

NOT_VARIED = ("name", "seed", "output")


def _did_you_mean(word: str, choices) -> str:
    hint = difflib.get_close_matches(word, list(choices), n=1)
    return f" (did you mean '{hint[0]}'?)" if hint else ""


def _strip(ann):
    """Remove Annotated and Optional wrappers from a type annotation."""
    while True:
        origin = typing.get_origin(ann)
        if origin is typing.Annotated:
            ann = typing.get_args(ann)[0]
        elif origin in (typing.Union, types.UnionType):
            args = [a for a in typing.get_args(ann) if a is not type(None)]
            if len(args) != 1:
                return ann
            ann = args[0]
        else:
            return ann


def check_key_path(path: str) -> str | None:
    """Why ``path`` does not name a key of the run configuration schema (None if it does).

    Parts are separated by dots; list entries are addressed by index
    (``mapping.0.inflate.factor``).
    """
    parts = path.split(".")
    if parts[0] in NOT_VARIED:
        what = {"seed": "give the realisations with the study's 'seeds'",
                "name": "realisations are named by the study",
                "output": "the study folder is the study's 'output'"}[parts[0]]
        return f"'{parts[0]}' cannot be varied: {what}"
    ann: Any = RunConfig
    walked: list[str] = []
    for part in parts:
        ann = _strip(ann)
        origin = typing.get_origin(ann)
        here = ".".join(walked) or "the run configuration"
        if origin in (list, tuple):
            if not part.isdigit():
                return (f"'{here}' is a list: address an entry by index, e.g. "
                        f"'{here}.0{'.' + part if part else ''}'")
            args = [a for a in typing.get_args(ann) if a is not Ellipsis]
            ann = args[0] if origin is list or len(args) == 1 else (
                args[int(part)] if int(part) < len(args) else None)
            if ann is None:
                return f"'{here}' has {len(args)} entries; index {part} is out of range"
        elif isinstance(ann, type) and issubclass(ann, BaseModel):
            fields = ann.model_fields
            if part not in fields:
                return (f"'{path}' is not a key of the run configuration: '{part}' is not a key "
                        f"of {here}{_did_you_mean(part, fields)}; keys of {here}: "
                        f"{', '.join(fields)}")
            ann = fields[part].annotation
        else:
            return f"'{here}' is a single value; it has no key '{part}'"
        walked.append(part)
    return None


def _get_path(data, dotted: str):
    cur = data
    for k in dotted.split("."):
        if isinstance(cur, list):
            idx = int(k)
            cur = cur[idx] if idx < len(cur) else None
        elif isinstance(cur, dict):
            cur = cur.get(k)
        else:
            return None
    return cur


def _set_path(data: dict, dotted: str, value) -> None:
    """Set ``a.b.0.c = value`` in nested dicts and lists (a missing section is created)."""
    keys = dotted.split(".")
    cur: Any = data
    for i, (k, nxt) in enumerate(zip(keys[:-1], keys[1:], strict=True)):
        child_default = [] if nxt.isdigit() else {}
        if isinstance(cur, list):
            idx = int(k)
            if idx == len(cur):
                cur.append(child_default)
            elif idx > len(cur):
                raise ValueError(f"{'.'.join(keys[:i])}: the base configuration's list has "
                                 f"{len(cur)} entries; cannot set entry {idx}")
            if cur[idx] is None:
                cur[idx] = child_default
            cur = cur[idx]
        else:
            if cur.get(k) is None:
                cur[k] = child_default
            cur = cur[k]
    last = keys[-1]
    if isinstance(cur, list):
        idx = int(last)
        if idx < len(cur):
            cur[idx] = copy.deepcopy(value)
        elif idx == len(cur):
            cur.append(copy.deepcopy(value))
        else:
            raise ValueError(f"{'.'.join(keys[:-1])}: the base configuration's list has "
                             f"{len(cur)} entries; cannot set entry {idx}")
    else:
        cur[last] = copy.deepcopy(value)
