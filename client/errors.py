"""Errors a client program can act on, each naming the endpoint, device or versions involved."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from pydantic import ValidationError


class ClientError(Exception):
    """Base of every error the client library raises on purpose."""


class ServerNotFound(ClientError, ConnectionError):
    """No aisd server answered at the endpoint within the bounded wait."""


class ServerTimeout(ClientError, TimeoutError):
    """A connected server stopped answering (no frame or reply within timeout_s)."""


class ServerLost(ClientError, ConnectionError):
    """The server's liveliness token went away: it was stopped or the link dropped."""


class UnknownDevice(ClientError, LookupError):
    """The server offers no such robot or device; the message lists what it does offer."""


class SchemaMismatch(ClientError):
    """The server speaks another wire SCHEMA_VERSION than this client."""

    def __init__(self, message: str, *, server_version: int, client_version: int) -> None:
        super().__init__(message)
        self.server_version = server_version
        self.client_version = client_version


class RequestFailed(ClientError):
    """The server refused a request (its Ack carried ok=False and an error text)."""


class ControlHeld(ClientError):
    """Another client holds control of a device this client commanded (or of the lockstep
    world it tried to step); ``holder`` names it."""

    def __init__(self, message: str, *, device: str = "", holder: str | None = None, holder_label: str = "") -> None:
        super().__init__(message)
        self.device = device
        self.holder = holder
        self.holder_label = holder_label


class LockstepIdle(ClientError):
    """A lockstep world that nobody steps: this client holds no control, and no other client
    does, so no frame will come. Take control (a command, or ``take_control``) to step it."""


class DeviceFault(ClientError):
    """A device this client reads or commands is failed on the server (its robot's link
    stalled or dropped; the driver is reconnecting): ``faults`` maps device path -> reason.
    Reading again later returns once the link is back."""

    def __init__(self, message: str, *, faults: dict[str, str]) -> None:
        super().__init__(message)
        self.faults = faults


def option_error(exc: "ValidationError", options: "dict[str, str] | None" = None, *,
                 dashed: bool = True) -> ValueError:
    """The first problem pydantic found in a command's options, as ``--option value: what is
    wrong``: ``options`` maps a field (``eval.time_limit_s``) to its option; another field
    ``target_e`` is said as ``--target-e`` (as it is, with ``dashed`` False)."""
    err = exc.errors()[0]
    field = ".".join(str(p) for p in err["loc"])
    name = (options or {}).get(field, "--" + field.replace("_", "-") if dashed else field)
    what = str(err["msg"]).removeprefix("Value error, ")
    return ValueError(f"{name} {err.get('input')!r}: {what[:1].lower()}{what[1:]}")
