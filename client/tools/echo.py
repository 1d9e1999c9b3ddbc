"""``aisc echo``: decoded samples of one key, as ``ros2 topic echo`` prints them.

Default: one YAML document per sample (``---`` between them), a header comment with the
key, message type and time, each field on its own line with its unit from the message's
schema as a YAML comment (``px: 1.2345  # m``); lists of numbers stay on one line. A frame's
and a step request's payloads are decoded in place. ``--field a.b.0`` prints only that
part (the field names there are, if it does not exist); ``--json`` prints one JSON object
per line instead.
"""

from __future__ import annotations

import json
import re
from enum import Enum
from functools import lru_cache
from typing import Any

from pydantic import BaseModel

from ais.client.bus import RawSample
from ais.client.tools.keys import model_time_s, resolve_key
from ais.client.tools.messages import DecodeError, body_of, decode_payload, jsonable
from ais.proto import KeyLayout
from ais.proto.codec import dump, message_name
from ais.proto.sim import Frame, StepReq

_UNIT = re.compile(r"^\s*\[([^\]]+)\]")


def echo_key(path: str, keys: KeyLayout) -> str:
    """The key expression (below the prefix) for ``path``, unchecked (see ``resolve_key``)."""
    return resolve_key(path, keys, None)


@lru_cache(maxsize=None)
def field_units(cls: type[BaseModel]) -> dict[str, str]:
    """Field name -> unit (``m``, ``rad/s``, ``px``) from the ``[unit]`` its description starts with."""
    out = {}
    for name, info in cls.model_fields.items():
        m = _UNIT.match(info.description or "")
        if m:
            out[name] = m.group(1)
    return out


def view_of(msg: BaseModel) -> Any:
    """What echo shows of a message: the message, or for a frame and a step request their
    payloads decoded (a payload that does not decode shows its error)."""
    def dec(payload: bytes, where: str) -> Any:
        try:
            return decode_payload(payload, key=where)
        except DecodeError as exc:
            return f"<{exc}>"

    if isinstance(msg, Frame):
        return {"clock": dec(msg.clock, "frame clock"), "data": {p: dec(b, f"frame {p}") for p, b in msg.data.items()}}
    if isinstance(msg, StepReq):
        return {"step_id": msg.step_id, "commands": {p: dec(b, f"step {p}") for p, b in msg.commands.items()}}
    return msg


def _scalar(v: Any) -> str:
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, Enum):
        v = v.value
    if isinstance(v, float):
        return repr(round(v, 6))
    if isinstance(v, int):
        return str(v)
    if isinstance(v, (bytes, bytearray, memoryview)):
        return f"<{len(bytes(v))} bytes>"
    s = str(v)
    # Plain when YAML reads it back as the same string, quoted otherwise.
    if s and re.fullmatch(r"[A-Za-z_][A-Za-z0-9_ ./@-]*", s) and s.lower() not in ("true", "false", "null", "yes", "no"):
        return s
    return json.dumps(s)


def _is_scalar(v: Any) -> bool:
    return not isinstance(v, (BaseModel, dict, list, tuple))


def yaml_lines(value: Any, indent: int = 0, unit: str | None = None) -> list[str]:
    """``value`` as YAML lines with units as comments (a model's fields, dicts, lists)."""
    pad = "  " * indent
    if isinstance(value, BaseModel):
        units = field_units(type(value))
        out = []
        for name in type(value).model_fields:
            out += _entry(pad, name, getattr(value, name), indent, units.get(name))
        return out or [pad + "{}"]
    if isinstance(value, dict):
        out = []
        for k, v in value.items():
            out += _entry(pad, str(k), v, indent, unit)
        return out or [pad + "{}"]
    if isinstance(value, (list, tuple)):
        if all(_is_scalar(v) for v in value):
            return [pad + _flow(value, unit)]
        out = []
        for v in value:
            sub = yaml_lines(v, indent + 1, unit)
            out.append(pad + "- " + sub[0].lstrip())
            out += sub[1:]
        return out
    return [pad + _scalar(value) + (f"  # {unit}" if unit else "")]


def _flow(values: Any, unit: str | None) -> str:
    return "[" + ", ".join(_scalar(v) for v in values) + "]" + (f"  # {unit}" if unit else "")


