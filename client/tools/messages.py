"""Every wire message type, decoded generically: for tools that show or store any key.

Importing this module registers every interface's messages with the codec, so a payload of
any type decodes (``decode_payload``) and every type has a JSON Schema (``envelope_schema``).
"""

from __future__ import annotations

import base64
from typing import Any

from pydantic import BaseModel

import ais.proto.blobfinder  # noqa: F401  (each import registers its messages)
import ais.proto.camera  # noqa: F401
import ais.proto.controller  # noqa: F401
import ais.proto.ir  # noqa: F401
import ais.proto.position2d  # noqa: F401
import ais.proto.sonar  # noqa: F401
from ais.proto import sim
from ais.proto.codec import SCHEMA_VERSION, DecodeError, decode_any, dump, peek_type, registered

__all__ = ["DecodeError", "body_of", "decode_payload", "envelope_schema", "jsonable", "message_types", "peek_type"]


def message_types() -> dict[str, type[BaseModel]]:
    """Wire name -> message type, for every message the project defines."""
    return registered()


def decode_payload(payload: bytes, *, key: str = "?") -> BaseModel:
    """The message in ``payload`` (any registered type); DecodeError names the key if bad."""
    return decode_any(payload, key=key)


def jsonable(value: Any) -> Any:
    """``value`` with bytes as base64 strings (the JSON form the schemas describe)."""
    if isinstance(value, (bytes, bytearray, memoryview)):
        return base64.b64encode(bytes(value)).decode("ascii")
    if isinstance(value, dict):
        return {k: jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    return value


def body_of(msg: BaseModel, *, nested: bool = True) -> dict[str, Any]:
    """A message's body as JSON values; a Frame's payloads decoded too when ``nested``."""
    if nested and isinstance(msg, sim.Frame):
        return {
            "clock": dump(decode_payload(msg.clock, key="frame clock")),
            "data": {p: dump(decode_payload(b, key=f"frame data {p}")) for p, b in msg.data.items()},
        }
    if nested and isinstance(msg, sim.StepReq):
        return {
            "step_id": msg.step_id,
            "commands": {p: dump(decode_payload(b, key=f"step command {p}")) for p, b in msg.commands.items()},
        }
    return jsonable(dump(msg))


def _mark_binary(node: Any) -> None:
    """Say in the schema how JSON carries bytes (msgpack carries them as bin)."""
    if isinstance(node, dict):
        if node.get("type") == "string" and node.get("format") in ("binary", "base64"):
            node["format"] = "binary"
            node["contentEncoding"] = "base64"
        for v in node.values():
            _mark_binary(v)
    elif isinstance(node, list):
        for v in node:
            _mark_binary(v)


def envelope_schema(name: str) -> dict[str, Any]:
    """JSON Schema of the decoded msgpack envelope ``{v, t, b}`` of message type ``name``.

    ``b`` is the pydantic model's own schema (serialization form); its definitions move to
    the root so that ``#/$defs/...`` references resolve. Bytes fields (frames, step requests
    carry other messages' payloads) are described as base64 strings, their JSON form.
    """
    cls = registered()[name]
    body = cls.model_json_schema(mode="serialization")
    defs = body.pop("$defs", {})
    schema: dict[str, Any] = {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": name,
        "description": f"msgpack envelope of {cls.__name__} (ais wire schema version {SCHEMA_VERSION}):"
        " v schema version, t message type, b the message body",
        "type": "object",
        "properties": {"v": {"const": SCHEMA_VERSION}, "t": {"const": name}, "b": body},
        "required": ["v", "t", "b"],
        "additionalProperties": False,
    }
    if defs:
        schema["$defs"] = defs
    _mark_binary(schema)
    return schema

