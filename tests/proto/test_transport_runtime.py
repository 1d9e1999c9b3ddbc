"""The Zenoh runtime default of ais.proto.transport: applied unless the user set one.

Each case runs in a fresh interpreter, because Zenoh reads ZENOH_RUNTIME once per process.
The check is on the threads Zenoh really started (their names in /proc), after a sample has
gone through a router and a client session on loopback.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from ais.proto.transport import ZENOH_RUNTIME_DEFAULT

CHILD = r"""
import json, os, sys, time, zenoh
from ais.proto.transport import open_session, session_config
ep = sys.argv[1]
router = open_session(session_config(mode="router", listen=[ep]))
client = open_session(session_config(mode="client", connect=[ep]))
sub = router.declare_subscriber("t/x", zenoh.handlers.FifoChannel(4))
deadline = time.monotonic() + 10
got = None
while got is None and time.monotonic() < deadline:
    client.put("t/x", b"ping")
    got = sub.try_recv()
    time.sleep(0.05)
names = sorted({open(f"/proc/self/task/{t}/comm").read().strip().rsplit("-", 1)[0]
                for t in os.listdir("/proc/self/task")})
sub.undeclare(); client.close(); router.close()
print(json.dumps({"env": os.environ.get("ZENOH_RUNTIME"), "threads": names, "received": got is not None}))
"""


def _run(endpoint: str, env_runtime: str | None) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "ZENOH_RUNTIME"}
    if env_runtime is not None:
        env["ZENOH_RUNTIME"] = env_runtime
    out = subprocess.run([sys.executable, "-c", CHILD, endpoint], env=env, capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.skipif(not os.path.isdir("/proc/self/task"), reason="reads thread names from /proc (Linux)")
def test_default_runtime_hands_rx_over_to_app(endpoint: str) -> None:
    got = _run(endpoint, None)
    assert got["env"] == ZENOH_RUNTIME_DEFAULT and got["received"]
    assert "app" in got["threads"] and "rx" not in got["threads"] and "acc" not in got["threads"]


@pytest.mark.skipif(not os.path.isdir("/proc/self/task"), reason="reads thread names from /proc (Linux)")
def test_a_users_own_runtime_setting_wins(endpoint: str) -> None:
    got = _run(endpoint, "(rx: (worker_threads: 1))")
    assert got["env"] == "(rx: (worker_threads: 1))" and got["received"]
    assert "rx" in got["threads"]
