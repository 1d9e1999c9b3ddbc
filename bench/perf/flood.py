"""Flood benchmark: what bursts of large puts from many sessions do to aisd's memory.

    python bench/perf/flood.py [--sessions 10] [--puts 10] [--mib 10] [--key ais/flood] [--quick] [--json [FILE]]

Starts a real-time aisd (W1, one Pioneer) as a child process, then opens ``--sessions`` plain
Zenoh client sessions one after the other; each puts ``--puts`` payloads of ``--mib`` MiB on
``--key``/<session>/<i> and closes. Prints aisd's resident memory (VmRSS) before, after each
session and 2 s after the last, and the growth per session. aisd's sessions take in at most
``DEFAULT_MAX_MESSAGE_BYTES`` a message (ais.proto.transport), so every one of these puts is
dropped on arrival; what this measures is what Zenoh keeps all the same. The flooding sessions are
plain zenoh clients with Zenoh's defaults (shared memory on), as an attacker's would be.
``--quick``: one session of one 0.1 MiB put, and short waits.
"""

from __future__ import annotations

import argparse
import json
import time

import zenoh

from ais.client.embedded import EmbeddedServer
from ais.proto.transport import DEFAULT_MAX_MESSAGE_BYTES
from harness import Record, add_options, apply_quick


def attacker_config(endpoint: str) -> zenoh.Config:
    """A plain zenoh client's config: Zenoh's defaults (shared memory on), nothing of ours."""
    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    return conf


def rss_mib(pid: int) -> float:
    """[MiB] resident memory of a process."""
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    raise RuntimeError(f"no VmRSS for pid {pid}")


def main() -> None:
    """Flood, and print the memory as it goes."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sessions", type=int, default=10)
    ap.add_argument("--puts", type=int, default=10)
    ap.add_argument("--mib", type=float, default=10.0)
    ap.add_argument("--key", default="ais/flood")
    add_options(ap)
    a = apply_quick(ap.parse_args(), sessions=1, puts=1, mib=0.1)
    rec = Record(__file__, a)
    start_s, settle_s = (0.2, 0.2) if a.quick else (1.0, 2.0)  # [s] waits before the first and after the last
    blob = b"x" * int(a.mib * 1024 * 1024)
    with EmbeddedServer("W1", ["pioneer"], lockstep=False) as srv:
        time.sleep(start_s)
        r0 = rss_mib(srv.pid)
        print(f"aisd limit {DEFAULT_MAX_MESSAGE_BYTES / 2**20:g} MiB a message; {a.sessions} sessions x {a.puts}"
              f" puts x {a.mib:g} MiB on {a.key}/..; aisd VmRSS at start {r0:.0f} MiB")
        for s in range(a.sessions):
            sess = zenoh.open(attacker_config(srv.endpoint))
            for i in range(a.puts):
                sess.put(f"{a.key}/{s}/{i}", blob)
            sess.close()
            time.sleep(0.2)
            rss = rss_mib(srv.pid)
            rec.rounds.append({"session": s + 1, "aisd_rss_mib": rss})
            print(f"  after session {s + 1}: {rss:.0f} MiB", flush=True)
        time.sleep(settle_s)
        r1 = rss_mib(srv.pid)
    print(f"aisd VmRSS {r0:.0f} -> {r1:.0f} MiB: +{r1 - r0:.0f} MiB, {(r1 - r0) / a.sessions:.1f} MiB a session")
    rec.results = {"limit_bytes": DEFAULT_MAX_MESSAGE_BYTES, "aisd_rss_start_mib": r0, "aisd_rss_end_mib": r1,
                   "growth_per_session_mib": (r1 - r0) / a.sessions}
    rec.finish(a.json)


if __name__ == "__main__":
    main()
