"""The simulated driver's entry point (``sim``): opens a world with its simulated robots.

Robots: any robot description that lists the ``sim`` driver. World: a built-in name
(``aisd worlds``) or a world ``.toml`` file. Per-robot options (``RobotSpec.options``):
``body_rgb`` (0xRRGGBB the other robots' cameras see), ``stall_window_s``, ``friction``,
``image_hz``, ``image_width_px``, ``image_height_px`` (the camera device, see
``ais.drivers.sim.robot``). Driver options (``aisd serve --image-hz 10 --image-size 160x120``):
the camera ones, given to every robot that has a camera.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from ais.drivers.base import Driver, RobotSpec
from ais.drivers.description import RobotDescription
from ais.drivers.robot_backend import RobotBackend
from ais.drivers.sim.sim_world import SimWorld
from ais.drivers.sim.world_schema import builtin_worlds, load_world


IMAGE_OPTIONS = ("image_hz", "image_width_px", "image_height_px")


class SimDriver(Driver):
    """Entry point ``sim``: robots simulated in a pymunk world the driver owns."""

    name = "sim"
    owns_world = True

    def open(
        self,
        robots: Sequence[RobotSpec],
        *,
        world: str | None = None,
        seed: int = 0,
        options: Mapping[str, Any] | None = None,
    ) -> SimWorld:
        """The world ``world`` (name or file) built with ``seed``, with ``robots`` in it."""
        if world is None:
            raise ValueError("the sim driver needs a world: give --world (see 'aisd worlds')")
        opts = {k: v for k, v in dict(options or {}).items() if v is not None}
        unknown = sorted(set(opts) - set(IMAGE_OPTIONS))
        if unknown:
            raise ValueError(f"sim driver: unknown option(s) {', '.join(unknown)} (it takes {', '.join(IMAGE_OPTIONS)})")
        if opts:
            with_camera = [r for r in robots if r.description.camera is not None]
            if not with_camera:
                raise ValueError(f"sim driver: {', '.join(opts)} given, but no robot has a camera"
                                 f" ({', '.join(r.description.platform for r in robots)})")
            robots = [RobotSpec(r.name, r.description, {**opts, **r.options}) if r.description.camera is not None
                      else r for r in robots]
        return SimWorld(load_world(world), robots, seed=seed)

    def robot_backend(self, robot: RobotDescription, *, world: str, seed: int = 0) -> RobotBackend:
        """``robot`` alone in ``world`` (built with ``seed``), for an emulated firmware."""
        from ais.drivers.sim.emulator_backend import SimBackend

        return SimBackend(robot, world=world, seed=seed)

    def worlds(self) -> list[tuple[str, str]]:
        """The built-in worlds with their task kind and description."""
        out = []
        for name in builtin_worlds():
            try:
                wf = load_world(name)
            except ValueError as exc:
                out.append((name, f"(unreadable: {' '.join(str(exc).split())})"))
                continue
            out.append((name, f"{wf.task.kind:<11}  {wf.description}"))
        return out
