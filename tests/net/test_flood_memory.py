"""Bursts of large puts from many plain zenoh sessions leave aisd's memory where it was.

The flooding sessions are a stranger's: Zenoh's default config (shared memory on), nothing of
this project. Before shared memory was turned off in ais.proto.transport, each session of
10 x 10 MB grew aisd by 16-17 MiB of mapped segments that outlived the session (170 MiB here).
"""

from __future__ import annotations

import json
import time

import zenoh

from ais.client.embedded import EmbeddedServer

MIB = 1024 * 1024


def _rss_mib(pid: int) -> float:
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    raise AssertionError(f"no VmRSS for pid {pid}")


def _stranger(endpoint: str) -> zenoh.Session:
    conf = zenoh.Config()  # Zenoh's defaults, as an attacker's session would have them
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(conf)


def test_ten_sessions_of_ten_10_mb_puts_leave_aisd_within_100_mb_of_its_start() -> None:
    blob = b"x" * (10 * 1000 * 1000)
    with EmbeddedServer("W1", ["pioneer"], lockstep=False) as srv:
        time.sleep(1.0)  # past start-up allocations
        start = _rss_mib(srv.pid)
        for s in range(10):
            sess = _stranger(srv.endpoint)
            try:
                for i in range(10):
                    # one key nobody subscribes to, one aisd serves: both were kept before
                    key = f"ais/flood/{s}/{i}" if i % 2 else "ais/pioneer/position2d/0/cmd"
                    sess.put(key, blob, congestion_control=zenoh.CongestionControl.BLOCK)
            finally:
                sess.close()
        time.sleep(2.0)
        grown = _rss_mib(srv.pid) - start
        assert srv.process.poll() is None, "aisd died under the flood"
    assert grown < 100, f"aisd grew by {grown:.0f} MiB under 10 sessions of 10 x 10 MB"
