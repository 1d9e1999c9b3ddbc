"""Engine speed: simulated seconds per wall second (x real time), run by hand.

    python bench/perf/engine.py [--sim-s 600] [--physics-dt 0.025] [--quick] [--json [FILE]]

Case 1: one Pioneer (16 sonars, 80 x 60 camera + blobfinder) in W2 at a 0.1 s control period,
driving a simple sonar wander. Case 2: the e-puck (8 IR, 52 x 39 camera) in the e-puck maze
E, IR wander. For each: engine.step() + engine.sample() together (the data as aisd packs
it; the wander reads the validated models outside the timing), and a breakdown over the
same trajectory (physics = engine.step(), rangers, camera runs and run blobs (the
blobfinder's sample: camera_runs, no image), odometry message). Beside it, at the same
poses, the image path the sample replaced: render the image, then the OpenCV blobfinder
on it (what real cameras still run), and the ratio of the two (the blobs are the same).
Reported over the whole run and from the median step (robust to other load on the
machine). Target: >= 2000x real time for step + sample. ``--quick``: 2 simulated s per case.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from ais.drivers.base import messages
from ais.drivers.description import resolve_robot
from ais.proto.bodies import body_maker
from ais.proto.codec import pack
from ais.proto.common import Interface
from ais.proto.position2d import Position2dCmd, Position2dData
from ais.drivers.sim.engine import DEFAULT_PHYSICS_DT_S, Engine, RobotSlot
from ais.drivers.sim.layout import Layout
from ais.drivers.sim.layout_builder import build_layout
from ais.drivers.sim.world_schema import load_world
from harness import Record, add_options, apply_quick


def load_layout(name: str) -> tuple[Layout, str]:
    """The built-in world ``name``'s layout with seed 1."""
    lay = build_layout(load_world(name), 1)
    return lay, f"worlds/{name}.toml ({len(lay.segments)} segments)"


position2d_body = body_maker(Position2dData)
# The breakdown's parts: the sample's own, then the image path it replaced (beside it).
NAMES = ["physics", "rangers", "camera runs", "run blobs", "odometry msg", "camera render", "blobfinder"]


def wander(data, robot: str) -> Position2dCmd:
    """Turn away from the nearer side when something is close ahead, back off when very close."""
    for addr, msg in data.items():
        if addr.robot != robot:
            continue
        if addr.interface == Interface.SONAR:
            r = msg.ranges
            left, right, front = min(r[0:3]), min(r[5:8]), min(r[2:6])
            turn = -0.8 if left < right else 0.8
            if front < 0.35:
                return Position2dCmd(vx=-0.1, va=turn)
            if front < 0.8:
                return Position2dCmd(vx=0.0, va=turn)
            return Position2dCmd(vx=0.4, va=0.2 * (left - right))
        if addr.interface == Interface.IR:
            raw = msg.raw
            right, left, front = max(raw[0:3]), max(raw[5:8]), max(raw[0], raw[7], raw[1], raw[6])
            turn = -3.0 if left > right else 3.0
            if front > 1000:
                return Position2dCmd(vx=-0.03, va=turn)
            if front > 300:
                return Position2dCmd(vx=0.0, va=turn)
            return Position2dCmd(vx=0.12, va=0.0)
    return Position2dCmd(vx=0.0, va=0.0)


