"""Message bodies built from keyword values: the hot path's one way to make a dumped body.

A driver samples every device every step; building a pydantic model per device and dumping
it costs several times what the sensors do. A *body maker* is a function generated once per
message type from the model's declared fields: it takes each field as a keyword argument
(defaults as the model's, already dumped) and returns the dict :func:`ais.proto.codec.dump`
would give for those values, in declaration order, so :func:`~ais.proto.codec.pack` packs
the same bytes as :func:`~ais.proto.codec.encode`. Adding a field to a message needs no edit
here; a driver that does not pass a required new field fails at once with Python's own
"missing keyword argument" error, not on the wire.

A maker checks names, not values: it is for values already known to be valid (a simulator's
floats, a parsed SIP). Tests hold every maker equal to ``model_dump`` and every driver's
bodies equal to the encoded models (tests/proto/test_bodies.py, tests/drivers/test_sim_engine.py).
The generated function is what :mod:`dataclasses` does for ``__init__`` (CPython
Lib/dataclasses.py, ``_create_fn``): a plain function with the fields as parameters is the
fastest a call can be, about a keyword call plus a dict display.
"""

from __future__ import annotations

import keyword
from collections.abc import Callable
from typing import Any

from pydantic import BaseModel, TypeAdapter

from ais.proto.codec import Body, is_binary

BodyMaker = Callable[..., Body]
"""``maker(**fields) -> Body``: one message type's dumped body from its field values."""

_MAKERS: dict[type[BaseModel], BodyMaker] = {}
_MISSING = object()


def body_maker(cls: type[BaseModel]) -> BodyMaker:
    """The body maker of message type ``cls`` (generated on first use, then cached).

    Every field is a keyword-only parameter; a field with a default may be left out and gets
    the default's dumped value (a default factory is called per body). Nested messages go in
    as bodies (a Stamp as ``stamp_body``'s dict, a list of Blob bodies).
    """
    maker = _MAKERS.get(cls)
    if maker is None:
        maker = _MAKERS[cls] = _generate(cls)
    return maker


def _generate(cls: type[BaseModel]) -> BodyMaker:
    mode = "python" if is_binary(cls) else "json"
    params: list[str] = []
    items: list[str] = []
    ns: dict[str, Any] = {"_MISSING": _MISSING}
    for name, info in cls.model_fields.items():
        if not name.isidentifier() or keyword.iskeyword(name) or name.startswith("_"):
            raise TypeError(f"{cls.__name__}.{name}: a body maker needs fields named as Python identifiers")
        if info.alias is not None and info.alias != name:
            raise TypeError(f"{cls.__name__}.{name}: a body maker does not handle aliases")
        if info.is_required():
            params.append(name)
            items.append(f"{name!r}: {name}")
        elif info.default_factory is not None:
            ns[f"_f_{name}"] = info.default_factory
            params.append(f"{name}=_MISSING")
            items.append(f"{name!r}: _f_{name}() if {name} is _MISSING else {name}")
        else:
            # The dumped form of the default: an enum's value, a tuple as a list, ...
            ns[f"_d_{name}"] = TypeAdapter(info.annotation).dump_python(info.default, mode=mode)
            params.append(f"{name}=_d_{name}")
            items.append(f"{name!r}: {name}")
    signature = f"*, {', '.join(params)}" if params else ""
    src = f"def make({signature}):\n    return {{{', '.join(items)}}}\n"
    exec(compile(src, f"<body maker of {cls.__name__}>", "exec"), ns)  # noqa: S102 (source built above)
    make = ns["make"]
    make.__name__ = make.__qualname__ = f"{cls.__name__}_body"
    make.__doc__ = f"A dumped {cls.__name__} body from its fields ({', '.join(cls.model_fields)})."
    return make
