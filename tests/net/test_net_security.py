"""Authenticated, encrypted deployments with deploy/'s configurations, on 127.0.0.1.

deploy/make-certs.sh makes a real CA, certificates and passwords; a real aisd runs with
deploy's aisd.json5 (TLS only, user/password, access control); real clients connect with
the controller's and the observer's configurations, or with something wrong in them.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from ais.client import PlayerClient, Position2dProxy
from ais.client.embedded import EmbeddedServer
from ais.client.errors import ControlHeld, ServerNotFound, ServerTimeout
from ais.proto import Ack, DeviceAddr, Interface, encode
from ais.proto.position2d import Position2dCmd
from ais.proto.sim import ResetReq

DEPLOY = Path(__file__).resolve().parents[2] / "deploy"
AISC = [sys.executable, "-m", "ais.client.cli"]

pytestmark = pytest.mark.skipif(shutil.which("openssl") is None, reason="deploy/make-certs.sh needs openssl")


@pytest.fixture(scope="module")
def secrets(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("deploy") / "secrets"
    done = subprocess.run(["bash", str(DEPLOY / "make-certs.sh"), "-o", str(out)], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0, done.stderr
    return out


@pytest.fixture(scope="module")
def lockstep_server(secrets) -> Iterator[EmbeddedServer]:
    with EmbeddedServer("W1", ["pioneer"], lockstep=True, protocol="tls",
                        args=["--config", str(secrets / "aisd.json5")]) as server:
        yield server


def _variant(secrets: Path, tmp_path: Path, name: str, edit) -> Path:
    """A copy of one of the configurations, edited (in the secrets directory: its paths stay valid)."""
    text = edit((secrets / name).read_text())
    path = secrets / f"{tmp_path.name}-{name}"
    path.write_text(text)
    return path


def _password_of(config: Path) -> str:
    return re.search(r'password: "([0-9a-f]+)"', config.read_text()).group(1)


def test_a_client_without_credentials_is_refused(lockstep_server, secrets, tmp_path):
    anonymous = _variant(secrets, tmp_path, "controller.json5", lambda t: re.sub(r"auth: \{.*?\n    \},", "", t,
                                                                                  flags=re.S))
    assert "usrpwd" not in anonymous.read_text()
    with pytest.raises(ServerNotFound, match="refused the session: it may require a user and password") as err:
        PlayerClient(lockstep_server.endpoint, config_file=anonymous, timeout_s=5.0)
    assert ".rs:" not in str(err.value) and "\n" not in str(err.value)


def test_a_wrong_password_is_refused(lockstep_server, secrets, tmp_path):
    wrong = _variant(secrets, tmp_path, "controller.json5",
                     lambda t: t.replace(_password_of(secrets / "controller.json5"), "0" * 32))
    with pytest.raises(ServerNotFound, match="user 'controller' or its password was not accepted"):
        PlayerClient(lockstep_server.endpoint, config_file=wrong, timeout_s=5.0)


def test_tls_without_the_ca_fails(lockstep_server, secrets, tmp_path):
    no_ca = _variant(secrets, tmp_path, "controller.json5", lambda t: t.replace('root_ca_certificate: "ca.pem"', ""))
    with pytest.raises(ServerNotFound, match=r"TLS: the certificate of 127\.0\.0\.1:\d+ was not accepted"):
        PlayerClient(lockstep_server.endpoint, config_file=no_ca, timeout_s=5.0)
    # another CA's certificate will not do either
    other = tmp_path / "other"
    subprocess.run(["bash", str(DEPLOY / "make-certs.sh"), "-o", str(other)], capture_output=True, check=True)
    foreign = _variant(secrets, tmp_path, "controller.json5",
                       lambda t: t.replace('"ca.pem"', json.dumps(str(other / "ca.pem"))))
    with pytest.raises(ServerNotFound, match="is transport/link/tls/root_ca_certificate the CA that signed it"):
        PlayerClient(lockstep_server.endpoint, config_file=foreign, timeout_s=5.0)
    # and plain tcp to the TLS port says so
    with pytest.raises(ServerNotFound, match="speaks TLS: connect to tls/"):
        PlayerClient(lockstep_server.endpoint.replace("tls/", "tcp/"), timeout_s=5.0)


def test_nothing_listening_says_so(secrets):
    from netutil import free_endpoint

    ep = free_endpoint().replace("tcp/", "tls/")
    with pytest.raises(ServerNotFound, match="nothing listens on 127.0.0.1"):
        PlayerClient(ep, config_file=secrets / "controller.json5", timeout_s=2.0)


def test_an_observers_commands_do_not_reach_the_robot(secrets):
    with EmbeddedServer("W1", ["pioneer"], lockstep=False, speed=2.0, protocol="tls",
                        args=["--config", str(secrets / "aisd.json5")]) as server:
        with PlayerClient(server.endpoint, config_file=secrets / "observer.json5", timeout_s=3.0) as observer, \
                PlayerClient(server.endpoint, config_file=secrets / "controller.json5", timeout_s=10.0) as ctl:
            assert observer.world_info().world == "W1"  # it may ask for info ...
            seen = Position2dProxy(observer, robot="pioneer")  # ... and read data
            with pytest.raises(ServerTimeout, match="access control"):
                seen.set_speed(0.4, 0.3)  # ... but its first command asks for control: the ACL lets it not
            cmd = observer.publisher(observer.keys.cmd(seen.addr))
            for _ in range(20):
                cmd.put(encode(Position2dCmd(vx=0.4, va=0.3)))  # and what it puts is dropped by aisd
                observer.read()
                assert (seen.xspeed, seen.yawspeed) == (0.0, 0.0)
            with pytest.raises(ServerTimeout):  # a reset is a request it may not make
                observer.request(observer.keys.sim_req("reset"), ResetReq(), Ack, timeout_s=1.0)
            assert ctl.server_stats().commands == 0
            # The same steps with the controller's credentials move the robot.
            drive = Position2dProxy(ctl, robot="pioneer")
            for _ in range(20):
                drive.set_speed(0.4, 0.0)
                ctl.read()
                if drive.xspeed > 0.0:
                    break
            assert drive.xspeed > 0.0 and ctl.server_stats().commands > 0
            with PlayerClient(server.endpoint, config_file=secrets / "observer.json5", timeout_s=10.0) as watcher:
                watching = Position2dProxy(watcher, robot="pioneer")
                watcher.read()
                assert watching.xspeed > 0.0  # and an observer sees it
        # The controller's liveliness token reached aisd: when it leaves, its control goes with it.
        with PlayerClient(server.endpoint, config_file=secrets / "controller.json5", timeout_s=10.0) as second:
            pos = DeviceAddr(robot="pioneer", interface=Interface.POSITION2D, index=0)
            for _ in range(100):  # the token's going reaches aisd within a few frames
                second.read()
                try:
                    second.take_control(pos)
                    break
                except ControlHeld:
                    continue
            else:
                pytest.fail("the first controller's control outlived its session")


def test_the_controller_runs_a_whole_trial_with_aisc(lockstep_server, secrets, tmp_path):
    mcap = tmp_path / "trial.mcap"
    out = subprocess.run([*AISC, "run", "idiotypic", "--connect", lockstep_server.endpoint,
                          "--config", str(secrets / "controller.json5"), "--max-time", "5", "--json",
                          "--record", str(mcap)],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["world"] == "W1" and result["lockstep"] and result["time_s"] == pytest.approx(5.0)
    assert result["steps"] >= 50 and result["trajectory_length_m"] > 0.5
    assert mcap.stat().st_size > 1000  # the recorder's own session used the controller's file too
    # an observer may list the devices (info, tokens, data)
    listed = subprocess.run([*AISC, "devices", "--connect", lockstep_server.endpoint,
                             "--config", str(secrets / "observer.json5"), "--json"],
                            capture_output=True, text=True, timeout=120)
    assert listed.returncode == 0, listed.stderr
    assert "pioneer/position2d/0" in listed.stdout


def test_zenoh_config_is_honoured_and_config_wins_over_it(lockstep_server, secrets):
    base = [*AISC, "run", "rl", "--connect", lockstep_server.endpoint, "--max-time", "2", "--timeout", "3"]
    env = {**os.environ, "ZENOH_CONFIG": str(secrets / "controller.json5")}
    assert subprocess.run(base, env=env, capture_output=True, text=True, timeout=120).returncode == 0
    # the observer may not step a lockstep world: its trial gets no frame
    env["ZENOH_CONFIG"] = str(secrets / "observer.json5")
    as_observer = subprocess.run(base, env=env, capture_output=True, text=True, timeout=120)
    assert as_observer.returncode == 2 and "aisc: error:" in as_observer.stderr, as_observer.stderr
    with_config = subprocess.run([*base, "--config", str(secrets / "controller.json5")], env=env,
                                 capture_output=True, text=True, timeout=120)
    assert with_config.returncode == 0, with_config.stderr


def test_aisd_honours_zenoh_config_too(secrets):
    from netutil import free_endpoint

    ep = free_endpoint().replace("tcp/", "tls/")
    env = {**os.environ, "ZENOH_CONFIG": str(secrets / "aisd.json5"), "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "ais.server", "serve", "--world", "W1", "--lockstep",
                             "--listen", ep], env=env, stderr=subprocess.PIPE, text=True)
    try:
        for line in proc.stderr:
            if "ready:" in line:
                break
        with PlayerClient(ep, config_file=secrets / "controller.json5", timeout_s=10.0) as client:
            assert client.world_info().world == "W1"
        with pytest.raises(ServerNotFound, match="TLS: the certificate of"):
            PlayerClient(ep, timeout_s=5.0)  # no CA here: aisd's certificate is deploy's
    finally:
        proc.terminate()
        proc.wait(timeout=30)
