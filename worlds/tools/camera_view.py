"""What a robot's camera sees from a pose in a world: its blobs and the image as text.

    python worlds/tools/camera_view.py WORLD X_M Y_M YAW_DEG [--seed N] [--rows-every 3]

For checking markers while designing a world (e.g. that a one-sided door sign is blue from
the front and wall-grey from behind). The robot is the platform the world is scaled for;
the image is rendered by the simulated driver exactly as in a trial. In the text image
'B' is the target colour, '#' anything else (walls, obstacles, back panels), '.' floor or sky.
"""

from __future__ import annotations

import argparse
import dataclasses
import math

import numpy as np

from ais.drivers.base import messages
from ais.drivers.description import resolve_robot
from ais.proto.common import Interface
from ais.drivers.sim.engine import Engine, RobotSlot
from ais.drivers.sim.layout_builder import build_layout
from ais.drivers.sim.world_schema import load_world


def _rgb(color: int) -> np.ndarray:
    return np.array([(color >> 16) & 255, (color >> 8) & 255, color & 255])


def view(world_name: str, pose: tuple[float, float, float], seed: int = 0):
    """(blobfinder data, (H, W, 3) image, layout) for the camera at pose (x m, y m, yaw rad)."""
    world = load_world(world_name)
    lay = build_layout(world, seed)
    eng = Engine(dataclasses.replace(lay, starts=[pose]), [RobotSlot("r", resolve_robot(world.robot))], seed=seed)
    try:
        data = next(v for k, v in messages(eng.sample()).items() if k.interface == Interface.BLOBFINDER)
        image = np.array(eng.robots["r"].camera_image)
    finally:
        eng.close()
    return data, image, lay


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("world")
    ap.add_argument("x_m", type=float)
    ap.add_argument("y_m", type=float)
    ap.add_argument("yaw_deg", type=float)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--rows-every", type=int, default=3)
    args = ap.parse_args()
    data, img, lay = view(args.world, (args.x_m, args.y_m, math.radians(args.yaw_deg)), args.seed)
    for b in data.blobs:
        mark = "  <- target colour" if b.color == lay.target_rgb else ""
        print(f"blob colour {b.color:#08x} area {b.area} px centroid x {b.x} (of {data.width}) range {b.range:.2f} m{mark}")
    is_target = np.all(np.abs(img.astype(int) - _rgb(lay.target_rgb)) <= 60, axis=2)
    background = np.all(img == _rgb(lay.floor_rgb), axis=2) | np.all(img == _rgb(lay.sky_rgb), axis=2)
    for row in range(0, img.shape[0], max(1, args.rows_every)):
        print("".join("B" if is_target[row, c] else "." if background[row, c] else "#" for c in range(img.shape[1])))

if __name__ == "__main__":
    main()
