"""The keys a server offers, with their message types: what ``aisc devices``, ``aisc echo`` and
``aisc hz`` check a key against, and how they measure rates and the real-time factor.

The server's world info names its robots and devices; every other key follows from the
key layout (``proto/keys.py``): the world's clock, frames and step requests, each device's
data and (for a base) its commands, each robot's controller state. A key that is not among
them is an error naming the keys there are, with the nearest as "did you mean".
"""

from __future__ import annotations

import difflib
import math
import statistics
from collections.abc import Iterable
from dataclasses import dataclass, field

from pydantic import BaseModel

from ais.client.tools.messages import DecodeError, decode_payload
from ais.proto import Interface, KeyLayout
from ais.proto.sim import Clock, Frame, TimeMode, WorldInfo

DATA_TYPES = {
    Interface.POSITION2D: "position2d.data",
    Interface.SONAR: "sonar.data",
    Interface.IR: "ir.data",
    Interface.BLOBFINDER: "blobfinder.data",
    Interface.CAMERA: "camera.data",
}
"""The message type each interface publishes on its data key."""

CMD_TYPES = {Interface.POSITION2D: "position2d.cmd"}
"""The message type of each interface that takes commands on its cmd key."""


class UnknownKey(LookupError):
    """A key the server does not offer: names the keys there are and the nearest."""


@dataclass(frozen=True)
class KeyInfo:
    """One key below the prefix, its message type and who puts it."""

    key: str  # below the prefix: 'sim/clock', 'pioneer/sonar/0/data'
    type: str  # wire message type name
    source: str  # 'server', 'client' (commands, step requests), 'controller' (ais/state)


def known_keys(info: WorldInfo) -> list[KeyInfo]:
    """Every key a server with ``info`` offers or takes, in a stable order."""
    out = [KeyInfo("sim/clock", "sim.clock", "server"), KeyInfo("sim/frame", "sim.frame", "server")]
    if info.mode is TimeMode.LOCKSTEP:
        out.append(KeyInfo("sim/step", "sim.step", "client"))
    for robot in info.robots:
        for addr in robot.devices:
            path = str(addr)
            out.append(KeyInfo(f"{path}/data", DATA_TYPES.get(addr.interface, "?"), "server"))
            if addr.interface in CMD_TYPES:
                out.append(KeyInfo(f"{path}/cmd", CMD_TYPES[addr.interface], "client"))
        out.append(KeyInfo(f"{robot.name}/ais/state", "controller.state", "controller"))
    return out


def resolve_key(path: str, keys: KeyLayout, info: WorldInfo | None) -> str:
    """The key expression below the prefix for what a user typed (``pioneer/sonar/0``, the
    full key, ``sim/clock``, a wildcard); UnknownKey if ``info`` shows it does not exist.

    A device path ``robot/interface/index`` means that device's data key; a wildcard
    (``*``, ``**``) or a key under ``@`` is taken as it is.
    """
    rel = path.strip().strip("/")
    if rel.startswith(keys.prefix + "/"):
        rel = rel[len(keys.prefix) + 1:]
    if not rel:
        raise UnknownKey("no key given: name one, e.g. pioneer/sonar/0 or sim/clock")
    parts = rel.split("/")
    if len(parts) == 3 and parts[1] in {i.value for i in Interface} and parts[2].isdigit():
        rel += "/data"
    if info is None or "*" in rel or rel.startswith("@") or "$" in rel:
        return rel
    known = [k.key for k in known_keys(info)]
    if rel in known:
        return rel
    # Suggest by the whole key and by the device path a user types (without /data).
    typed = [k[: -len("/data")] if k.endswith("/data") else k for k in known]
    near = difflib.get_close_matches(path.strip("/").removeprefix(keys.prefix + "/"), typed, n=2, cutoff=0.6)
    hint = f"; did you mean {' or '.join(near)}?" if near else ""
    listing = ", ".join(typed)
    raise UnknownKey(f"no key {keys.prefix}/{rel} on this server{hint} (its keys: {listing})")


