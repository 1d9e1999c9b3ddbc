"""Golden layouts: every built-in world, seeds 0-24, built bit for bit as when the digests were
taken (tests/data/layout_digests.json).

The digest is a sha256 over every field of the Layout, walked generically (a field added to
the dataclass is covered without touching this file): arrays by dtype, shape and bytes,
floats by their IEEE bits, so a layout that moves by one ulp fails. Regenerate the file only
for a change that is meant to move layouts:

    python tests/drivers/test_sim_layout_golden.py --write
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import struct
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ais.drivers.sim.layout import Layout
from ais.drivers.sim.layout_builder import build_layout
from ais.drivers.sim.world_schema import builtin_worlds, load_world

DIGESTS = Path(__file__).resolve().parents[1] / "data" / "layout_digests.json"
SEEDS = range(25)


def _feed(h: Any, x: Any) -> None:
    """Feed x into the hash h with a type tag, so different values never give the same bytes."""
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        h.update(f"dc:{type(x).__name__}:".encode())
        for f in dataclasses.fields(x):
            h.update(f"{f.name}=".encode())
            _feed(h, getattr(x, f.name))
    elif isinstance(x, np.ndarray):
        a = np.ascontiguousarray(x)
        h.update(f"nd:{a.dtype.str}:{a.shape}:".encode())
        h.update(a.tobytes())
    elif isinstance(x, np.generic):
        h.update(f"np:{x.dtype.str}:".encode())
        h.update(x.tobytes())
    elif isinstance(x, bool) or x is None:
        h.update(f"{x!r};".encode())
    elif isinstance(x, int):
        h.update(f"int:{x};".encode())
    elif isinstance(x, float):
        h.update(b"f:" + struct.pack("<d", x))
    elif isinstance(x, str):
        b = x.encode()
        h.update(f"str:{len(b)}:".encode() + b)
    elif isinstance(x, (list, tuple)):
        h.update(f"{type(x).__name__}:{len(x)}:".encode())
        for v in x:
            _feed(h, v)
    elif isinstance(x, dict):
        h.update(f"dict:{len(x)}:".encode())
        for k in sorted(x, key=repr):
            _feed(h, k)
            _feed(h, x[k])
    else:
        raise TypeError(f"no digest for {type(x).__name__}: add it to _feed")


def layout_digest(layout: Layout) -> str:
    """sha256 of every field of the layout (meta's source path by file name: checkouts differ)."""
    meta = dict(layout.meta)
    if meta.get("source"):
        meta["source"] = Path(str(meta["source"])).name
    h = hashlib.sha256()
    _feed(h, dataclasses.replace(layout, meta=meta))
    return h.hexdigest()


def digests(world: str, seeds: range = SEEDS) -> dict[str, str]:
    """Seed (as text) -> digest of the built-in world's layout."""
    w = load_world(world)
    return {str(s): layout_digest(build_layout(w, s)) for s in seeds}


def _golden() -> dict[str, dict[str, str]]:
    return json.loads(DIGESTS.read_text())["worlds"]


def test_every_world_has_digests() -> None:
    """A world added to ais.worlds gets its digests too."""
    assert sorted(_golden()) == sorted(builtin_worlds())


CHUNK = 5  # seeds per test: the densest worlds (C1, C2) take seconds for 25


@pytest.mark.parametrize("world,first", [pytest.param(w, s, id=f"{w}-seeds{s}-{s + CHUNK - 1}")
                                         for w in sorted(builtin_worlds()) for s in SEEDS[::CHUNK]])
def test_layouts_unchanged(world: str, first: int) -> None:
    want = _golden()[world]
    got = digests(world, range(first, first + CHUNK))
    changed = [s for s in got if got[s] != want[s]]
    assert not changed, f"{world}: layouts of seeds {', '.join(changed)} changed"


def test_every_seed_is_tested() -> None:
    assert [str(s) for s in SEEDS] == sorted(_golden()["W4"], key=int) and len(SEEDS) % CHUNK == 0


def test_digest_sees_one_bit() -> None:
    """One ulp in one coordinate, or a field's type, changes the digest."""
    lay = build_layout(load_world("W4"), 0)
    base = layout_digest(lay)
    segs = lay.segments.copy()
    segs[3, 1] = np.nextafter(segs[3, 1], np.inf)
    assert layout_digest(dataclasses.replace(lay, segments=segs)) != base
    x, y, a = lay.starts[1]
    assert layout_digest(dataclasses.replace(lay, starts=[lay.starts[0], (x, y, np.float64(a))])) != base
    assert layout_digest(dataclasses.replace(lay, meta={**lay.meta, "seed": 1})) != base


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        raise SystemExit(__doc__)
    DIGESTS.write_text(json.dumps({
        "about": "sha256 of each built-in world's Layout per seed (tests/drivers/test_sim_layout_golden.py)",
        "worlds": {w: digests(w) for w in sorted(builtin_worlds())},
    }, indent=1) + "\n")
    print(f"wrote {DIGESTS}")
