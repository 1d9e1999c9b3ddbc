"""ais.client: the Player-style client library, and the applications built on it.

The library is this package's top level: :class:`PlayerClient` (``player``), the device
proxies (``proxies``), the errors (``errors``) and the embedded-server helper (``embedded``).
The applications sit in subfolders and use only the library and ``ais.proto``, never Zenoh
directly: ``controller`` (the AIS main module, behaviours, network), ``trial`` (the trial
unit every application runs), ``ga`` (the long-term learning phase, ``aisc evolve``).
"""

from __future__ import annotations

from ais.client.errors import (
    RequestFailed,
    SchemaMismatch,
    ServerLost,
    ServerNotFound,
    ServerTimeout,
    UnknownDevice,
)
from ais.client.player import PlayerClient
from ais.client.proxies import BlobfinderProxy, CameraProxy, IrProxy, Position2dProxy, SonarProxy

__all__ = [
    "BlobfinderProxy",
    "CameraProxy",
    "IrProxy",
    "PlayerClient",
    "Position2dProxy",
    "RequestFailed",
    "SchemaMismatch",
    "ServerLost",
    "ServerNotFound",
    "ServerTimeout",
    "SonarProxy",
    "UnknownDevice",
]
