"""``aisc echo``: decoded samples of one key, one line each, as playerprint prints them."""

from __future__ import annotations

import json
from typing import Any

from ais.client.bus import RawSample
from ais.client.tools.messages import DecodeError, body_of, decode_payload
from ais.proto import Interface, KeyLayout


def echo_key(path: str, keys: KeyLayout) -> str:
    """The key expression (below the prefix) ``aisc echo PATH`` subscribes to.

    ``robot/interface/index`` is that device's data key; anything else (``sim/clock``,
    ``pioneer/ais/state``, ``pioneer/**``) is taken as it is.
    """
    path = path.strip("/")
    if path.startswith(keys.prefix + "/"):
        path = path[len(keys.prefix) + 1:]
    parts = path.split("/")
    if len(parts) == 3 and parts[1] in {i.value for i in Interface} and parts[2].isdigit():
        return path + "/data"
    return path


def _short(value: Any) -> Any:
    if isinstance(value, float):
        return round(value, 4)
    if isinstance(value, dict):
        return {k: _short(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_short(v) for v in value]
    return value


def echo_record(sample: RawSample) -> dict[str, Any]:
    """One sample as a JSON object: key, time, type and the decoded body (or the error)."""
    out: dict[str, Any] = {"key": sample.key, "time_ns": sample.time_ns}
    try:
        msg = decode_payload(sample.payload, key=sample.key)
    except DecodeError as exc:
        out.update(type=None, error=str(exc), bytes=len(sample.payload))
        return out
    from ais.proto.codec import message_name

    out.update(type=message_name(type(msg)), body=body_of(msg))
    return out


def echo_line(sample: RawSample, *, as_json: bool) -> str:
    """The line ``aisc echo`` prints for a sample."""
    rec = echo_record(sample)
    if as_json:
        return json.dumps(rec, separators=(",", ":"))
    if rec.get("type") is None:
        return f"{rec['key']}  ({rec['bytes']} bytes) {rec['error']}"
    body = _short(rec["body"])
    return f"{rec['key']}  {rec['type']}  {json.dumps(body, separators=(', ', '='))}"
