"""Two checkouts side by side: the engine and lockstep benchmarks of each, interleaved.

    python bench/perf/ab_trees.py --a /path/venv-a/bin/python --b /path/venv-b/bin/python [--rounds 4]
                                  [--quick] [--json [FILE]]

Each interpreter must have its own checkout installed (``pip install -e``); each round runs
``bench/perf/engine.py --sim-s 60`` and ``bench/perf/lockstep.py --rounds 1`` of checkout A,
then of B (B first in odd rounds), from the checkout each interpreter imports, and parses what
they print (a checkout from before bench/perf has them as ``bench/bench_engine.py`` and
``bench/bench_lockstep.py``). The machine is shared and its speed drifts, so the ratios are
taken per round and the medians of those are printed. Use it for a before/after of a change in
one sitting. The scripts' own ``--json`` records (bench/perf only) go into this one's rounds.
``--quick``: one round of the engine script's own ``--quick`` only.
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
import subprocess
import tempfile
from pathlib import Path

from harness import Record, add_options, apply_quick, interleave

PATTERNS = {
    "engine W2 x": r"Pioneer.*?step\+sample, whole run:\s+(\d+) x real time",
    "lockstep a us": r"\(a\) engine alone:\s+(\d+) us/step median",
    "lockstep b x": r"\(b\) closed loop tcp:.*?= (\d+) x real time",
    "lockstep b median step us": r"\(b\) closed loop tcp:.*?median step (\d+) us",
    "lockstep p x": r"\(p\) b with --cpu \d+:.*?= (\d+) x real time",
    "lockstep i x": r"\(i\) b in process:.*?= (\d+) x real time",
    "main job in process x": r"\(t\) the main job's W2 trial: in process (\d+) x real time",
}


def _root(python: str) -> Path:
    out = subprocess.run([python, "-c", "import ais.proto, pathlib; print(pathlib.Path(ais.proto.__file__).parents[1])"],
                         capture_output=True, text=True, check=True)
    return Path(out.stdout.strip())


def _scripts(root: Path, quick: bool) -> list[tuple[Path, list[str]]]:
    """The engine and lockstep scripts of a checkout with their options (``quick``: the
    engine's ``--quick`` alone)."""
    perf = root / "bench" / "perf"
    if (perf / "engine.py").exists():
        engine, lockstep = perf / "engine.py", perf / "lockstep.py"
    else:  # a checkout from before bench/ was split (issue 24)
        engine, lockstep = root / "bench" / "bench_engine.py", root / "bench" / "bench_lockstep.py"
    if quick:
        return [(engine, ["--quick"] if engine.parent == perf else ["--sim-s", "2"])]
    return [(engine, ["--sim-s", "60"]), (lockstep, ["--rounds", "1"])]


def _run(python: str, root: Path, quick: bool = False) -> dict:
    """One side's round: the figures of PATTERNS, and under "records" the scripts' own records."""
    text, records = "", []
    for script, args in _scripts(root, quick):
        with tempfile.TemporaryDirectory() as tmp:
            record = Path(tmp) / "record.json"
            more = ["--json", str(record)] if script.parent.name == "perf" else []  # the harness's option
            p = subprocess.run([python, str(script), *args, *more], capture_output=True, text=True, cwd=root)
            if p.returncode != 0:
                raise SystemExit(f"{python} {script} failed: {p.stderr[-2000:]}")
            text += p.stdout
            if record.exists():
                records.append(json.loads(record.read_text()))
    got: dict = {}
    for name, pat in PATTERNS.items():
        m = re.search(pat, text, re.S)
        if m:
            got[name] = float(m.group(1))
    got["records"] = records
    return got


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--a", required=True, help="python of checkout A (e.g. before)")
    ap.add_argument("--b", required=True, help="python of checkout B (e.g. after)")
    ap.add_argument("--rounds", type=int, default=4)
    add_options(ap)
    args = apply_quick(ap.parse_args(), rounds=1)
    rec = Record(__file__, args)
    roots = {"A": _root(args.a), "B": _root(args.b)}
    print(f"A: {roots['A']}\nB: {roots['B']}", flush=True)

    def show(k: int, row: dict[str, dict[str, float]]) -> None:
        line = "  ".join(f"{n}: A {row['A'].get(n, float('nan')):.0f} B {row['B'].get(n, float('nan')):.0f}"
                         for n in PATTERNS)
        print(f"round {k + 1}: {line}", flush=True)

    # A then B, B first in odd rounds
    rounds = interleave({side: (lambda side=side: _run(args.a if side == "A" else args.b, roots[side], args.quick))
                         for side in ("A", "B")}, args.rounds, alternate=True, each=show)
    rec.rounds = rounds
    for name in PATTERNS:
        a = [r["A"][name] for r in rounds if name in r["A"]]
        b = [r["B"][name] for r in rounds if name in r["B"]]
        if a and b:
            med = rec.ratio(name, a, b)
            ratios = rec.ratios[name]["per_round"]
            rec.results[name] = {"A_median": statistics.median(a), "B_median": statistics.median(b)}
            print(f"{name:28s} A median {statistics.median(a):7.0f}  B median {statistics.median(b):7.0f}"
                  f"  B/A per round {', '.join(f'{r:.2f}' for r in ratios)} (median {med:.2f})")
    rec.finish(args.json)


if __name__ == "__main__":
    main()
