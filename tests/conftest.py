"""Shared test helpers: free loopback ports and Zenoh endpoints (multicast always off)."""

from __future__ import annotations

import socket
import sys
from pathlib import Path

import pytest


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def endpoint() -> str:
    """A fresh tcp endpoint on loopback for one test's server."""
    return f"tcp/127.0.0.1:{free_port()}"


# tests/netutil.py (an in-process aisd node) is shared by tests/net and tests/drivers.
sys.path.insert(0, str(Path(__file__).resolve().parent))
