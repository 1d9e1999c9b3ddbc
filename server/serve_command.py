"""``aisd serve``'s body: open the node the options describe (:func:`open_node`), then serve it
until SIGINT or SIGTERM (:func:`serve`).

:func:`open_node` raises the errors a user can cause (ValueError, LookupError, OSError, ...)
with the messages ``aisd serve`` prints, having closed whatever it had opened; the command
(``ais.server.cli``) only collects its options, sets up logging and prints those errors.
"""

from __future__ import annotations

import logging
import os
import signal
import threading

from ais.proto.transport import DEFAULT_LISTEN
from ais.server.hosting import open_host
from ais.server.node import Node
from ais.server.serve_options import ServeOptions

log = logging.getLogger("ais.server")


def open_node(options: ServeOptions) -> Node:
    """The drivers opened and hosted, and a node on them with its session open."""
    hw, domain = options.driver_options()
    host = open_host(options.robot or ["pioneer"], options.driver or [], options.name or [], world=options.world,
                     seed=options.seed, driver_options=hw)
    try:
        node = Node(
            host,
            lockstep=options.lockstep,
            speed=options.speed,
            prefix=options.prefix,
            listen=options.listen or [DEFAULT_LISTEN],
            connect=options.connect or [],
            multicast=options.multicast,
            config_file=options.config,
            cpu=options.cpu,
            cmd_timeout_s=options.cmd_timeout,
            hold_timeout_s=options.hold_timeout,
            ros2_domain=domain if options.ros2 else None,
        )
    except Exception:
        host.close()
        raise
    try:
        node.open()
    except Exception:
        node.close()
        raise
    return node


def serve(node: Node, options: ServeOptions) -> None:
    """Serve ``node`` until SIGINT or SIGTERM (or, with ``parent_pid``, until that process
    exits); logs the ready line first and the node's counters last. Main thread only."""

    def on_signal(signum: int, _frame: object) -> None:
        node.stop()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    # The serving thread owns the engine and blocks in Zenoh (where Python cannot run signal
    # handlers); this thread waits for the signals and asks it to stop.
    server = threading.Thread(target=node.serve, name="aisd-serve")
    _log_ready(node, options)
    server.start()
    parent_pid = options.parent_pid
    while server.is_alive():
        server.join(timeout=0.5)
        # An embedded server must not outlive the client that started it (killed, crashed):
        # once the parent is gone the child is re-parented and getppid() changes.
        if parent_pid is not None and os.getppid() != parent_pid:
            log.info("parent process %d exited; stopping", parent_pid)
            node.stop()
            parent_pid = None
    st = node.stats
    log.info(
        "stopped after %d steps (%.0f us each to step and publish, %.0f us of it in the engine),"
        " %d commands, %d requests, %d bad payloads",
        st.steps, st.mean_step_s * 1e6, st.mean_engine_s * 1e6, st.commands, st.queries, st.decode_errors,
    )


def _log_ready(node: Node, options: ServeOptions) -> None:
    """The ready line (world, mode, seed, period, endpoints, prefix, robots) and a warning if the
    command watchdog is off."""
    host = node.host
    mode = "lockstep" if options.lockstep else f"real time x{options.speed:g}"
    robots = ", ".join(f"{r.name} ({r.platform}, {r.driver})" for r in host.robots)
    where = f"world {host.world.world_name}" if host.world is not None else "no world"
    log.info(
        "ready: %s (%s, seed %d, period %g s) on %s, prefix %s; robots: %s",
        where, mode, options.seed, node.period_s, " ".join(node.endpoints), options.prefix, robots,
    )
    if not node.watchdog.enabled:
        log.warning("command watchdog OFF (--cmd-timeout 0): a base keeps its last speed if its client goes silent")
