"""control: who may command a device (one controller per device, many readers).

req/control   ControlReq -> ControlState   take or release control of a commandable device

Control is bound to something the holder alone has. Each client makes a random secret and
announces itself by the secret's hash, its public id (:func:`client_id_of`), in its liveliness
token ``<prefix>/@client/<public id>/<label>``. To take control it sends the secret itself
(``ControlReq.proof``): the server grants control only to a client whose token is alive and
whose id is the hash of that proof, and answers, to that client alone, with a random grant of
128 bits (``ControlState.grant``). Every command, lockstep step and state-changing request of
that client carries the grant as its Zenoh attachment; the server accepts only the grant it
issued to the device's holder, and refuses and counts everything else. Control ends when the
holder's token goes, when it releases control (carrying its grant), when the command
watchdog stops the base, or when the grant has been silent for the server's hold timeout
(``aisd serve --hold-timeout``). Clocks and ``aisc devices`` show the holder's public id and label,
never the grant.

What this protects against, and what it does not: docs/usage.md, "Safety".
"""

from __future__ import annotations

import hashlib

from pydantic import Field

from ais.proto.codec import register
from ais.proto.common import Message

SECRET_BYTES = 16  # a client's secret, and a grant: 128 random bits each
ID_HEX = 32  # the public id: the first 128 bits of the secret's SHA-256, in hex


def client_id_of(proof: str) -> str:
    """The public id of the client whose secret is ``proof`` (hex): its SHA-256, first 128 bits.

    Anyone may know the id (tokens and clocks carry it); only the client knows the secret.
    """
    return hashlib.sha256(proof.encode("ascii", "replace")).hexdigest()[:ID_HEX]


@register("control.req")
class ControlReq(Message):
    """Take (or release) control of the device this request is sent to.

    A release must carry the holder's grant as the request's attachment.
    """

    client: str = Field(min_length=1, max_length=128, description="the asking client's public id")
    take: bool = Field(True, description="True: take control; False: release it")
    proof: str = Field("", max_length=256, description="take: the client's secret (hex), whose hash is its id")


@register("control.state")
class ControlState(Message):
    """Who controls a device after the request."""

    device: str = Field(description="device path '<robot>/<interface>/<index>'")
    granted: bool = Field(description="the asking client now holds control (take) or no longer does (release)")
    holder: str | None = Field(None, description="public id of the holder now, None if nobody")
    holder_label: str = Field("", description="what the holder announced itself as (program, pid, host)")
    seq: int = Field(0, ge=0, description="the server's step when it answered: older clocks predate this state")
    grant: str = Field("", description="a granted take: the grant (hex) every later command must carry; else ''")
    why: str = Field("", description="a refusal: why (held by another client, no live token, bad proof)")
