"""A concrete world layout: the geometry and task of one world after its seed is applied.

This is the contract between the world files (``layout_builder.py`` builds a Layout from a
validated WorldFile and a seed) and the engine (which builds pymunk shapes and the sensing
scene from it). Plain numpy arrays, world frame, SI units.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


from ais.drivers.sim.scene import SEG_BLOCK, SEG_MARKER, SEG_OBSTACLE, SEG_WALL  # the one definition

__all__ = ["SEG_BLOCK", "SEG_MARKER", "SEG_OBSTACLE", "SEG_WALL", "Layout"]


@dataclass
class Layout:
    """Geometry of a world as segments with colour and height, plus its task.

    segments: (N, 4) float64 x1, y1, x2, y2 [m]
    kinds:    (N,) int8, one of SEG_* above
    rgb:      (N, 3) uint8 colour seen by the camera
    z_m:      (N, 2) float64 bottom and top height [m] of the segment's face
    """

    name: str
    size_m: tuple[float, float]
    segments: np.ndarray
    kinds: np.ndarray
    rgb: np.ndarray
    z_m: np.ndarray
    starts: list[tuple[float, float, float]]  # x [m], y [m], yaw [rad], one per robot slot
    task_kind: str  # "reach_zone" | "reach_block"
    task_description: str
    time_limit_s: float
    target_rgb: int  # 0xRRGGBB the controller tracks
    zone: tuple[float, float, float, float] | None = None  # xmin, ymin, xmax, ymax [m]
    block_center: tuple[float, float] | None = None  # [m]
    block_reach_m: float = 0.0  # reach_block: done when the body is this close to the block
    route_m: list[tuple[float, float]] = field(default_factory=list)  # start -> doors -> goal [m]
    floor_rgb: int = 0x606060
    sky_rgb: int = 0xD0D0D0
    range_noise_scale: float = 1.0  # multiplies every ranger's noise (W4: noisier sonar)
    wheel_slip: float = 0.0  # fraction: sd of the multiplicative noise on each wheel speed
    meta: dict[str, object] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = len(self.segments)
        assert self.segments.shape == (n, 4)
        assert self.kinds.shape == (n,) and self.rgb.shape == (n, 3) and self.z_m.shape == (n, 2)
        assert self.task_kind in ("reach_zone", "reach_block")
        assert self.task_kind != "reach_zone" or self.zone is not None
        assert self.task_kind != "reach_block" or self.block_center is not None

    @property
    def solid(self) -> np.ndarray:
        """Mask of segments that bodies collide with."""
        return self.kinds != SEG_MARKER
