"""The architecture's import rules, checked on the source: a layering violation fails CI.

client/ never imports server/ or drivers/, except the in-process transport
(``client/inproc.py``), which owns a server core and may import the server package (never
drivers/); server/ never imports client/ and reaches drivers only through the driver interface
(``ais.drivers.base``, entry points) and the robot descriptions, never the simulator; proto/
imports neither; drivers/ import proto only. The applications on the client library (every
subfolder of client/) never import zenoh: they use the library.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FORBIDDEN = {
    "proto": ("ais.server", "ais.client", "ais.drivers"),
    "client": ("ais.server", "ais.drivers"),
    "server": ("ais.client",),
    "drivers": ("ais.server", "ais.client"),
}


def _imports(path: Path) -> list[tuple[int, str]]:
    tree = ast.parse(path.read_text(), filename=str(path))
    out: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.append((node.lineno, node.module))
    return out


# The one file of client/ that may reach the server package: the in-process transport.
INPROC = Path("client") / "inproc.py"


def _allowed(path: Path, name: str) -> bool:
    return path.relative_to(ROOT) == INPROC and (name == "ais.server" or name.startswith("ais.server."))


@pytest.mark.parametrize("folder", sorted(FORBIDDEN))
def test_layer_imports_only_what_it_may(folder: str) -> None:
    bad = []
    for path in sorted((ROOT / folder).rglob("*.py")):
        for line, name in _imports(path):
            if name.split(".")[0] in ("server", "client", "drivers", "proto"):
                bad.append(f"{path.relative_to(ROOT)}:{line}: bare top-level import {name}")
            if any(name == f or name.startswith(f + ".") for f in FORBIDDEN[folder]) and not _allowed(path, name):
                bad.append(f"{path.relative_to(ROOT)}:{line}: {folder}/ imports {name}")
    assert not bad, "\n".join(bad)


def test_only_the_in_process_transport_reaches_the_server_and_it_does() -> None:
    reaching = sorted(str(p.relative_to(ROOT)) for p in (ROOT / "client").rglob("*.py")
                      if any(n == "ais.server" or n.startswith("ais.server.") for _, n in _imports(p)))
    assert reaching == [str(INPROC)], reaching


def test_the_server_core_never_imports_zenoh() -> None:
    names = {n for _, n in _imports(ROOT / "server" / "core.py")}
    for dep in ("control.py", "watchdog.py", "clock.py", "host.py", "hosting.py"):
        names |= {n for _, n in _imports(ROOT / "server" / dep)}
    assert not any(n == "zenoh" or n.startswith("zenoh.") or n == "ais.server.node" for n in names), names


# What server/ may import of drivers/: the plugin interface and the robot descriptions.
SERVER_MAY_IMPORT = ("ais.drivers.base", "ais.drivers.description")


def test_server_reaches_drivers_only_through_their_interface() -> None:
    bad = []
    for path in sorted((ROOT / "server").rglob("*.py")):
        for line, name in _imports(path):
            if name.startswith("ais.drivers") and name not in SERVER_MAY_IMPORT:
                bad.append(f"{path.relative_to(ROOT)}:{line}: server/ imports {name}")
            if name.startswith("pymunk"):
                bad.append(f"{path.relative_to(ROOT)}:{line}: server/ imports the physics ({name})")
    assert not bad, "\n".join(bad)


def test_applications_use_the_library_not_zenoh() -> None:
    apps = [p for p in sorted((ROOT / "client").iterdir()) if p.is_dir() and (p / "__init__.py").exists()]
    assert {p.name for p in apps} >= {"controller", "ga"}
    bad = []
    for app in apps:
        for path in sorted(app.rglob("*.py")):
            for line, name in _imports(path):
                if name == "zenoh" or name.startswith("zenoh."):
                    bad.append(f"{path.relative_to(ROOT)}:{line}: an application imports {name}")
    assert not bad, "\n".join(bad)


def test_the_ais_main_module_sees_proxies_and_a_profile_only() -> None:
    main = ROOT / "client" / "controller" / "main.py"
    names = {n for _, n in _imports(main)}
    assert not any(n.startswith("zenoh") or n.startswith("ais.proto.transport") for n in names), names
