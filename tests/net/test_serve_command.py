"""aisd serve's and emulate's bodies as a library (ais.server.serve_command, emulate_command):
what they refuse, with the command's messages, and a node served until its parent is gone."""

from __future__ import annotations

import logging
import signal

import pytest

from ais.server.emulate_command import EmulateOptions, open_emulator
from ais.server.serve_command import open_node, serve
from ais.server.serve_options import ServeOptions
from netutil import free_endpoint


@pytest.mark.parametrize(("options", "message"), [
    (ServeOptions(world="NOPE"), "unknown world 'NOPE': built-in worlds are"),
    (ServeOptions(driver=["nope"]), "unknown driver 'nope' for robot 'pioneer': installed drivers are"),
    (ServeOptions(listen=["bad"]), "endpoint 'bad': expected <proto>/<host>:<port>, e.g. tcp/127.0.0.1:7447"),
])
def test_open_node_refuses_what_the_command_refuses(options: ServeOptions, message: str) -> None:
    with pytest.raises((ValueError, LookupError)) as info:  # an unknown driver is a LookupError
        open_node(options)
    assert str(info.value).startswith(message)


def test_a_node_serves_until_its_parent_is_gone(caplog: pytest.LogCaptureFixture) -> None:
    endpoint = free_endpoint()
    # parent_pid -1 is nobody's parent: the node stops at the first check, half a second in.
    options = ServeOptions(world="W1", lockstep=True, listen=[endpoint], parent_pid=-1)
    node = open_node(options)
    handlers = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        with caplog.at_level(logging.INFO, logger="ais.server"):
            serve(node, options)
    finally:
        node.close()
        for s, h in handlers.items():
            signal.signal(s, h)
    lines = [r.getMessage() for r in caplog.records if r.name == "ais.server"]
    assert f"ready: world W1 (lockstep, seed 0, period 0.1 s) on {endpoint}, prefix ais; robots: pioneer" \
           " (pioneer, sim)" in lines
    assert "parent process -1 exited; stopping" in lines
    assert lines[-1].startswith("stopped after ")


@pytest.mark.parametrize(("options", "message"), [
    (EmulateOptions("nope", "W1"), "unknown robot 'nope'"),
    (EmulateOptions("pioneer", "W1", driver="sim"), "driver 'sim' has no hardware protocol to emulate"),
    (EmulateOptions("pioneer", "NOPE"), "unknown world 'NOPE'"),
])
def test_open_emulator_refuses_what_the_command_refuses(options: EmulateOptions, message: str) -> None:
    with pytest.raises(ValueError) as info:
        open_emulator(options)
    assert str(info.value).startswith(message)


def test_open_emulator_picks_the_robots_protocol() -> None:
    em = open_emulator(EmulateOptions("pioneer", "W3"))
    try:
        assert (em.platform, em.protocol) == ("pioneer", "p2os")
    finally:
        em.backend.close()
