"""Frozen dataclasses made without their __init__, for the few made every control period.

A frozen dataclass's generated __init__ sets each field through ``object.__setattr__`` (its
own __setattr__ refuses), which costs about as much again as filling the instance's
``__dict__`` directly. :func:`filled` does the latter; the instance is the one ``cls(**fields)``
makes (same fields, equality, hash, repr, pickling and ``dataclasses.replace``) as long as
every field is given and the class has no ``__post_init__`` and no ``__slots__``.
"""

from __future__ import annotations

from typing import Any, TypeVar

T = TypeVar("T")


def filled(cls: type[T], fields: dict[str, Any]) -> T:
    """``cls(**fields)`` for a frozen dataclass, every field given, in declaration order."""
    obj = object.__new__(cls)
    obj.__dict__.update(fields)
    return obj
