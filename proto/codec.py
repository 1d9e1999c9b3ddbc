"""The wire codec: msgpack envelopes carrying a schema version, a message type and a body.

Every message that crosses the wire goes through :func:`encode` and :func:`decode`, so there is
one validating path: a bad payload raises :class:`DecodeError` naming the key and the field, and
never anything else.
"""

from __future__ import annotations

from typing import Any, TypeVar

import msgpack
from pydantic import BaseModel, ValidationError

SCHEMA_VERSION = 4  # 4: control bound to a grant (ControlReq.proof, ControlState.grant, WorldInfo.control)
"""Bumped whenever a message changes incompatibly; both sides refuse a mismatch."""

_REGISTRY: dict[str, type[BaseModel]] = {}
_NAMES: dict[type[BaseModel], str] = {}
_BINARY: set[type[BaseModel]] = set()  # bodies with raw bytes: dumped as Python, not JSON

M = TypeVar("M", bound=BaseModel)

Body = dict[str, Any]
"""A message's dumped body: what ``encode`` packs, the model's fields in declaration order."""


class DecodeError(ValueError):
    """A payload that is not a valid message: names the key, and the field where known."""

    def __init__(self, key: str, reason: str, *, version: int | None = None, kind: str = "") -> None:
        super().__init__(f"bad message on '{key}': {reason}")
        self.key = key
        self.reason = reason
        self.version = version
        self.kind = kind or reason  # what went wrong, without the values: for counting per kind


def register(name: str, *, binary: bool = False):
    """Class decorator: make a message type known to the codec under a stable wire name.

    ``binary``: the message carries raw ``bytes`` fields (other messages' payloads), which
    msgpack packs as bin; such a body may hold only msgpack-native values (no enums).
    """

    def wrap(cls: type[M]) -> type[M]:
        if name in _REGISTRY and _REGISTRY[name] is not cls:
            raise ValueError(f"message name '{name}' registered twice")
        _REGISTRY[name] = cls
        _NAMES[cls] = name
        if binary:
            _BINARY.add(cls)
        return cls

    return wrap


def message_name(cls: type[BaseModel]) -> str:
    """The wire name of a registered message type."""
    return _NAMES[cls]


def encode(msg: BaseModel) -> bytes:
    """Serialise a registered message into a versioned msgpack envelope."""
    try:
        name = _NAMES[type(msg)]
    except KeyError:
        raise TypeError(f"{type(msg).__name__} is not a registered wire message") from None
    # What model_dump calls, without its wrapper (every payload of every step comes here).
    return msgpack.packb({"v": SCHEMA_VERSION, "t": name, "b": dump(msg)})


def is_binary(cls: type[BaseModel]) -> bool:
    """Whether ``cls`` was registered ``binary`` (its bodies are dumped as Python, not JSON)."""
    return cls in _BINARY


def dump(msg: BaseModel) -> Body:
    """The body ``encode`` packs for ``msg`` (JSON-compatible, or Python for binary messages)."""
    return msg.__pydantic_serializer__.to_python(msg, mode="python" if type(msg) in _BINARY else "json")


def from_body(cls: type[M], body: Body) -> M:
    """The ``cls`` message of a dumped body, validated (``ValidationError`` if it is not one)."""
    # The model's own validator (what model_validate calls), without the wrapper: this runs
    # for every payload of every step.
    return cls.__pydantic_validator__.validate_python(body)


def pack(cls: type[BaseModel], body: Body) -> bytes:
    """The envelope ``encode`` would give a ``cls`` message whose dumped body is ``body``.

    For hot paths that build a body from values already known to be valid (fields in
    declaration order), skipping the model round trip; tests hold it equal to ``encode``.
    """
    return msgpack.packb({"v": SCHEMA_VERSION, "t": _NAMES[cls], "b": body})


def field_error(key: str, exc: ValidationError) -> DecodeError:
    """The DecodeError of a body that failed validation: names ``key`` and the first field."""
    first = exc.errors()[0]
    where = ".".join(str(p) for p in first["loc"]) or "(body)"
    return DecodeError(key, f"field '{where}': {first['msg']}", kind=f"field '{where}'")


def decode(payload: bytes | bytearray | memoryview, expect: type[M], *, key: str = "?") -> M:
    """Parse and validate an envelope that must hold a message of type ``expect``.

    Raises DecodeError (never another exception) for malformed msgpack, a schema version
    mismatch, a message of another type, or fields that fail validation.
    """
    try:
        env = msgpack.unpackb(bytes(payload), raw=False, strict_map_key=True)
    except Exception as exc:  # msgpack raises several unrelated types
        raise DecodeError(key, f"not msgpack ({type(exc).__name__}: {exc})", kind="not msgpack") from None
    if not isinstance(env, dict) or "v" not in env or "t" not in env or "b" not in env:
        raise DecodeError(key, "not an envelope: expected a map with keys v, t, b", kind="not an envelope")
    version = env["v"]
    if version != SCHEMA_VERSION:
        raise DecodeError(
            key,
            f"schema version mismatch: got {version!r}, this side speaks {SCHEMA_VERSION}"
            " (upgrade the older of server and client)",
            version=version if isinstance(version, int) else None,
            kind="schema version",
        )
    want = _NAMES.get(expect)
    if not isinstance(env["t"], str):  # a forged envelope's None, number or map is never a type
        raise DecodeError(key, f"the envelope's message type {env['t']!r} is not a name", kind="message type")
    if env["t"] != want:
        raise DecodeError(key, f"expected message type '{want}', got {env['t']!r}", kind="message type")
    try:
        return from_body(expect, env["b"])
    except ValidationError as exc:
        raise field_error(key, exc) from None
    except Exception as exc:
        raise DecodeError(key, f"body: {exc}", kind="body") from None


def peek_type(payload: bytes) -> Any:
    """The message type name in an envelope, or None if it is not one (for routing/logging)."""
    try:
        env = msgpack.unpackb(bytes(payload), raw=False)
        return env.get("t") if isinstance(env, dict) else None
    except Exception:
        return None


def registered() -> dict[str, type[BaseModel]]:
    """Every wire name registered so far and its message type (a copy; import the interface
    modules first to have them all)."""
    return dict(_REGISTRY)


def decode_any(payload: bytes | bytearray | memoryview, *, key: str = "?") -> BaseModel:
    """Decode an envelope of whichever registered type it names (DecodeError if none)."""
    name = peek_type(bytes(payload))
    cls = _REGISTRY.get(name) if isinstance(name, str) else None
    if cls is None:
        if name is None:
            return decode(payload, _AnyProbe, key=key)  # raises the precise envelope error
        raise DecodeError(key, f"unknown message type {name!r}")
    return decode(payload, cls, key=key)


class _AnyProbe(BaseModel):
    """Never registered: decoding to it reports what is wrong with a non-envelope."""
