"""``aisc devices`` (and ``aisc keys``): what a server offers, as Player's device list and
``ros2 topic list -v`` show it.

Every key (``keys.known_keys``) with its message type and the rate it was published at
while the command listened (``--window``), and the real-time factor the server's clocks show
in that window beside the speed it was asked for.

The robots and their devices (interface, index, data key) from the server's liveliness
tokens and world info, the world and its time mode, who holds control of each position2d
and which devices are failed: the server's info and every Clock carry the holders (device
path -> public id, never a grant) and each client's liveliness token
``@client/<public id>/<label>`` says what it is.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from typing import Any

from ais.client.tools.keys import Rate, known_keys, realtime_factor, sample_time_s
from ais.client.tools.messages import peek_type
from ais.proto import DeviceAddr, Interface
from ais.proto.sim import WorldInfo

UNKNOWN_OWNER = "unknown"
FREE = "free"


def control_owner(addr: DeviceAddr, control: dict[str, str] | None, labels: dict[str, str]) -> str:
    """Who holds control of the position2d ``addr``: ``<client id> (<label>)``, ``free``, or
    ``unknown`` when no clock was seen (``control`` None)."""
    if control is None:
        return UNKNOWN_OWNER
    holder = control.get(str(addr))
    if holder is None:
        return FREE
    label = labels.get(holder)
    return f"{holder} ({label})" if label else holder


def client_labels(token_keys: list[str]) -> dict[str, str]:
    """Client id -> label from the keys of ``<prefix>/@client/<id>/<label>`` tokens."""
    out = {}
    for key in token_keys:
        parts = key.split("/@client/", 1)[-1].split("/", 1)
        if len(parts) == 2:
            out[parts[0]] = parts[1]
    return out


@dataclass(frozen=True)
class DeviceRow:
    """One device line."""

    robot: str
    platform: str
    driver: str
    interface: str
    index: int
    key: str
    control: str  # position2d only; "" for sensors
    announced: bool  # its liveliness token is alive
    fault: str = ""  # why the device is failed now (its robot's link stalled or dropped); "" if it works


def device_rows(info: WorldInfo, announced: list[DeviceAddr], data_key: Any,
                control: dict[str, str] | None = None, labels: dict[str, str] | None = None) -> list[DeviceRow]:
    """A row per device of the world info, plus announced devices the info does not list;
    ``control``: the holders of the newest clock (None: none seen)."""
    rows: list[DeviceRow] = []
    seen: set[DeviceAddr] = set()
    tokens = set(announced)
    for robot in info.robots:
        for addr in robot.devices:
            seen.add(addr)
            rows.append(DeviceRow(
                robot=robot.name, platform=robot.platform, driver=robot.driver, interface=addr.interface.value,
                index=addr.index, key=data_key(addr),
                control=control_owner(addr, control, labels or {}) if addr.interface is Interface.POSITION2D else "",
                announced=addr in tokens, fault=info.faults.get(str(addr), ""),
            ))
    for addr in announced:
        if addr not in seen:
            rows.append(DeviceRow(robot=addr.robot, platform="?", driver="?", interface=addr.interface.value,
                                  index=addr.index, key=data_key(addr), control="", announced=True))
    return rows


def listen_keys(bus: Any, window_s: float) -> tuple[dict[str, Rate], list[tuple[int, bytes]]]:
    """Listen to every key for ``window_s``: per key (below the prefix) its Rate and message
    types seen, and the clocks (arrival ns, payload) for the real-time factor."""
    rates: dict[str, Rate] = {}
    clocks: list[tuple[int, bytes]] = []
    head = bus.keys.prefix + "/"
    clock_key = bus.keys.sim_clock
    with bus.subscribe("**") as sub:
        deadline = time.monotonic() + window_s
        while (left := deadline - time.monotonic()) > 0:
            sample = sub.recv(left)
            if sample is None:
                break
            rel = sample.key[len(head):] if sample.key.startswith(head) else sample.key
            if "/wake/" in rel:
                continue
            rate = rates.get(rel)
            if rate is None:
                rate = rates[rel] = Rate()
                rate.types = set()  # type: ignore[attr-defined]
            rate.add(sample.time_ns, sample_time_s(sample.payload, sample.key), len(sample.payload))
            t = peek_type(sample.payload)
            rate.types.add(t if isinstance(t, str) else "?")  # type: ignore[attr-defined]
            if sample.key == clock_key:
                clocks.append((sample.time_ns, sample.payload))
    return rates, clocks


def key_rows(info: WorldInfo, rates: dict[str, Rate]) -> list[dict[str, Any]]:
    """A row per key the server offers, then any other key seen while listening."""
    rows = []
    known = known_keys(info)
    for k in known:
        r = rates.get(k.key)
        rows.append({"key": k.key, "type": k.type, "source": k.source, "samples": r.count if r else 0,
                     "rate_hz": r.summary()["rate_hz"] if r else None,
                     "sim_rate_hz": r.summary()["sim_rate_hz"] if r else None})
    names = {k.key for k in known}
    for key, r in sorted(rates.items()):
        if key not in names:
            rows.append({"key": key, "type": ", ".join(sorted(getattr(r, "types", set()))) or "?", "source": "?",
                         "samples": r.count, "rate_hz": r.summary()["rate_hz"], "sim_rate_hz": r.summary()["sim_rate_hz"]})
    return rows


def _rtf_text(info: WorldInfo, clocks: list[tuple[int, bytes]], window_s: float) -> str:
    rtf = realtime_factor(clocks)
    if info.mode.value == "realtime":
        got = f"measured x{rtf:.2f}" if rtf is not None else f"no clock in {window_s:g} s"
        return f"realtime x{info.speed:g} asked, {got}"
    if rtf is None:
        return f"lockstep, idle (nobody stepped it in {window_s:g} s)"
    return f"lockstep, stepped at x{rtf:.2f} real time"


def devices_json(info: WorldInfo, rows: list[DeviceRow], *, rates: dict[str, Rate] | None = None,
                 clocks: list[tuple[int, bytes]] | None = None, labels: dict[str, str] | None = None,
                 window_s: float = 1.0) -> dict[str, Any]:
    """The ``--json`` form: world, mode, period, the real-time factor, devices, keys, clients."""
    return {
        "world": info.world, "mode": info.mode.value, "period_s": info.period_s, "speed": info.speed,
        "realtime_factor": realtime_factor(clocks or []), "window_s": window_s,
        "seed": info.seed, "time_s": info.time_s, "devices": [asdict(r) for r in rows],
        "keys": key_rows(info, rates or {}), "clients": labels or {},
    }


def _table(head: tuple[str, ...], body: list[tuple[str, ...]]) -> list[str]:
    table = [head] + body
    widths = [max(len(row[i]) for row in table) for i in range(len(head))]
    return ["  ".join(cell.ljust(w) for cell, w in zip(row, widths)).rstrip() for row in table]


def devices_text(info: WorldInfo, rows: list[DeviceRow], *, rates: dict[str, Rate] | None = None,
                 clocks: list[tuple[int, bytes]] | None = None, labels: dict[str, str] | None = None,
                 window_s: float = 1.0) -> list[str]:
    """The tables ``aisc devices`` prints: the devices, then every key with type and rate."""
    world = f"world {info.world} (seed {info.seed})" if info.world is not None else "no world (real robots)"
    task = f"task {info.task.kind}" if info.task is not None else "no task"
    lines = [f"{world}, {_rtf_text(info, clocks or [], window_s)}, period {info.period_s:g} s,"
             f" t = {info.time_s:.1f} s, {task}", ""]
    lines += _table(("robot", "platform", "driver", "interface", "index", "key", "control"),
                    [(r.robot, r.platform, r.driver, r.interface, str(r.index), r.key,
                      (r.control or "-") + ("" if r.announced else " (no token)")
                      + (f" FAILED: {r.fault}" if r.fault else "")) for r in rows])
    lines.append("")
    body = []
    for k in key_rows(info, rates or {}):
        rate = f"{k['rate_hz']:g} Hz" if k["rate_hz"] else ("1 msg" if k["samples"] == 1 else "-")
        sim = f"{k['sim_rate_hz']:g} Hz" if k["sim_rate_hz"] else "-"
        body.append((info_prefix(rows, k["key"]), k["type"], k["source"], rate, sim))
    lines += _table(("key", "type", "from", f"rate ({window_s:g} s)", "per sim s"), body)
    if labels:
        lines += ["", "clients: " + ", ".join(f"{cid[:8]} ({label})" for cid, label in sorted(labels.items()))]
    return lines


def info_prefix(rows: list[DeviceRow], rel: str) -> str:
    """The full key of ``rel`` (the devices' keys carry the prefix)."""
    if rows:
        full = rows[0].key
        tail = f"{rows[0].robot}/{rows[0].interface}/{rows[0].index}/data"
        return full[: len(full) - len(tail)] + rel
    return rel
