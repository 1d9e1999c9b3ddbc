"""Range-sensor models: Stage's sonar cone and Webots' IR lookup table.

Every ray of every array of a robot is cast, and every sensor's model applied, in one
kernel call (``raycast.cast_rangers``); each array then puts its slice in its message body.

sonar_cone: ``rays`` rays spread evenly across the cone, range = nearest hit; Stage's noise:
  sd = (range_const_m + range_proportional * range) * range_noise_scale, and N(0, angular)
  added to each ray's direction, or MobileSim's uniform error in +-range_uniform_m (times
  the same scale); clipped to [min_range_m, max_range_m]; no echo reads max_range_m.
ir_table: rays across the aperture, distance = nearest hit (capped at max_range_m);
  raw = lookup table interpolated linearly at the distance (its last row beyond the table),
  plus N(0, noise_frac * raw) with noise_frac interpolated too; raw clipped to
  [0, the table's highest raw]. ``ranges`` reports the distance clipped to max_range_m.
"""

from __future__ import annotations

import math

import numpy as np

from ais.drivers.base import Data
from ais.drivers.description import RangerSpec
from ais.drivers.sim import raycast as rc
from ais.proto.bodies import body_maker
from ais.proto.codec import Body
from ais.proto.common import DeviceAddr, Interface, Pose2d
from ais.proto.ir import IrData
from ais.proto.ranger import RangerGeom
from ais.proto.sonar import SonarData


_NOISE_BATCH = 32  # samples of standard normals drawn per rng call
_SONAR, _IR = body_maker(SonarData), body_maker(IrData)


def _ray_angles(fov: float, n: int) -> np.ndarray:
    if n == 1:
        return np.zeros(1)
    return np.linspace(-0.5 * fov, 0.5 * fov, n)


class RangerArray:
    """One sonar or IR device: its rays, its per-sensor model parameters and its geometry."""

    def __init__(self, spec: RangerSpec, robot: str, *, noise_scale: float, first_sensor: int,
                 table_offset: int) -> None:
        self.spec = spec
        self.addr = DeviceAddr(robot=robot, interface=Interface(spec.interface), index=spec.index)
        n, k = spec.count, spec.rays
        poses = np.array(spec.poses_m_deg, dtype=np.float64)
        offs = _ray_angles(spec.fov_rad, k)
        rays = np.zeros((n * k, 6))
        rays[:, 0] = np.repeat(poses[:, 0], k)
        rays[:, 1] = np.repeat(poses[:, 1], k)
        rays[:, 2] = np.repeat(np.radians(poses[:, 2]), k) + np.tile(offs, n)
        params = np.zeros((n, rc.N_PARAMS))
        params[:, rc.P_MIN] = spec.min_range_m
        params[:, rc.P_MAX] = spec.max_range_m
        if spec.model == "sonar_cone":
            rays[:, 3] = spec.max_range_m
            rays[:, 5] = math.radians(spec.noise.angular_deg)
            params[:, rc.P_MODEL] = rc.MODEL_SONAR
            params[:, rc.P_CONST] = spec.noise.range_const_m * noise_scale
            params[:, rc.P_PROP] = spec.noise.range_proportional * noise_scale
            params[:, rc.P_UNI] = spec.noise.range_uniform_m * noise_scale
            self.table = np.zeros((0, 3))
        else:
            tab = spec.lookup or []
            self.table = np.array([(p.distance_m, p.raw, p.noise_frac) for p in tab], dtype=np.float64)
            # Beyond the last row the sensor reads that row: rays need not reach further.
            rays[:, 3] = max(spec.max_range_m, tab[-1].distance_m)
            params[:, rc.P_MODEL] = rc.MODEL_IR
            params[:, rc.P_TAB0] = table_offset
            params[:, rc.P_TABN] = len(tab)
        rays[:, 4] = first_sensor + np.repeat(np.arange(n), k)
        self.rays = rays
        self.params = params
        self.lo = first_sensor
        self.hi = first_sensor + n
        self.is_sonar = spec.model == "sonar_cone"
        self.geom = RangerGeom(
            poses=[Pose2d(x=p[0], y=p[1], yaw=math.radians(p[2])) for p in spec.poses_m_deg],
            min_range_m=spec.min_range_m,
            max_range_m=spec.max_range_m,
            fov_rad=spec.fov_rad,
        )


class RangerSet:
    """All range arrays of a robot, cast and modelled in one kernel call."""

    def __init__(self, specs: list[RangerSpec], robot: str, *, noise_scale: float, skin_m: float = 0.0) -> None:
        self.skin_m = float(skin_m)
        self.arrays: list[RangerArray] = []
        sensor0 = table0 = 0
        for spec in specs:
            arr = RangerArray(spec, robot, noise_scale=noise_scale, first_sensor=sensor0, table_offset=table0)
            self.arrays.append(arr)
            sensor0 += spec.count
            table0 += len(arr.table)
        self.n_sensors = sensor0
        self.rays = np.concatenate([a.rays for a in self.arrays]) if self.arrays else np.zeros((0, 6))
        self.n_rays = len(self.rays)
        self.params = np.concatenate([a.params for a in self.arrays]) if self.arrays else np.zeros((0, rc.N_PARAMS))
        tables = [a.table for a in self.arrays if len(a.table)]
        self.table = np.concatenate(tables) if tables else np.zeros((1, 3))
        self._n_noise = self.n_rays + self.n_sensors
        self.ranges = np.zeros(self.n_sensors)
        self.raw = np.zeros(self.n_sensors)
        self._work = np.zeros((5, self.n_rays))
        self._noise = np.zeros((0, self._n_noise))
        self._noise_i = 0

    def sample(self, pose: np.ndarray, scene, rng: np.random.Generator, owner: int,
               stamp: Body) -> dict[DeviceAddr, Data]:
        """Cast, apply the sensor models, and give one SonarData or IrData body per array."""
        if not self.arrays:
            return {}
        # Normals are drawn for many samples at a time (one rng call instead of one per
        # sample); the stream, and so every reading, is the same as drawing one at a time.
        if self._noise_i >= len(self._noise):
            self._noise = rng.standard_normal((_NOISE_BATCH, self._n_noise))
            self._noise_i = 0
        noise = self._noise[self._noise_i]
        self._noise_i += 1
        rc.cast_rangers(pose, self.rays, noise, scene.seg, scene.n_total, float(owner), self.skin_m,
                        self.params, self.table, self.ranges, self.raw, self._work)
        ranges = self.ranges.tolist()
        out: dict[DeviceAddr, Data] = {}
        for a in self.arrays:
            if a.is_sonar:
                out[a.addr] = (SonarData, _SONAR(stamp=stamp, ranges=ranges[a.lo:a.hi]))
            else:
                out[a.addr] = (IrData, _IR(stamp=stamp, ranges=ranges[a.lo:a.hi], raw=self.raw[a.lo:a.hi].tolist()))
        return out
