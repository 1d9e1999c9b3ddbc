"""Interfaces, key layout and wire codec shared by the server and the client.

One module per interface, as Player has one .def file per interface. Every field carries its
unit in its description, always in one notation: ``[m]``, ``[rad]``, ``[m/s]``, ``[rad/s]``,
``[s]``, ``[px]``. This package imports neither the server nor the client.
"""

from ais.proto.codec import SCHEMA_VERSION, DecodeError, decode, encode
from ais.proto.common import Ack, DeviceAddr, Interface, Pose2d, Stamp
from ais.proto.keys import KeyLayout

def version_line(program: str) -> str:
    """``<program> <package version> (wire schema <SCHEMA_VERSION>)``, what ``--version`` prints."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        v = version("ais-robotics")
    except PackageNotFoundError:  # run from a source tree that is not installed
        v = "unknown"
    return f"{program} {v} (wire schema {SCHEMA_VERSION})"


__all__ = [
    "SCHEMA_VERSION",
    "Ack",
    "DecodeError",
    "DeviceAddr",
    "Interface",
    "KeyLayout",
    "Pose2d",
    "Stamp",
    "decode",
    "encode",
    "version_line",
]
