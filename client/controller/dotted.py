"""Dotted keys (``network.k1``) into nested params and profiles: one walk for every override."""

from __future__ import annotations

from typing import Any


def set_dotted(data: dict[str, Any], key: str, value: Any, what: str) -> None:
    """Set ``key`` (dotted) in the nested dict ``data``; ValueError names ``what``, the key and
    the missing section or field."""
    node = data
    *head, last = key.split(".")
    for part in head:
        if not isinstance(node.get(part), dict):
            raise ValueError(f"{what} {key!r}: no section {part!r}")
        node = node[part]
    if last not in node:
        raise ValueError(f"{what} {key!r}: no field {last!r} (have {', '.join(node)})")
    node[last] = value


def get_dotted(obj: Any, key: str, what: str) -> Any:
    """The attribute at ``key`` (dotted) of a nested model; ValueError names ``what``, the key
    and the missing field."""
    node = obj
    for part in key.split("."):
        if not hasattr(node, part):
            raise ValueError(f"{what} {key!r}: no params field {part!r}")
        node = getattr(node, part)
    return node
