"""``aisc devices``: what a server offers, as Player's device list shows it.

The robots and their devices (interface, index, data key) from the server's liveliness
tokens and world info, the world and its time mode, and who holds control of each
position2d: every Clock carries the holders (device path -> client id) and each client's
liveliness token ``@client/<id>/<label>`` says what it is. A lockstep world that nobody
steps publishes no clock, so there the holder is ``unknown``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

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
                announced=addr in tokens,
            ))
    for addr in announced:
        if addr not in seen:
            rows.append(DeviceRow(robot=addr.robot, platform="?", driver="?", interface=addr.interface.value,
                                  index=addr.index, key=data_key(addr), control="", announced=True))
    return rows


def devices_json(info: WorldInfo, rows: list[DeviceRow]) -> dict[str, Any]:
    """The ``--json`` form: world, mode, period, and the rows."""
    return {
        "world": info.world, "mode": info.mode.value, "period_s": info.period_s, "speed": info.speed,
        "seed": info.seed, "time_s": info.time_s, "devices": [asdict(r) for r in rows],
    }


def devices_text(info: WorldInfo, rows: list[DeviceRow]) -> list[str]:
    """The table ``aisc devices`` prints."""
    mode = info.mode.value + (f" x{info.speed:g}" if info.mode.value == "realtime" else "")
    world = f"world {info.world} (seed {info.seed})" if info.world is not None else "no world (real robots)"
    task = f"task {info.task.kind}" if info.task is not None else "no task"
    lines = [f"{world}, {mode}, period {info.period_s:g} s, t = {info.time_s:.1f} s, {task}"]
    head = ("robot", "platform", "driver", "interface", "index", "key", "control")
    table = [head] + [(r.robot, r.platform, r.driver, r.interface, str(r.index), r.key,
                       (r.control or "-") + ("" if r.announced else " (no token)")) for r in rows]
    widths = [max(len(row[i]) for row in table) for i in range(len(head))]
    for row in table:
        lines.append("  ".join(cell.ljust(w) for cell, w in zip(row, widths)).rstrip())
    return lines