def sample_time_s(payload: bytes, key: str = "?") -> float | None:
    """[s] the server-clock time a sample carries (its stamp, a clock's or frame's time, a
    controller state's trial time); None for messages without one or that do not decode."""
    try:
        msg = decode_payload(payload, key=key)
    except DecodeError:
        return None
    return model_time_s(msg)


def model_time_s(msg: BaseModel) -> float | None:
    """[s] the time a decoded message carries, or None."""
    if isinstance(msg, Frame):
        try:
            msg = decode_payload(msg.clock, key="frame clock")
        except DecodeError:
            return None
    stamp = getattr(msg, "stamp", None)
    if stamp is not None and hasattr(stamp, "time_s"):
        return float(stamp.time_s)
    t = getattr(msg, "time_s", None)
    return float(t) if isinstance(t, (int, float)) and not isinstance(t, bool) else None


@dataclass
class Rate:
    """Arrival statistics of one key over a window (ros2 topic hz's numbers)."""

    wall_ns: list[int] = field(default_factory=list)  # arrival times
    sim_s: list[float] = field(default_factory=list)  # the samples' own times, where they carry one
    bytes: int = 0

    def add(self, wall_ns: int, sim_s: float | None, size: int) -> None:
        """Count one sample that arrived at ``wall_ns`` carrying time ``sim_s``."""
        self.wall_ns.append(wall_ns)
        if sim_s is not None:
            self.sim_s.append(sim_s)
        self.bytes += size

    @property
    def count(self) -> int:
        """Samples in the window."""
        return len(self.wall_ns)

    def gaps_s(self) -> list[float]:
        """[s] wall time between consecutive samples."""
        w = self.wall_ns
        return [(b - a) / 1e9 for a, b in zip(w, w[1:])]

    @property
    def wall_hz(self) -> float | None:
        """[1/s] samples per wall-clock second (None below two samples)."""
        w = self.wall_ns
        return (len(w) - 1) / ((w[-1] - w[0]) / 1e9) if len(w) >= 2 and w[-1] > w[0] else None

    @property
    def sim_hz(self) -> float | None:
        """[1/s] samples per second of the samples' own clock (simulated time in a world)."""
        s = self.sim_s
        return (len(s) - 1) / (s[-1] - s[0]) if len(s) >= 2 and s[-1] > s[0] else None

    def summary(self) -> dict[str, float | int | None]:
        """The numbers ``aisc hz`` prints, rounded for people (``--json`` too)."""
        gaps = self.gaps_s()
        r = lambda v, n=4: None if v is None or not math.isfinite(v) else round(v, n)  # noqa: E731
        return {
            "samples": self.count,
            "rate_hz": r(self.wall_hz, 3),
            "sim_rate_hz": r(self.sim_hz, 3),
            "min_s": r(min(gaps)) if gaps else None,
            "max_s": r(max(gaps)) if gaps else None,
            "std_s": r(statistics.pstdev(gaps), 5) if len(gaps) >= 2 else None,
            "bytes_per_s": r(self.bytes / ((self.wall_ns[-1] - self.wall_ns[0]) / 1e9), 0)
            if self.count >= 2 and self.wall_ns[-1] > self.wall_ns[0] else None,
        }


def realtime_factor(clocks: Iterable[tuple[int, bytes]]) -> float | None:
    """Simulated seconds per wall-clock second from (arrival ns, Clock payload) pairs (None
    below two clocks, or when the world was reset in between)."""
    pts = []
    for wall_ns, payload in clocks:
        try:
            c = decode_payload(payload, key="sim/clock")
        except DecodeError:
            continue
        if isinstance(c, Clock) and not c.refused:
            pts.append((wall_ns, c.time_s))
    if len(pts) < 2 or pts[-1][0] <= pts[0][0] or pts[-1][1] < pts[0][1]:
        return None
    return (pts[-1][1] - pts[0][1]) / ((pts[-1][0] - pts[0][0]) / 1e9)
