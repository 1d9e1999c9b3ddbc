"""The server core: aisd's policy, with no network in it.

:class:`DeviceServer` owns the :class:`~ais.server.host.DeviceHost` (the drivers), the control
table, the command watchdog, the real-time schedule and the counters, and offers plain
methods for everything a front-end receives: a command from a client, a lockstep step
request (returning the step to publish), a request (returning its reply), a client arriving
and leaving, a real-time tick. It never imports zenoh: ``node.py`` is the Zenoh front-end
that declares the keys, hands what arrives to the core and puts what it returns, and a
client library can drive the same core inside its own process (``ais.client.inproc``).

Every method runs on one thread, the front-end's owner thread; nothing here locks.
Payloads in are wire bytes and are validated here exactly as they arrive over Zenoh, so a
bad command or request gets the same error on every front-end.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

from pydantic import BaseModel

from ais.drivers.base import Request
from ais.proto import Ack, DecodeError, DeviceAddr, Interface, KeyLayout, decode, encode
from ais.proto.codec import Body, message_name, pack
from ais.proto.control import ControlReq, ControlState
from ais.proto.position2d import MotorState
from ais.proto.sim import (
    InfoReq,
    MapReq,
    ResetReq,
    ResetTaskReq,
    ServerStats,
    StatsReq,
    StepReq,
    TimeMode,
    WorldInfo,
    WorldMap,
    clock_body,
    clock_payload,
    frame_payload,
)
from ais.server.clock import RateLimitedLog, Schedule
from ais.server.control import ControlTable
from ais.server.host import STOP, DeviceHost
from ais.server.watchdog import DEFAULT_TIMEOUT_S, CommandWatchdog

log = logging.getLogger("ais.server")

Handler = Callable[[bytes, str], BaseModel]
"""(request payload, full key) -> the reply message."""

# Device requests that change a device's state: while it is held, only its holder's grant.
CHANGING_REQUESTS = frozenset({"motor_power", "set_odom", "reset_odom"})
# [s] of wall time a holder may send nothing with its grant before it loses control: far above
# any control period (a controller sends every 0.1 s), short enough to free a robot held for
# a departed client whose token a stranger keeps declared.
DEFAULT_HOLD_TIMEOUT_S = 30.0


@dataclass
class NodeStats:
    """Counters a test or an operator can read (``sim/req/stats`` sends them)."""

    steps: int = 0  # world steps taken since start (across resets)
    commands: int = 0  # velocity commands applied
    queries: int = 0  # requests answered
    decode_errors: int = 0  # payloads that failed ais.proto.decode
    bad_commands: int = 0  # decoded commands the engine refused (non-finite values, ...)
    ignored_steps: int = 0  # StepReq received in real-time mode
    step_busy_s: float = 0.0  # [s] wall time spent stepping and publishing (engine + encode + put)
    step_engine_s: float = 0.0  # [s] of which in the engine (physics, sensors, task)

    @property
    def mean_step_s(self) -> float:
        """[s] mean wall time of one step and its publishing."""
        return self.step_busy_s / self.steps if self.steps else 0.0

    @property
    def mean_engine_s(self) -> float:
        """[s] mean wall time of one step in the engine alone (no encoding, no puts)."""
        return self.step_engine_s / self.steps if self.steps else 0.0


@dataclass(slots=True)
class StepOut:
    """One step as the core hands it to a front-end: every device's data body, the task
    state and the clock's fields. A front-end packs what it sends (:meth:`payloads`); an
    in-process client reads the bodies as they are."""

    time_s: float
    seq: int
    step_id: int
    bodies: dict[DeviceAddr, tuple[type[BaseModel], Body]]
    tasks: dict[str, Body]
    control: dict[str, str]
    refused: str = ""  # non-empty: the step request was refused (why); nothing moved
    advanced: bool = False  # the world stepped (not a sample at open or after a reset)
    faults: dict[str, str] = dataclasses.field(default_factory=dict)  # device path -> why it is failed

    def clock_body(self) -> Body:
        """The Clock body of this step (a copy of the control map: the table changes later)."""
        return clock_body(self.time_s, self.seq, self.step_id, self.tasks, dict(self.control), self.refused,
                          self.faults)

    def clock(self) -> bytes:
        """The Clock payload of this step."""
        return clock_payload(self.time_s, self.seq, self.step_id, self.tasks, self.control, self.refused,
                             self.faults)

    def payloads(self) -> tuple[dict[DeviceAddr, bytes], bytes, bytes]:
        """(data payload per device, clock payload, frame payload): what a Zenoh front-end puts."""
        data = {addr: pack(cls, body) for addr, (cls, body) in self.bodies.items()}
        clock = self.clock()
        return data, clock, frame_payload(clock, {str(a): p for a, p in data.items()})


@dataclass(frozen=True, slots=True)
class CmdTarget:
    """A device that takes commands: its address, command type and cmd key (for messages)."""

    addr: DeviceAddr
    type: type[BaseModel]
    key: str


class DeviceServer:
    """aisd's policy on a :class:`DeviceHost`: commands, steps, requests, clients, time.

    ``lockstep`` (only with a driver that owns a world) advances one period per step request;
    real time steps on :attr:`schedule` (``period_s / speed`` of wall time), which the
    front-end's ticker follows, calling :meth:`tick`. The core closes the host (and so its
    drivers) when it closes.
    """

    def __init__(
        self,
        host: DeviceHost,
        *,
        lockstep: bool = False,
        speed: float = 1.0,
        prefix: str = "ais",
        cmd_timeout_s: float = DEFAULT_TIMEOUT_S,
        hold_timeout_s: float = DEFAULT_HOLD_TIMEOUT_S,
    ) -> None:
        if not (isinstance(speed, (int, float)) and math.isfinite(speed) and speed > 0):
            raise ValueError(f"speed {speed!r}: the real-time multiple must be a number > 0")
        if lockstep and host.world is None:
            raise ValueError("--lockstep needs a driver that owns a world (e.g. sim); real robots run in real time")
        self.host = host
        self.keys = KeyLayout(prefix)
        self.lockstep = bool(lockstep)
        self.speed = float(speed)
        self.stats = NodeStats()
        self.badlog = RateLimitedLog(log)
        if isinstance(hold_timeout_s, bool) or not isinstance(hold_timeout_s, (int, float)) or not (
                math.isfinite(hold_timeout_s) and hold_timeout_s >= 0):
            raise ValueError(f"--hold-timeout {hold_timeout_s!r}: must be a number of seconds >= 0 (0 turns it off)")
        self.control = ControlTable(hold_timeout_s=float(hold_timeout_s))
        # Lockstep counts simulated time, so a slow machine never trips it mid-trial.
        # (the world itself: lockstep needs one, and it stays the host's through every reset)
        clock = (lambda world=host.world: world.time_s) if self.lockstep else time.monotonic
        self.watchdog = CommandWatchdog(cmd_timeout_s, clock)
        self.schedule: Schedule | None = None if self.lockstep else Schedule(self.period_s / self.speed)
        self._closed = False
        k = self.keys
        # cmd key -> target, and device path -> target (a StepReq names devices by path)
        self.cmd_keys: dict[str, CmdTarget] = {}
        self._cmd_paths: dict[str, CmdTarget] = {}
        self.requests: dict[str, Handler] = {}  # full request key -> handler
        # Requests that change state -> the device they change (None: the world)
        self._guarded: dict[str, DeviceAddr | None] = {k.sim_req("reset"): None, k.sim_req("reset_task"): None}
        for addr in host.devices:
            cmd_type = host.command_type(addr)
            if cmd_type is not None:
                target = CmdTarget(addr, cmd_type, k.cmd(addr))
                self.cmd_keys[target.key] = self._cmd_paths[str(addr)] = target
            for name, req in host.requests(addr).items():
                self.requests[k.req(addr, name)] = self._handler(req)
                if name in CHANGING_REQUESTS:
                    self._guarded[k.req(addr, name)] = addr
            if cmd_type is not None:  # the host, not the driver, decides who may command
                self.requests[k.req(addr, "control")] = self._handler(
                    Request(ControlReq, lambda r, a=addr: self._on_control(a, r)))
        self.requests[k.sim_req("info")] = self._on_info
        self.requests[k.sim_req("reset")] = lambda raw, key: self._reset(decode(raw, ResetReq, key=key))
        self.requests[k.sim_req("reset_task")] = self._on_reset_task
        self.requests[k.sim_req("stats")] = self._on_stats
        self.requests[k.sim_req("map")] = self._on_map
        # The ROS 2 bridge's counters, when a front-end runs one (``--ros2``), for server_stats.
        self.ros2_counters: Callable[[], dict[str, int]] = dict
        self._after_request: StepOut | None = None  # what a request asks the front-end to publish
        self._grant = b""  # the attachment of the request being answered

    # ---- the clock ---------------------------------------------------------------------------

    @property
    def period_s(self) -> float:
        """[s] time per step (the world's control period, or the drivers' data period)."""
        return self.host.period_s

    @property
    def devices(self) -> list[DeviceAddr]:
        """Every hosted device."""
        return self.host.devices

    def start(self) -> StepOut:
        """The first sample, taken when a front-end opens (a world that cannot sample fails
        here, before anyone is told the server is ready). Every front-end takes it, because
        sampling draws the sensors' noise: a run is the same whichever front-end serves it."""
        return self.sample()

    def sample(self, step_id: int = 0, t0: float | None = None) -> StepOut:
        """Every device's data now, as a step to publish (the world does not move)."""
        host = self.host
        time_s, seq = host.time_s, host.seq  # read once: every step reads it here
        bodies, tasks, faults = host.sample(time_s, seq), host.task_bodies(), host.faults()
        if t0 is not None:
            self.stats.step_engine_s += time.perf_counter() - t0
        return StepOut(time_s, seq, step_id, bodies, tasks, self.control.wire, faults=faults)

    def expire_silent_holders(self) -> None:
        """End the control of holders that used their grant for nothing in the hold timeout
        (a departed client whose token a stranger keeps alive), stopping their bases."""
        for addr, holder in self.control.stale():
            self.control.release_device(addr)
            self.stop_base(addr, f"its controller {self.control.describe(holder)} sent nothing with its grant"
                                 f" for {self.control.hold_timeout_s:g} s")
            self.host.release_control(addr)

    def _advance(self, step_id: int) -> StepOut:
        t0 = time.perf_counter()
        if self.control.holders and self.control.hold_timeout_s:  # (an in-process core has none)
            self.expire_silent_holders()
        for addr in self.watchdog.expired():
            self.stop_base(addr, f"no valid command for {self.watchdog.timeout_s:g} s")
            holder = self.control.release_device(addr)  # the watchdog ends control too
            if holder is not None:
                self.host.release_control(addr)
                self.badlog.warning(f"{addr}: control of {self.control.describe(holder)} ended by the watchdog",
                                    kind="watchdog-release")
        self.host.step()
        out = self.sample(step_id, t0)
        out.advanced = True
        self.stats.step_busy_s += time.perf_counter() - t0
        self.stats.steps += 1
        return out

    def tick(self) -> StepOut:
        """A real-time step (the front-end's ticker says it is due)."""
        return self._advance(0)

    # ---- what clients send -------------------------------------------------------------------

    def step(self, payload: bytes, grant: bytes) -> StepOut | None:
        """A lockstep StepReq carrying ``grant``: apply its commands, advance one period.

        Returns the step to publish (a refused step comes back with ``refused`` set and the
        world as it was), or None if the payload is not a StepReq (counted) or this server
        runs in real time (counted, logged).
        """
        if not self.lockstep:
            self.stats.ignored_steps += 1
            self.badlog.warning("step request ignored: this server runs in real time")
            return None
        try:
            req = decode(payload, StepReq, key=self.keys.sim_step)
        except DecodeError as exc:
            self.bad(exc)
            return None
        return self.step_commands(req.step_id, req.commands, grant)

    def step_commands(self, step_id: int, commands: dict[str, bytes | BaseModel], grant: bytes) -> StepOut:
        """A decoded step request: ``commands`` (device path -> cmd payload, or a command
        message from a client in this process) then one period. Only a client holding
        control steps a lockstep world: a step without a holder's grant is refused."""
        if not self.control.step_allowed(grant):
            return self._refuse_step(step_id)
        for path, payload in commands.items():
            target = self._cmd_paths.get(path)
            if target is None:
                self.stats.bad_commands += 1
                known = ", ".join(self._cmd_paths) or "none"
                self.badlog.warning(
                    f"step request on '{self.keys.sim_step}': command for {path!r} refused:"
                    f" no such device takes commands (these do: {known})"
                )
                continue
            self.command(target, payload, grant)
        return self._advance(step_id)

    def _refuse_step(self, step_id: int) -> StepOut:
        """A refused step: a frame that says why, with no data; the world does not move."""
        held = self.control.first_holder()
        if held is not None:
            why = (f"step refused: control of {held[0]} is held by {self.control.describe(held[1])};"
                   " only the client holding control may step a lockstep world")
        else:
            why = ("step refused: no client holds control; a lockstep world is stepped by the client that"
                   " holds control (take it first)")
        self.badlog.warning(f"step request without a holder's grant refused: {why}", kind="step-refused")
        host = self.host
        return StepOut(host.time_s, host.seq, step_id, {}, host.task_bodies(), self.control.wire, refused=why)

    def command(self, target: CmdTarget, payload: bytes | BaseModel, grant: bytes = b"") -> bool:
        """A command for ``target`` carrying ``grant``: validated, checked against control
        (only the holder's grant is accepted), applied. Returns whether it was applied (a
        refusal is counted and logged).

        ``payload`` is wire bytes, or, from a client in this process, the command message
        itself (validated when it was made: only its type is checked here).
        """
        addr, key = target.addr, target.key
        try:
            if isinstance(payload, BaseModel):
                if type(payload) is not target.type:
                    raise DecodeError(key, f"expected message type '{message_name(target.type)}',"
                                           f" got {type(payload).__name__}", kind="message type")
                cmd = payload
            else:
                cmd = decode(payload, target.type, key=key)
        except DecodeError as exc:
            self.bad(exc)
            return False
        if not self.control.command_allowed(addr, grant):
            holder = self.control.holder_of(addr)
            why = (f"control is held by {self.control.describe(holder)}" if holder is not None
                   else "nobody holds control (a client takes it with req/control first)")
            self.badlog.warning(f"command on '{key}' without the holder's grant refused: {why}",
                                kind="control-refused")
            return False
        try:
            self.host.command(addr, cmd)
        except (ValueError, KeyError) as exc:
            self.stats.bad_commands += 1
            self.badlog.warning(f"command on '{key}' refused: {exc}")
            return False
        self.stats.commands += 1
        if addr.interface is Interface.POSITION2D:
            self.watchdog.commanded(addr, cmd.state is not MotorState.OFF and (cmd.vx != 0.0 or cmd.vy != 0.0
                                                                                or cmd.va != 0.0))
        return True

    def bad(self, exc: DecodeError) -> None:
        """Count and log (rate-limited, per key and kind) a payload that did not decode."""
        self.stats.decode_errors += 1
        self.badlog.warning(str(exc), kind=f"{exc.key}: {exc.kind}")  # e.g. one key's NaN speeds

    def stop_base(self, addr: DeviceAddr, why: str, *, routine: bool = False) -> None:
        """Stop one base now (watchdog, its controller left); a failing driver is logged.

        ``routine``: the stop a release asks for, logged at info level (a warning otherwise).
        """
        try:
            self.host.command(addr, STOP)
        except Exception as exc:
            log.warning("stopping %s (%s): %s", addr, why, exc)
            return
        self.watchdog.forget(addr)
        if routine:
            log.info("%s stopped: %s", addr, why)
        else:
            self.badlog.warning(f"{addr} stopped: {why}", kind="watchdog")

    # ---- clients arriving and leaving ---------------------------------------------------------

    def client_up(self, client: str, label: str) -> None:
        """A client announced itself (its liveliness token appeared)."""
        self.control.client_up(client, label)

    def client_down(self, client: str, label: str = "") -> None:
        """A client left (its token went): it loses control, and the bases it held stop now."""
        for addr in self.control.client_down(client):
            self.stop_base(addr, f"its controller {label or '?'} (client {client}) disconnected")
            self.host.release_control(addr)  # a real base's motors go off

    def client_event(self, up: bool, token_key: str) -> None:
        """A client token ``<prefix>/@client/<id>/<label>`` came (``up``) or went."""
        parts = token_key.split("/")
        if len(parts) < 2:
            return
        client, label = parts[-2], parts[-1]
        if up:
            self.client_up(client, label)
        else:
            self.client_down(client, label)

    # ---- requests ----------------------------------------------------------------------------

    def request(self, key: str, raw: bytes, grant: bytes = b"") -> tuple[bytes, StepOut | None]:
        """Answer the request on ``key`` (``grant``: its attachment): (reply payload, a step to
        publish before the reply).

        A reset publishes the rebuilt world's step-0 data before its Ack, so a client that
        has the Ack has that frame. A request that changes a held device (motor power,
        odometry) or the world (reset, reset_task) while another client holds control is
        refused. Every failure is an Ack(ok=False) naming it; nothing raises.
        """
        handler = self.requests.get(key)
        self._after_request = None
        self._grant = grant
        try:
            if handler is None:
                raise LookupError(f"no request '{key}' here")
            if key in self._guarded and (why := self.control.may_change(self._guarded[key], grant)):
                raise PermissionError(why)
            reply: BaseModel = handler(raw, key)
        except DecodeError as exc:
            self.bad(exc)
            reply = Ack(ok=False, error=str(exc))
        except Exception as exc:  # a driver's refusal goes back to the caller, not the log
            reply = Ack(ok=False, error=f"{key}: {type(exc).__name__}: {exc}")
        self.stats.queries += 1
        out, self._after_request, self._grant = self._after_request, None, b""
        return encode(reply), out

    @staticmethod
    def _handler(req: Request) -> Handler:
        def run(raw: bytes, key: str) -> BaseModel:
            return req.handle(decode(raw, req.type, key=key))

        return run

    def world_info(self) -> WorldInfo:
        """What ``sim/req/info`` answers: the world (if any), its mode, robots, devices, task,
        and who holds control (public ids and labels, never grants)."""
        info = self.host.world_info(mode=TimeMode.LOCKSTEP if self.lockstep else TimeMode.REALTIME, speed=self.speed)
        table = self.control
        return info.model_copy(update={
            "control": dict(table.wire),
            "control_labels": {c: table.labels.get(c, "") for c in set(table.wire.values())},
            "faults": self.host.faults()})

    def server_stats(self) -> ServerStats:
        """What ``sim/req/stats`` answers: the counters, the control table and the watchdog."""
        table = self.control
        return ServerStats(
            **dataclasses.asdict(self.stats), refused_commands=dict(table.refused),
            refused_steps=table.refused_steps, watchdog_stops=self.watchdog.stops,
            cmd_timeout_s=self.watchdog.timeout_s, refused_requests=table.refused_requests,
            refused_takes=table.refused_takes, ros2=self.ros2_counters())

    def _on_control(self, addr: DeviceAddr, req: ControlReq) -> ControlState:
        table = self.control
        if req.take:
            self.expire_silent_holders()  # a lockstep world nobody steps has no _advance to do it
            got = table.take(addr, req.client, req.proof)
            ok, grant, why = got.granted, got.grant, got.why
        else:
            held = table.holder_of(addr) is not None
            ok, grant = table.release(addr, self._grant), ""
            why = "" if ok else f"a release must carry the holder's grant; {table.describe(table.holder_of(addr))} holds it"
            if ok and held:
                self.stop_base(addr, "its controller released control", routine=True)
                self.host.release_control(addr)  # a real base's motors go off
        if why:
            self.badlog.warning(f"{addr}: control {'take' if req.take else 'release'} refused: {why}",
                                kind="control-request")
        holder = table.holder_of(addr)
        return ControlState(
            device=str(addr), granted=ok, holder=holder,
            holder_label=table.labels.get(holder, "") if holder is not None else "", seq=self.host.seq,
            grant=grant, why=why,
        )

    def _on_stats(self, raw: bytes, key: str) -> ServerStats:
        decode(raw, StatsReq, key=key)
        return self.server_stats()

    def _on_info(self, raw: bytes, key: str) -> WorldInfo:
        decode(raw, InfoReq, key=key)  # the request carries nothing, but must be one
        return self.world_info()

    def _on_map(self, raw: bytes, key: str) -> WorldMap:
        decode(raw, MapReq, key=key)
        return self.host.world_map()

    def _reset(self, req: ResetReq) -> Ack:
        host = self.host
        seed = (host.world.seed if host.world is not None else 0) if req.seed is None else req.seed
        try:
            host.reset(seed)
        except Exception as exc:  # the world is as it was: say so and carry on
            return Ack(ok=False, error=f"reset with seed {seed}: {exc}")
        self.watchdog.clear()  # the rebuilt robots stand still
        self._after_request = self.sample()  # seq 0 data and tick go out before the Ack
        if self.schedule is not None:
            self.schedule.restart()
        return Ack()

    def _on_reset_task(self, raw: bytes, key: str) -> WorldInfo:
        """Start the task over where the robots stand; the reply is the info after it (its
        ``seq`` is the last step with the old task state: later frames carry the new one)."""
        decode(raw, ResetTaskReq, key=key)
        self.host.reset_task()
        return self.world_info()

    # ---- closing -----------------------------------------------------------------------------

    def close(self) -> None:
        """Stop the robots and close the drivers (once; a failing driver does not block it)."""
        if self._closed:
            return
        self._closed = True
        try:
            self.host.close()  # stops every base first
        finally:
            self.badlog.flush()  # what the rate limit held back, per kind, is not lost

    def __repr__(self) -> str:
        return f"DeviceServer({self.host!r}, {'lockstep' if self.lockstep else f'real time x{self.speed:g}'})"

