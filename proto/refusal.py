"""Why a Zenoh client could not open its session: one line from probes of its endpoints.

Zenoh reports every refused connection the same way ("Unable to connect to any of [...]"),
whether nothing listens, the TLS handshake failed or the server refused the user and
password. This module probes each ``tcp``/``tls`` endpoint the configuration connects to (a
TCP connect, then a TLS handshake with the configuration's own CA and client certificate) and
names the first step that fails; if every step succeeds, the refusal came from Zenoh's own
handshake, which is where authentication happens. Only the endpoints the user asked for are
contacted, and only after Zenoh has failed.
"""

from __future__ import annotations

import json
import re
import socket
import ssl

import zenoh

PROBE_TIMEOUT_S = 2.0


def _get(conf: zenoh.Config, key: str) -> object:
    try:
        return json.loads(conf.get_json(key))
    except Exception:
        return None


def _split(endpoint: str) -> tuple[str, str, int] | None:
    """(protocol, host, port) of ``proto/host:port[?metadata][#config]``, or None."""
    proto, _, rest = endpoint.partition("/")
    addr = re.split(r"[?#]", rest, maxsplit=1)[0]
    host, sep, port = addr.rpartition(":")
    if not sep or not port.isdigit():
        return None
    return proto, host.strip("[]"), int(port)


def _tls_context(conf: zenoh.Config, *, verify: bool) -> ssl.SSLContext:
    ctx = ssl.SSLContext(ssl.PROTOCOL_TLS_CLIENT)
    if not verify:
        ctx.check_hostname = False
        ctx.verify_mode = ssl.CERT_NONE
        return ctx
    ca = _get(conf, "transport/link/tls/root_ca_certificate")
    if isinstance(ca, str):
        ctx.load_verify_locations(cafile=ca)
    else:
        ctx.load_default_certs()
    ctx.check_hostname = _get(conf, "transport/link/tls/verify_name_on_connect") is not False
    cert, key = _get(conf, "transport/link/tls/connect_certificate"), _get(conf, "transport/link/tls/connect_private_key")
    if isinstance(cert, str) and isinstance(key, str):
        ctx.load_cert_chain(cert, key)
    return ctx


def _handshake(host: str, port: int, ctx: ssl.SSLContext) -> None:
    with socket.create_connection((host, port), timeout=PROBE_TIMEOUT_S) as raw:
        with ctx.wrap_socket(raw, server_hostname=host):
            pass


def _why(conf: zenoh.Config, proto: str, host: str, port: int) -> str:
    where = f"{host}:{port}"
    try:
        socket.create_connection((host, port), timeout=PROBE_TIMEOUT_S).close()
    except ConnectionRefusedError:
        return f"nothing listens on {where} (is aisd running there, on that port?)"
    except OSError as exc:
        return f"cannot reach {where}: {exc.strerror or exc}"
    if proto == "tcp":
        try:
            _handshake(host, port, _tls_context(conf, verify=False))
        except (OSError, ssl.SSLError):
            pass  # not TLS: as expected for tcp
        else:
            return f"{where} speaks TLS: connect to tls/{where}, with the CA's certificate as" \
                   " transport/link/tls/root_ca_certificate in --config"
    if proto == "tls":
        try:
            ctx = _tls_context(conf, verify=True)
        except (OSError, ssl.SSLError) as exc:
            return f"TLS: cannot load the configuration's certificates: {exc}"
        try:
            _handshake(host, port, ctx)
        except ssl.SSLCertVerificationError as exc:
            has_ca = isinstance(_get(conf, "transport/link/tls/root_ca_certificate"), str)
            hint = ("is transport/link/tls/root_ca_certificate the CA that signed it, and is"
                    f" {host!r} a name in it?") if has_ca else \
                "give the CA that signed it as transport/link/tls/root_ca_certificate in --config"
            return f"TLS: the certificate of {where} was not accepted ({exc.verify_message}): {hint}"
        except ssl.SSLError as exc:
            return f"TLS handshake with {where} failed ({exc.reason or exc}): does the server want a client" \
                   " certificate (transport/link/tls/connect_certificate)?"
        except OSError as exc:
            return f"TLS handshake with {where} failed: {exc}"
    # Zenoh's own handshake failed: authentication, or a server too busy to answer it in time.
    user = _get(conf, "transport/auth/usrpwd/user")
    if isinstance(user, str):
        return f"{where} answered but refused the session: user {user!r} or its password was not accepted" \
               " (or the server speaks another protocol, or was too busy to answer in time)"
    return f"{where} answered but refused the session: it may require a user and password" \
           " (transport/auth/usrpwd in --config), or speak another protocol (tls/...), or was too busy to" \
           " answer in time"


def explain_refusal(conf: zenoh.Config) -> str | None:
    """One line on why the session of ``conf`` could not connect (per endpoint if several), or
    None for a router or a session without probe-able connect endpoints."""
    if _get(conf, "mode") == "router":
        return None
    endpoints = _get(conf, "connect/endpoints")
    if not isinstance(endpoints, list) or not endpoints:
        return None
    reasons = []
    for ep in endpoints:
        parts = _split(str(ep))
        if parts is None or parts[0] not in ("tcp", "tls"):
            continue  # nothing here can probe udp, quic or unix sockets
        reasons.append((str(ep), _why(conf, *parts)))
    if len(endpoints) == 1 and reasons:
        return reasons[0][1]
    return "; ".join(f"{ep}: {why}" for ep, why in reasons) or None
