"""Draw a world's layout as a PNG: walls, obstacles (darker when they hide what is behind them
from the camera), markers, block, finish zone and the start poses of several seeds.

    python worlds/tools/draw_map.py WORLD OUT.png [--seeds 0 1 2 ...] [--px-per-m 60]

For designing worlds; the layout of the first seed is drawn, the starts of all of them.
"""

from __future__ import annotations

import argparse
import math

import cv2
import numpy as np

from ais.drivers.sim.layout import SEG_BLOCK, SEG_MARKER, SEG_OBSTACLE
from ais.drivers.sim.layout_builder import build_layout
from ais.drivers.sim.world_schema import load_world

CAMERA_M = 0.30  # the Pioneer's camera mount height: faces above it hide what is behind


def draw(world_name: str, seeds: list[int], px_per_m: float = 60.0) -> np.ndarray:
    """The BGR image of the world's layout for seeds[0] with every seed's starts."""
    world = load_world(world_name)
    lay = build_layout(world, seeds[0])
    W, H = lay.size_m
    img = np.full((int(H * px_per_m) + 1, int(W * px_per_m) + 1, 3), 255, np.uint8)

    def pt(x: float, y: float) -> tuple[int, int]:
        return int(round(x * px_per_m)), int(round((H - y) * px_per_m))

    if lay.zone is not None:
        x0, y0, x1, y1 = lay.zone
        cv2.rectangle(img, pt(x0, y1), pt(x1, y0), (200, 255, 200), -1)
    for seg, kind, rgb, z in zip(lay.segments, lay.kinds, lay.rgb, lay.z_m):
        a, b = pt(seg[0], seg[1]), pt(seg[2], seg[3])
        if kind == SEG_MARKER:
            colour = (int(rgb[2]), int(rgb[1]), int(rgb[0]))
            if tuple(int(v) for v in rgb) != ((lay.target_rgb >> 16) & 255, (lay.target_rgb >> 8) & 255,
                                                lay.target_rgb & 255):
                continue
            cv2.line(img, a, b, colour, 4)
        elif kind == SEG_BLOCK:
            cv2.line(img, a, b, (0, 0, 255), 3)
        else:
            grey = 0 if z[1] > CAMERA_M else 150
            cv2.line(img, a, b, (grey, grey, grey), 2 if kind != SEG_OBSTACLE else 2)
    for s in seeds:
        for k, (x, y, yaw) in enumerate(build_layout(world, s).starts[:1]):
            c = pt(x, y)
            cv2.circle(img, c, 4, (255, 0, 0), -1)
            cv2.line(img, c, pt(x + 0.4 * math.cos(yaw), y + 0.4 * math.sin(yaw)), (255, 0, 0), 1)
    return img


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("world")
    ap.add_argument("out")
    ap.add_argument("--seeds", type=int, nargs="+", default=list(range(10)))
    ap.add_argument("--px-per-m", type=float, default=60.0)
    a = ap.parse_args()
    cv2.imwrite(a.out, draw(a.world, a.seeds, a.px_per_m))


if __name__ == "__main__":
    main()
