"""YAML as plain data: bounded work for any input, one clear error for anything else.

PyYAML's ``safe_load`` expands aliases into shared objects (an 811-byte "billion laughs" file
becomes gigabytes once copied), builds dates, sets and bytes, and keeps the last of two
duplicate keys. Configurations are plain data, so :func:`load_plain` accepts only mappings,
lists, strings, numbers, booleans and null, and refuses while *composing* (before anything is
expanded):

* aliases and anchors (``&a`` / ``*a``);
* duplicate keys in a mapping;
* explicit tags (``!!binary``, ``!!set``, ``!python/...``);
* keys that are not strings.

Date-like scalars (``2020-01-01``) stay strings, and ``1e-6`` is a float (YAML 1.2; PyYAML's
YAML 1.1 rules read it as the string ``"1e-6"``). The work is linear in the input's size.
"""

from __future__ import annotations

import re

import yaml

__all__ = ["PlainYAMLError", "load_plain"]

_PLAIN_TAGS = {f"tag:yaml.org,2002:{t}" for t in
               ("null", "bool", "int", "float", "str", "seq", "map")}
_FLOAT_12 = re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9][0-9_]*)[eE][-+]?[0-9]+$")


class PlainYAMLError(ValueError):
    """The text is not plain-data YAML; ``str()`` names the line and the construct."""


def _where(mark) -> str:
    return f"line {mark.line + 1}, column {mark.column + 1}" if mark is not None else "?"


class _PlainLoader(yaml.SafeLoader):
    """SafeLoader that refuses, while composing, everything but plain data."""

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            ev = self.peek_event()
            raise PlainYAMLError(f"{_where(ev.start_mark)}: alias '*{ev.anchor}' is not accepted "
                                 "(write the value out; aliases can expand without bound)")
        ev = self.peek_event()
        anchor = getattr(ev, "anchor", None)
        if anchor is not None:
            raise PlainYAMLError(f"{_where(ev.start_mark)}: anchor '&{anchor}' is not accepted "
                                 "(configurations are plain data: no anchors or aliases)")
        tag = getattr(ev, "tag", None)
        if tag is not None and tag not in ("!", *_PLAIN_TAGS):
            raise PlainYAMLError(f"{_where(ev.start_mark)}: tag '{tag}' is not accepted; "
                                 "expected a plain mapping, list, string, number, boolean or null")
        return super().compose_node(parent, index)

    def construct_mapping(self, node, deep=False):
        seen = {}
        for key_node, _ in node.value:
            if key_node.tag != "tag:yaml.org,2002:str":
                raise PlainYAMLError(f"{_where(key_node.start_mark)}: key {key_node.value!r} is "
                                     "not a string (write it in quotes)")
            if key_node.value in seen:
                raise PlainYAMLError(
                    f"{_where(key_node.start_mark)}: duplicate key '{key_node.value}' (first at "
                    f"{_where(seen[key_node.value])})")
            seen[key_node.value] = key_node.start_mark
        return super().construct_mapping(node, deep=deep)


# implicit types: no timestamps (dates stay strings), YAML 1.2 exponent floats such as 1e-6
_PlainLoader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers if tag != "tag:yaml.org,2002:timestamp"]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_PlainLoader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_12,
                                   list("-+0123456789."))


def load_plain(text: str):
    """Parse ``text`` as plain-data YAML (see the module docstring).

    Raises
    ------
    PlainYAMLError
        For aliases, anchors, tags, duplicate or non-string keys, and YAML syntax errors,
        naming the line.
    """
    try:
        return yaml.load(text, Loader=_PlainLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as err:
        raise PlainYAMLError(f"not valid YAML: {err}") from None
    except (ValueError, KeyError, TypeError) as err:  # a scalar its tag cannot hold
        raise PlainYAMLError(f"not valid YAML: a value does not fit its type ({err!r})") from None
    except RecursionError:
        raise PlainYAMLError("not valid YAML: nested too deeply") from None
