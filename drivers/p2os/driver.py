"""The ``p2os`` driver: a real Pioneer (P2OS/ARCOS firmware) hosted by aisd with no world.

Devices: position2d 0 (odometry from the SIPs, velocity commands as VEL and RVEL), sonar 0
(the 16 ranges with the description's transducer poses) and, with ``camera``, the
description's blobfinder fed by an OpenCV source through the simulator's blobfinder code.

Options (``aisd serve --driver p2os`` passes them through): ``device`` (the serial port,
required), ``baud`` (forces one rate; without it the link probes 9600, 38400, 19200, 115200,
57600 as Player does), ``camera`` (device index, file or URL) and ``colors`` (colours file or
shipped name, default ``paper``; only with ``camera``). One robot per driver: a second Pioneer
needs its own port, i.e. its own server.

The motors are off after connecting; the position2d ``motor_power`` request switches them on
(Player's MOTOR_POWER semantics; ``aisc run`` and ``Position2dProxy.set_motor_enable`` send
it). A velocity command while they are off moves nothing. :meth:`P2OSRobot.release_control`
stops the base and switches them off again.

A link fault (no SIP for 2 s, a failed read or write) fails position2d and sonar: they are in
:meth:`faults`, commands and link requests raise :class:`~ais.drivers.base.DeviceFailed`, their
data is left out of the samples, and the link reconnects on its own thread.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import Any

from pydantic import BaseModel

from ais.drivers.base import Data, DeviceFailed, RobotSpec
from ais.drivers.hardware import HardwareRobot, SerialDriver, check_options
from ais.drivers.p2os.emulator import P2OSEmulator
from ais.drivers.p2os.link import P2OSError, P2OSLink
from ais.proto.blobfinder import BlobfinderData
from ais.proto.bodies import body_maker
from ais.proto.codec import Body
from ais.proto.common import DeviceAddr, Pose2d
from ais.proto.position2d import MotorState, Position2dCmd, Position2dData
from ais.proto.sonar import SonarData

log = logging.getLogger("ais.drivers.p2os")
DRIVER_NAME = "p2os"
SIP_PERIOD_S = 0.1  # ARCOS sends a SIP every 100 ms
_POSITION2D, _SONAR = body_maker(Position2dData), body_maker(SonarData)


class P2OSRobot(HardwareRobot):
    """One Pioneer on one serial port, with an optional camera."""

    driver_name = DRIVER_NAME
    ranger_interface = "sonar"
    data_period_s = SIP_PERIOD_S

    def __init__(self, spec: RobotSpec, options: Mapping[str, Any] | None,
                 link_options: Mapping[str, Any] | None = None) -> None:
        """Connect to the Pioneer on ``options['device']``; ``link_options`` are P2OSLink's
        timing keywords (tests: a shorter stall or retry)."""
        opts = check_options(DRIVER_NAME, options, {"device": str, "baud": int, "camera": str, "colors": str},
                             ("device",))
        sonar = self._describe(spec, opts)
        d = self.description
        self.link = P2OSLink(opts["device"], baud=opts.get("baud"), axle_m=d.drive.axle_m,
                             max_speed_mps=d.drive.max_speed_mps, max_yaw_rate_radps=d.drive.max_yaw_rate_radps,
                             sonar_count=sonar.count, sonar_min_m=sonar.min_range_m, sonar_max_m=sonar.max_range_m,
                             **{k: v for k, v in (link_options or {}).items()})
        self.link.connect()
        self._held_logged = False
        self._start_camera(opts)

    @property
    def sonar_addr(self) -> DeviceAddr:
        """The sonar array's address."""
        return self.ranger_addr

    def _failed(self) -> str | None:
        fault = self.link.fault
        return None if fault is None else f"{self.name}: {fault}"

    def _check(self, addr: DeviceAddr) -> None:
        reason = self._failed()
        if reason is not None:
            raise DeviceFailed(reason)

    def faults(self) -> dict[DeviceAddr, str]:
        """position2d and sonar while the serial link is down (the camera has its own source)."""
        reason = self._failed()
        return {} if reason is None else {self.pos_addr: reason, self.sonar_addr: reason}

    def command(self, addr: DeviceAddr, msg: BaseModel) -> None:
        """VEL and RVEL for the set-point (clamped) while the motors are on; a command whose
        state is OFF stops the base. Only the motor_power request switches the motors."""
        if addr != self.pos_addr or not isinstance(msg, Position2dCmd):
            raise ValueError(f"{addr} takes no command")
        self._check(addr)
        try:
            if msg.state is not MotorState.ON:
                self.link.stop()
            elif self.link.motors_wanted:
                self._held_logged = False
                self.link.set_speed(msg.vx, msg.va)
            elif not self._held_logged:
                self._held_logged = True
                log.warning("%s: the motors are off: velocity commands move nothing until a client enables"
                            " them (position2d motor_power request)", self.name)
        except P2OSError as exc:
            raise DeviceFailed(f"{self.name}: {exc}") from None

    def set_motor_power(self, on: bool) -> None:
        """ENABLE 1 or 0 (Player's MOTOR_POWER request); DeviceFailed while the link is down."""
        self._check(self.pos_addr)
        try:
            if not on:
                self.link.stop()
            self.link.set_motor_power(on)
        except P2OSError as exc:
            raise DeviceFailed(f"{self.name}: {exc}") from None
        log.info("%s: motors %s", self.name, "on" if on else "off")

    def release_control(self, addr: DeviceAddr) -> None:
        """STOP and ENABLE 0 when the controlling client lets go; never raises."""
        if addr != self.pos_addr:
            return
        self.link.motors_wanted = False  # also what a reconnect restores
        try:
            self.set_motor_power(False)
        except (DeviceFailed, P2OSError) as exc:
            log.warning("%s: releasing control: %s", self.name, exc)

    def set_odometry(self, pose: Pose2d) -> None:
        """Odometry reads ``pose`` from now on."""
        self.link.set_odometry(pose.x, pose.y, pose.yaw)

    def sample(self, stamp: Body) -> dict[DeviceAddr, Data]:
        """The newest SIP's odometry and sonar (left out while the link is down), and the
        newest frame's blobs."""
        out: dict[DeviceAddr, Data] = {}
        if self.link.fault is None:
            st = self.link.state
            out[self.pos_addr] = (Position2dData, _POSITION2D(stamp=stamp, px=st.x, py=st.y, pa=st.yaw, vx=st.vx,
                                                              va=st.va, stall=st.stall))
            out[self.sonar_addr] = (SonarData, _SONAR(stamp=stamp, ranges=st.sonar_m.tolist()))
        if self.camera is not None and self.blob_addr is not None:
            out[self.blob_addr] = (BlobfinderData, self.camera.blobfinder_body(stamp))
        return out


class P2OSDriver(SerialDriver):
    """Entry point ``p2os``: a Pioneer over its serial port, no world."""

    name = DRIVER_NAME
    robot_class = P2OSRobot
    emulator_class = P2OSEmulator