def _entry(pad: str, name: str, v: Any, indent: int, unit: str | None) -> list[str]:
    if _is_scalar(v):
        return [f"{pad}{name}: {_scalar(v)}" + (f"  # {unit}" if unit else "")]
    if isinstance(v, (list, tuple)) and all(_is_scalar(x) for x in v):
        return [f"{pad}{name}: {_flow(v, unit)}"]
    if isinstance(v, (dict, list, tuple)) and not v:
        return [f"{pad}{name}: {'{}' if isinstance(v, dict) else '[]'}"]
    return [f"{pad}{name}:"] + yaml_lines(v, indent + 1, unit)


class FieldError(LookupError):
    """``--field`` names a part a message does not have: says which parts there are."""


def select(view: Any, path: str) -> tuple[Any, str | None]:
    """The part of ``view`` at the dotted ``path`` (``ranges.3``, ``stamp.time_s``,
    ``data.pioneer/sonar/0.ranges``) and its unit; FieldError naming what there is."""
    unit = None
    node = view
    parts = [p for p in path.split(".") if p]  # device paths in a frame hold no dots
    for i, part in enumerate(parts):
        where = ".".join(parts[:i]) or "the message"
        if isinstance(node, BaseModel):
            fields = list(type(node).model_fields)
            if part not in fields:
                raise FieldError(f"--field {path}: {where} has no field {part!r} (fields: {', '.join(fields)})")
            unit = field_units(type(node)).get(part, unit)
            node = getattr(node, part)
        elif isinstance(node, dict):
            if part not in node:
                raise FieldError(f"--field {path}: {where} has no key {part!r} (keys: {', '.join(map(str, node))})")
            node = node[part]
        elif isinstance(node, (list, tuple)):
            if not (part.isdigit() and int(part) < len(node)):
                raise FieldError(f"--field {path}: {where} is a list of {len(node)}; give an index 0..{len(node) - 1}")
            node = node[int(part)]
        else:
            raise FieldError(f"--field {path}: {where} is a value ({_scalar(node)}), it has no parts")
    return node, unit


def _jsonable(v: Any) -> Any:
    if isinstance(v, BaseModel):
        return jsonable(dump(v))
    if isinstance(v, dict):
        return {k: _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, Enum):
        return v.value
    return jsonable(v)


def echo_record(sample: RawSample, field: str | None = None) -> dict[str, Any]:
    """One sample as a JSON object: key, time, type and the decoded body (or the error); with
    ``field``, that part as ``value`` (FieldError if the message has no such part)."""
    out: dict[str, Any] = {"key": sample.key, "time_ns": sample.time_ns}
    try:
        msg = decode_payload(sample.payload, key=sample.key)
    except DecodeError as exc:
        out.update(type=None, error=str(exc), bytes=len(sample.payload))
        return out
    out["type"] = message_name(type(msg))
    if field:
        value, unit = select(view_of(msg), field)
        out.update(field=field, value=_jsonable(value), unit=unit)
    else:
        out["body"] = body_of(msg)
    return out


def echo_text(sample: RawSample, field: str | None = None) -> str:
    """The YAML document ``aisc echo`` prints for a sample (FieldError for a bad ``field``)."""
    try:
        msg = decode_payload(sample.payload, key=sample.key)
    except DecodeError as exc:
        return f"# {sample.key}  ({len(sample.payload)} bytes) {exc}\n---"
    t = model_time_s(msg)
    head = f"# {sample.key}  {message_name(type(msg))}" + (f"  t = {t:.3f} s" if t is not None else "")
    view = view_of(msg)
    if field:
        value, unit = select(view, field)
        body = yaml_lines(value, 0, unit) if not _is_scalar(value) else [
            f"{field}: {_scalar(value)}" + (f"  # {unit}" if unit else "")]
    else:
        body = yaml_lines(view)
    return "\n".join([head, *body, "---"])


def echo_line(sample: RawSample, *, as_json: bool, field: str | None = None) -> str:
    """What ``aisc echo`` prints for a sample: a YAML document, or one JSON line."""
    if as_json:
        return json.dumps(echo_record(sample, field), separators=(",", ":"))
    return echo_text(sample, field)