def run(platform: str, layout: Layout, sim_s: float, physics_dt: float) -> dict[str, float]:
    """Time step + sample over sim_s, then the breakdown over the same trajectory."""
    desc = resolve_robot(platform)
    steps = int(round(sim_s / 0.1))
    out: dict[str, float] = {}

    # (a) step + sample together
    eng = Engine(layout, [RobotSlot("r", desc)], seed=7, physics_dt_s=physics_dt)
    for _ in range(20):  # warm up (numba cache load)
        eng.step()
        eng.command("r", wander(messages(eng.sample()), "r"))
    per_step = np.zeros(steps)
    cmds = []
    pc = time.perf_counter
    for k in range(steps):
        t0 = pc()
        eng.step()
        data = eng.sample()  # what aisd packs onto the wire
        per_step[k] = pc() - t0
        cmd = wander(messages(data), "r")  # the controller's models, validated from those bodies
        cmds.append(cmd)
        eng.command("r", cmd)
    out["step+sample"] = float(per_step.sum())
    out["step+sample median"] = float(np.median(per_step)) * steps
    out["contacts"] = eng.task_states()["r"].contacts
    out["distance"] = eng.task_states()["r"].distance_m
    eng.close()

    # (b) breakdown, replaying the same commands
    eng = Engine(layout, [RobotSlot("r", desc)], seed=7, physics_dt_s=physics_dt)
    for _ in range(20):
        eng.step()
        eng.command("r", wander(messages(eng.sample()), "r"))
    r = eng.robots["r"]
    cam = r.camera
    times = np.zeros((steps, len(NAMES)))
    for k in range(steps):
        t0 = pc()
        eng.step()
        t1 = pc()
        stamp = {"time_s": eng.time_s, "seq": eng.seq}
        pose = np.array(r.body.true_pose())
        t2 = pc()
        r.rangers.sample(pose, eng.scene, r._sense_rng, r.owner, stamp)
        t3 = pc()
        # the sample's path and the image path, in turn first (neither gets the warm caches)
        for path in ((0, 1) if k % 2 else (1, 0)):
            if path == 0:
                ta = pc()
                cam.runs(pose, eng.scene, r.owner)
                tb = pc()
                new = cam.run_blob_bodies()
                tc = pc()
                times[k, 2:4] = (tb - ta, tc - tb)
            else:
                ta = pc()
                img = cam.render(pose, eng.scene, r.owner)
                tb = pc()
                old = cam.finder.find_bodies(img, cam.depth)
                tc = pc()
                times[k, 5:7] = (tb - ta, tc - tb)
        if new != old:
            raise SystemExit(f"step {k}: the run blobs {new} differ from the image's {old}")
        t4 = pc()
        b = r.body
        pack(Position2dData, position2d_body(stamp=stamp, px=b.odom_x, py=b.odom_y, pa=b.odom_a, vx=b.enc_v,
                                             va=b.enc_w, stall=b.stall))
        t5 = pc()
        times[k, [0, 1, 4]] = (t1 - t0, t3 - t2, t5 - t4)
        eng.command("r", cmds[k])
    eng.close()
    for j, name in enumerate(NAMES):
        out[name] = float(np.median(times[:, j])) * steps
    # medians of the per-step sums: the two paths side by side
    out["sample path"] = float(np.median(times[:, 2] + times[:, 3])) * steps
    out["image path"] = float(np.median(times[:, 5] + times[:, 6])) * steps
    return out


def report(title: str, res: dict[str, float], sim_s: float) -> None:
    steps = sim_s / 0.1
    print(f"\n{title}")
    print(f"  step+sample, whole run: {sim_s / res['step+sample']:6.0f} x real time "
          f"({res['step+sample'] / steps * 1e6:6.1f} us per 0.1 s step)")
    print(f"  wander: {res['distance']:.0f} m driven, {int(res['contacts'])} contacts")
    print(f"  step+sample, median step: {sim_s / res['step+sample median']:6.0f} x real time "
          f"({res['step+sample median'] / steps * 1e6:6.1f} us per step)")
    print("  breakdown (median per step):")
    for k in NAMES[:5]:
        print(f"    {k:14s} {res[k] / steps * 1e6:6.1f} us/step  ({sim_s / res[k]:9.0f} x)")
    new, old = res["sample path"], res["image path"]
    print("  camera + blobfinder at the same poses, the same blobs (median per step):")
    print(f"    sample path: camera runs + run blobs           {new / steps * 1e6:6.1f} us/step")
    print(f"    image path: camera render + OpenCV blobfinder  {old / steps * 1e6:6.1f} us/step "
          f"(render {res['camera render'] / steps * 1e6:.1f}, blobfinder {res['blobfinder'] / steps * 1e6:.1f})")
    print(f"    image path / sample path                       {old / new:6.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sim-s", type=float, default=600.0, help="simulated seconds per case")
    ap.add_argument("--physics-dt", type=float, default=DEFAULT_PHYSICS_DT_S, help="physics step [s]")
    add_options(ap)
    args = apply_quick(ap.parse_args(), sim_s=2.0)
    rec = Record(__file__, args)
    print(f"period 0.1 s, physics step {args.physics_dt} s, {args.sim_s:.0f} simulated s per case, "
          f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs (the median resists other load)")
    lay, src = load_layout("W2")
    pioneer = run("pioneer", lay, args.sim_s, args.physics_dt)
    report(f"Pioneer, 16 sonars + camera/blobfinder, {src}", pioneer, args.sim_s)
    rec.results["pioneer"] = {"layout": src, "x_real_time": args.sim_s / pioneer["step+sample"], "seconds": pioneer}
    lay, src = load_layout("E")
    epuck = run("epuck", lay, args.sim_s, args.physics_dt)
    report(f"e-puck, 8 IR + camera/blobfinder, {src}", epuck, args.sim_s)
    rec.results["epuck"] = {"layout": src, "x_real_time": args.sim_s / epuck["step+sample"], "seconds": epuck}
    rec.finish(args.json)


if __name__ == "__main__":
    main()
