"""The camera interface end to end: a real aisd node (real Zenoh on 127.0.0.1) serving the sim
driver's rendered images, and a p2os robot (emulated firmware on a real pty) serving a video
file's frames, read through CameraProxy; the camera device exists only when images are asked for."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from netutil import hosting

from ais.client import BlobfinderProxy, CameraProxy, PlayerClient, Position2dProxy, UnknownDevice
from ais.client.bus import Bus
from ais.drivers.blobfinder import BlobFinder
from ais.drivers.description import resolve_robot
from ais.proto import decode
from ais.proto.sim import Frame
from ais.server.hosting import open_host

PIONEER = resolve_robot("pioneer")
WAIT_S = 10.0


def _sim_host(**image: object):
    return open_host(["pioneer"], world="B1", driver_options={"sim": image} if image else None)


def test_sim_camera_serves_the_image_the_blobfinder_sees_at_the_asked_rate() -> None:
    host = _sim_host(image_hz=5.0)  # period 0.1 s: an image every 2nd step
    with hosting(host, lockstep=True) as node, PlayerClient(node.endpoints[0], timeout_s=WAIT_S) as client:
        cam = CameraProxy(client, robot="pioneer")
        blobs = BlobfinderProxy(client, robot="pioneer")
        pos = Position2dProxy(client, robot="pioneer")
        assert cam.image.size == 0 and cam.width == 0  # before the first read, as Player's
        pos.set_speed(0.2, 0.3)
        seen = []
        for _ in range(7):
            client.read()
            seen.append(cam.stamp.seq if cam.stamp is not None else None)
            if cam.stamp is not None and cam.stamp.seq == client.seq:  # an image of this very step
                robot = host.world.engine.robots["pioneer"]  # lockstep: the world waits for us
                assert np.array_equal(cam.image, robot.camera_image)
        assert seen == [None, 2, 2, 4, 4, 6, 6]  # steps 1, 3, 5 carry no image: the last one stays
        assert (cam.width, cam.height, cam.format) == (80, 60, "rgb8") and cam.image.shape == (60, 80, 3)
        assert cam.data.fov == pytest.approx(PIONEER.camera.fov_rad)
        assert not cam.image.flags.writeable
        # The blobfinder device reports what a blobfinder finds in the camera's image.
        client.read()  # seq 8: an image and its blobs
        bf = PIONEER.camera.blobfinder
        mine = BlobFinder(bf.colors, min_area_px=bf.min_area_px).find(np.ascontiguousarray(cam.image))
        assert [(b.id, b.area, b.x, b.y) for b in mine] == [(b.id, b.area, b.x, b.y) for b in blobs.blobs]


def test_camera_size_is_an_option_and_a_saved_image_reads_back(tmp_path: Path) -> None:
    host = _sim_host(image_hz=10.0, image_width_px=160, image_height_px=120)
    with hosting(host, lockstep=True) as node, PlayerClient(node.endpoints[0], timeout_s=WAIT_S) as client:
        cam = CameraProxy(client, robot="pioneer")
        Position2dProxy(client, robot="pioneer").take_control()  # the holder steps a lockstep world
        client.read()
        assert cam.image.shape == (120, 160, 3)
        # Rendered anew at twice the size: the same view, four times the pixels.
        small = host.world.engine.robots["pioneer"].camera_image
        shrunk = cv2.resize(cam.image, (80, 60), interpolation=cv2.INTER_AREA)
        diff = np.abs(shrunk.astype(int) - small.astype(int))
        assert np.median(diff) == 0 and diff.mean() < 8, diff.mean()
        assert not np.array_equal(cam.image[::2, ::2], small)  # not the small image scaled up
        cam.save(str(tmp_path / "cam.png"))
        back = cv2.cvtColor(cv2.imread(str(tmp_path / "cam.png")), cv2.COLOR_BGR2RGB)
        assert np.array_equal(back, cam.image)


def test_without_an_image_rate_there_is_no_camera_device_and_frames_carry_no_image() -> None:
    with hosting(_sim_host(), lockstep=True) as node, PlayerClient(node.endpoints[0], timeout_s=WAIT_S) as client:
        with pytest.raises(UnknownDevice, match=r"robot 'pioneer' has no camera:0; its devices: .*blobfinder:0"):
            CameraProxy(client, robot="pioneer")
        BlobfinderProxy(client, robot="pioneer")
        Position2dProxy(client, robot="pioneer").take_control()
        with Bus.attach(client) as bus, bus.subscribe("sim/frame") as sub:
            client.read()
            sample = sub.recv(WAIT_S)
        frame = decode(sample.payload, Frame)
        assert "pioneer/blobfinder/0" in frame.data and not any("camera" in p for p in frame.data)
        assert len(sample.payload) < 4000  # the 14 400-byte image is not in it


def test_sim_refuses_bad_image_options_naming_them() -> None:
    with pytest.raises(ValueError, match=r"image_hz=-1.0 must be a finite number >= 0"):
        _sim_host(image_hz=-1.0)
    with pytest.raises(ValueError, match=r"unknown option\(s\) fps"):
        _sim_host(fps=3)
    with pytest.raises(ValueError, match=r"image_width_px=0 must be 1..4096"):
        _sim_host(image_hz=1.0, image_width_px=0, image_height_px=10)


def test_aisd_serve_image_size_without_rate_is_an_error() -> None:
    out = subprocess.run([sys.executable, "-m", "ais.server", "serve", "--image-size", "160x120"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert "--image-size: give --image-hz too" in out.stderr
    out = subprocess.run([sys.executable, "-m", "ais.server", "serve", "--image-hz", "2", "--image-size", "big"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "--image-size 'big': give width x height" in out.stderr


def _video(path: Path, frames: int = 20) -> None:
    """640 x 480 frames, each a solid colour that changes frame by frame (easy to tell apart)."""
    out = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10, (640, 480))
    assert out.isOpened()
    for k in range(frames):
        img = np.zeros((480, 640, 3), np.uint8)
        img[:, : 32 * (k + 1)] = (40, 200, 90)  # BGR: a green band that widens
        out.write(img)
    out.release()


def test_real_robot_camera_source_serves_frames_through_camera_proxy(tmp_path: Path) -> None:
    from ais.drivers.p2os.emulator import P2OSEmulator
    from ais.drivers.robot_backend import KinematicBackend

    video = tmp_path / "band.avi"
    _video(video)
    emu = P2OSEmulator(KinematicBackend(PIONEER, start=(2.0, 2.0, 0.0))).start()
    try:
        opts = {"device": emu.path, "camera": str(video), "image_hz": 20.0, "image_width_px": 64,
                "image_height_px": 48}
        host = open_host(["pioneer"], ["p2os"], driver_options={"p2os": opts})
        with hosting(host) as node, PlayerClient(node.endpoints[0], timeout_s=WAIT_S) as client:
            assert any(d.interface.value == "camera" for d in client.devices())
            cam = CameraProxy(client, robot="pioneer")
            client.read()
            assert cam.image.shape == (48, 64, 3)
            img = cam.image
            green = (np.abs(img.astype(int) - (90, 200, 40)).sum(axis=2) < 60).mean(axis=0) > 0.9
            # A band from the left edge: green columns then none (JPEG and resize blur one column).
            first_dark = int(np.argmin(green)) if not green.all() else len(green)
            assert green[: max(0, first_dark - 1)].all() and not green[first_dark + 1:].any()
    finally:
        emu.stop()
    with pytest.raises(ValueError, match=r"--image-hz needs a camera source"):
        emu2 = P2OSEmulator(KinematicBackend(PIONEER, start=(2.0, 2.0, 0.0))).start()
        try:
            open_host(["pioneer"], ["p2os"], driver_options={"p2os": {"device": emu2.path, "image_hz": 5.0}})
        finally:
            emu2.stop()


def test_recorded_camera_images_are_foxglove_raw_images(tmp_path: Path) -> None:
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    from ais.client.tools.record import Recorder

    out = tmp_path / "cam.mcap"
    host = _sim_host(image_hz=10.0)
    with hosting(host, lockstep=True) as node, PlayerClient(node.endpoints[0], timeout_s=WAIT_S) as client:
        cam = CameraProxy(client, robot="pioneer")
        Position2dProxy(client, robot="pioneer").take_control()
        with Bus.attach(client) as bus:
            rec = Recorder(bus, out)
            assert rec.snapshot_done.wait(WAIT_S)
            images = {}
            for _ in range(4):
                client.read()
                images[cam.stamp.seq] = cam.image.tobytes()
            assert rec.wait_for_seq(client.seq, WAIT_S)
            rec.stop()
    got = {}
    with open(out, "rb") as f:
        for schema, channel, _, msg in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
                topics=["/pioneer/camera/0"]):
            assert schema.name == "foxglove.RawImage"
            assert (msg.width, msg.height, msg.encoding, msg.step, msg.frame_id) == (80, 60, "rgb8", 240, "pioneer/camera")
            got[round((msg.timestamp.seconds + msg.timestamp.nanos / 1e9) / 0.1)] = msg.data
    assert all(got[seq] == img for seq, img in images.items()) and len(images) == 4
