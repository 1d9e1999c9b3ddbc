"""Frozen dataclasses made without their __init__, for the few made every control period.

A frozen dataclass's generated __init__ sets each field through ``object.__setattr__`` (its
own __setattr__ refuses), which costs about twice as much as handing the instance its
``__dict__`` whole. :func:`filled` does the latter: the instance is the one ``cls(**fields)``
makes (same fields, equality, hash, repr, pickling and ``dataclasses.replace``) as long as
every field is given, in declaration order, and the class has no ``__post_init__`` and no
``__slots__``.
"""

from __future__ import annotations

from typing import Any, TypeVar

T = TypeVar("T")


def filled(cls: type[T], fields: dict[str, Any]) -> T:
    """``cls(**fields)`` for a frozen dataclass; ``fields`` (every field) becomes its __dict__."""
    obj = object.__new__(cls)
    object.__setattr__(obj, "__dict__", fields)  # the class's own __setattr__ refuses any name
    return obj
