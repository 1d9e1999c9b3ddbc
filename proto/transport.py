"""The one place a Zenoh session configuration is built (server and client alike).

Defaults follow the project's rules: multicast scouting off unless asked for, explicit
``listen``/``connect`` endpoints. A Zenoh JSON5 file (TLS, user/password, access control) can
be laid underneath; the explicit options win. Which file, in this order of precedence:

1. ``config_file`` (``aisd serve --config``, ``aisc run --config``, ``PlayerClient(config_file=)``);
2. else the file named by the ``ZENOH_CONFIG`` environment variable, as Zenoh's own tools
   read it (unless ``use_env=False``: an embedded server's private loopback link);
3. else none: Zenoh's defaults.

Over the file the explicit options are laid: ``mode``, ``listen``/``connect`` endpoints when
given (so aisd's ``--listen`` and the client's endpoint replace the file's), and multicast
scouting (always the option's value, off by default), at most 4 MiB a message and shared memory
off (unless the file says otherwise; the reasons are at the constants below). Relative file paths inside the file
(TLS certificates and keys, the user/password dictionary, public-key files) are taken
relative to the file's own directory, so a directory of configuration and certificates can be
moved as a whole (deploy/make-certs.sh writes one).
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path
from typing import Literal

import zenoh

DEFAULT_PORT = 7447
DEFAULT_LISTEN = f"tcp/0.0.0.0:{DEFAULT_PORT}"
DEFAULT_CONNECT = f"tcp/127.0.0.1:{DEFAULT_PORT}"
CONFIG_ENV = "ZENOH_CONFIG"  # the variable Zenoh's own tools read

# Keys of the Zenoh 1.x configuration that hold file paths (resolved against the file's directory).
PATH_KEYS = (
    "transport/link/tls/root_ca_certificate",
    "transport/link/tls/listen_private_key",
    "transport/link/tls/listen_certificate",
    "transport/link/tls/connect_private_key",
    "transport/link/tls/connect_certificate",
    "transport/auth/usrpwd/dictionary_file",
    "transport/auth/pubkey/public_key_file",
    "transport/auth/pubkey/private_key_file",
    "transport/auth/pubkey/known_keys_file",
)
_PROTOCOLS = ("tcp", "udp", "tls", "quic", "unixsock-stream", "ws")
_RUST_SOURCE = re.compile(r"\s+at\s+\S+\.rs:\d+\.?")


def config_file_in_use(config_file: str | Path | None, *, use_env: bool = True) -> Path | None:
    """The Zenoh file a session will be built on: ``config_file``, else ``$ZENOH_CONFIG``, else None."""
    if config_file is not None:
        return Path(config_file)
    env = os.environ.get(CONFIG_ENV, "").strip() if use_env else ""
    return Path(env) if env else None


def _load_file(path: Path, origin: str) -> zenoh.Config:
    if not path.is_file():
        raise ValueError(f"zenoh config file {path}{origin}: no such file")
    try:
        conf = zenoh.Config.from_file(str(path))
    except Exception as exc:
        raise ValueError(f"zenoh config file {path}{origin}: {clean_zenoh_error(exc)}") from None
    base = path.resolve().parent
    for key in PATH_KEYS:
        try:
            value = json.loads(conf.get_json(key))
        except Exception:
            continue  # a key this Zenoh version does not know: nothing to resolve
        if not isinstance(value, str) or not value:
            continue
        p = Path(value).expanduser()
        if not p.is_absolute():
            p = base / p
        if not p.is_file():
            raise ValueError(f"zenoh config file {path}{origin}: {key} {value!r}: no such file ({p})")
        conf.insert_json5(key, json.dumps(str(p)))
    return conf


# The largest message a session takes in (Zenoh reassembles fragments up to this and drops
# larger ones; its own default is 1 GiB, which let a burst of large puts to any key grow a
# server by what it buffered). 4 MiB holds the largest legitimate message, a frame with a
# 1280 x 720 RGB camera image (2.8 MB), with margin; aisd serve --max-message changes it.
DEFAULT_MAX_MESSAGE_BYTES = 4 * 1024 * 1024
_ZENOH_MAX_MESSAGE_BYTES = 1 << 30  # zenoh's default: a file that leaves it there did not set it

# Zenoh's shared-memory transport is on by default (since 1.x: `transport/shared_memory` with
# `transport_optimization.pool_size` 16 MiB, eclipse-zenoh/zenoh DEFAULT_CONFIG.json5). A peer on
# the same host that sends large payloads then has this process map its 16 MiB segment, and the
# mapping outlives the peer's session: measured with plain zenoh routers (bench/perf/flood.py),
# each new session of 10 x 10 MB puts left 16-17 MiB of RssShmem behind, without bound, and
# 0.25 MiB with shared memory off. Our messages are small and cross tcp, so nothing is lost by
# turning it off; a config file that names `shared_memory` keeps its own setting.
_SHM_KEY = "transport/shared_memory/enabled"


def session_config(
    *,
    mode: Literal["router", "peer", "client"],
    listen: list[str] | None = None,
    connect: list[str] | None = None,
    multicast: bool = False,
    config_file: str | Path | None = None,
    use_env: bool = True,
    max_message_bytes: int | None = None,
) -> zenoh.Config:
    """Build a zenoh.Config; raises ValueError naming the bad endpoint or file (see module doc).

    ``max_message_bytes``: the largest message the session takes in (None: the config file's,
    else :data:`DEFAULT_MAX_MESSAGE_BYTES`).
    """
    path = config_file_in_use(config_file, use_env=use_env)
    if path is not None:
        origin = f" (from ${CONFIG_ENV})" if config_file is None else ""
        conf = _load_file(path, origin)
        names_shm = "shared_memory" in path.read_text(errors="replace")
    else:
        conf, names_shm = zenoh.Config(), False
    if not names_shm:
        conf.insert_json5(_SHM_KEY, "false")
    conf.insert_json5("mode", json.dumps(mode))
    for ep in (listen or []) + (connect or []):
        if "/" not in ep or ep.split("/", 1)[0] not in _PROTOCOLS:
            raise ValueError(f"endpoint {ep!r}: expected <proto>/<host>:<port>, e.g. tcp/127.0.0.1:7447")
        proto, addr = ep.split("/", 1)
        if proto != "unixsock-stream":
            port = addr.split("#", 1)[0].split("?", 1)[0].rsplit(":", 1)[-1] if ":" in addr else ""
            if not (port.isdigit() and 0 <= int(port) <= 65535):
                raise ValueError(f"endpoint {ep!r}: the port {port!r} is not a number from 0 to 65535")
    if listen is not None:
        conf.insert_json5("listen/endpoints", json.dumps(listen))
    if connect is not None:
        conf.insert_json5("connect/endpoints", json.dumps(connect))
    conf.insert_json5("scouting/multicast/enabled", json.dumps(bool(multicast)))
    if max_message_bytes is not None:
        if isinstance(max_message_bytes, bool) or not isinstance(max_message_bytes, int) or max_message_bytes < 65536:
            raise ValueError(f"--max-message {max_message_bytes!r}: a number of bytes >= 65536")
        conf.insert_json5("transport/link/rx/max_message_size", json.dumps(max_message_bytes))
    elif json.loads(conf.get_json("transport/link/rx/max_message_size")) == _ZENOH_MAX_MESSAGE_BYTES:
        conf.insert_json5("transport/link/rx/max_message_size", json.dumps(DEFAULT_MAX_MESSAGE_BYTES))
    # Control loops need every sample: block rather than drop when the link is congested.
    return conf


# Zenoh's tokio runtimes, read once per process when the first session opens (a user's own
# ZENOH_RUNTIME wins): rx and acc handed over to a two-worker app runtime, so a received
# sample wakes one thread instead of three (docs/benchmarks.md, "Zenoh runtime").
ZENOH_RUNTIME_DEFAULT = "(rx: (handover: app), acc: (handover: app), app: (worker_threads: 2))"


def clean_zenoh_error(exc: BaseException) -> str:
    """Zenoh's error text on one line, without the Rust source locations it appends."""
    return " ".join(_RUST_SOURCE.sub("", str(exc)).split())


def open_session(conf: zenoh.Config) -> zenoh.Session:
    """Open a session, turning Zenoh's errors into ValueError/ConnectionError with context.

    A client or peer that cannot reach its endpoints gets one line saying why it may have
    failed (nothing listening, TLS, authentication), from probes of those endpoints
    (ais.proto.refusal).
    """
    os.environ.setdefault("ZENOH_RUNTIME", ZENOH_RUNTIME_DEFAULT)
    try:
        return zenoh.open(conf)
    except Exception as exc:
        text = clean_zenoh_error(exc)
        from ais.proto.refusal import explain_refusal  # only on failure: it imports ssl

        why = explain_refusal(conf)
        raise ConnectionError(why or f"cannot open zenoh session: {text}") from None
