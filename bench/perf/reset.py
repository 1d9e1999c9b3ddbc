"""World resets: milliseconds per ``host.reset(seed)`` per world, over seeds.

    python bench/perf/reset.py [--worlds W1 W2 W3 W4 ...] [--seeds 25] [--first-seed 0]
                               [--rounds 1] [--against PYTHON] [--quick] [--json [FILE]]

Per world, an in-process lockstep core (``open_core``, the world's own robot) is opened with
a seed outside the range (its first build, numba's kernels and caches, is not timed), then
``host.reset(seed)`` is timed for each seed first-seed .. first-seed + seeds - 1: the layout is
drawn and checked, and the engine built. Experiments and calibration reset the world before
most trials, so this is paid hundreds of times a sweep. Rounds take the worlds in turn, and
it prints per world the median and the largest reset [ms] over every round.

``--against PYTHON``: a side by side with another checkout (its interpreter with the package
installed, e.g. one from before a change): each round runs this script once under that
interpreter (A) and once under this one (B), B first in odd rounds, and prints both and the
ratio A / B of the medians per round (the machine's speed drifts) and their median.
``--quick``: two seeds of W4, one round.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from harness import Record, add_options, apply_quick, interleave, machine, machine_line

DEFAULT_WORLDS = ["W1", "W2", "W3", "W4", "W3v0", "B1", "E", "C1", "C2"]


def time_resets(world: str, seeds: range) -> list[float]:
    """[ms] of ``host.reset(seed)`` for each seed, on a fresh in-process core of ``world``."""
    from ais.client.inproc import open_core
    from ais.drivers.sim.world_schema import load_world

    # A seed outside the range: the first reset rebuilds (a world keeps its last layout).
    core = open_core(world, [load_world(world).robot], seed=seeds.stop)
    try:
        out = []
        for seed in seeds:
            t0 = time.perf_counter()
            core.host.reset(seed)
            out.append((time.perf_counter() - t0) * 1e3)
        return out
    finally:
        core.close()


def summary(ms: list[float]) -> dict[str, float]:
    """Median, largest and mean [ms] of resets."""
    return {"resets": len(ms), "median_ms": statistics.median(ms), "max_ms": max(ms),
            "mean_ms": statistics.fmean(ms)}


def _side(python: str, args: argparse.Namespace) -> dict[str, list[float]]:
    """One round of this script under ``python``: world -> [ms] per reset."""
    with tempfile.TemporaryDirectory() as tmp:
        record = Path(tmp) / "record.json"
        cmd = [python, str(Path(__file__).resolve()), "--worlds", *args.worlds, "--seeds", str(args.seeds),
               "--first-seed", str(args.first_seed), "--rounds", "1", "--json", str(record)]
        p = subprocess.run(cmd, capture_output=True, text=True)
        if p.returncode != 0:
            raise SystemExit(f"{' '.join(cmd)} failed:\n{p.stderr[-3000:]}")
        return json.loads(record.read_text())["rounds"][0]


def _root(python: str) -> str:
    """The checkout ``python`` imports the package from."""
    code = "import ais.proto, pathlib; print(pathlib.Path(ais.proto.__file__).parents[1])"
    return subprocess.run([python, "-c", code], capture_output=True, text=True, check=True).stdout.strip()


def _line(name: str, s: dict[str, float]) -> str:
    return f"{name:5s} median {s['median_ms']:8.1f} ms  max {s['max_ms']:8.1f} ms  ({s['resets']} resets)"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--worlds", nargs="+", default=DEFAULT_WORLDS)
    ap.add_argument("--seeds", type=int, default=25, help="resets per world and round, one per seed")
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--against", metavar="PYTHON", default=None,
                    help="interpreter of another checkout: run both side by side, alternating")
    add_options(ap)
    args = apply_quick(ap.parse_args(), worlds=["W4"], seeds=2, rounds=1)
    rec = Record(__file__, args)
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    print(f"machine: {machine_line(rec.start)}; seeds {seeds.start}..{seeds.stop - 1}", flush=True)

    if args.against is None:
        rounds = interleave({w: (lambda w=w: time_resets(w, seeds)) for w in args.worlds}, args.rounds)
        rec.rounds = rounds
        for w in args.worlds:
            s = summary([ms for r in rounds for ms in r[w]])
            rec.results[w] = s
            print(_line(w, s), flush=True)
    else:
        print(f"A: {args.against} ({_root(args.against)})\nB: {sys.executable} ({_root(sys.executable)})",
              flush=True)

        def show(k: int, row: dict[str, dict[str, list[float]]]) -> None:
            print(f"round {k + 1}: " + "  ".join(
                f"{w} A {statistics.median(row['A'][w]):.1f} B {statistics.median(row['B'][w]):.1f} ms"
                for w in args.worlds), flush=True)

        rounds = interleave({"A": lambda: _side(args.against, args), "B": lambda: _side(sys.executable, args)},
                            args.rounds, alternate=True, each=show)
        rec.rounds = rounds
        print(f"{'world':5s} {'A median':>9s} {'A max':>9s} {'B median':>9s} {'B max':>9s}  A / B per round (median)")
        for w in args.worlds:
            a = summary([ms for r in rounds for ms in r["A"][w]])
            b = summary([ms for r in rounds for ms in r["B"][w]])
            med = rec.ratio(w, [statistics.median(r["B"][w]) for r in rounds],
                            [statistics.median(r["A"][w]) for r in rounds])
            per = rec.ratios[w]["per_round"]
            rec.results[w] = {"A": a, "B": b}
            print(f"{w:5s} {a['median_ms']:9.1f} {a['max_ms']:9.1f} {b['median_ms']:9.1f} {b['max_ms']:9.1f}"
                  f"  {', '.join(f'{x:.1f}' for x in per)} ({med:.1f})", flush=True)
    end = machine()
    print(f"machine at the end: {machine_line(end)}")
    rec.finish(args.json)


if __name__ == "__main__":
    main()
