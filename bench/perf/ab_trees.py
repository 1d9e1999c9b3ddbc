"""Two checkouts side by side: the engine and lockstep benchmarks of each, interleaved.

    python bench/bench_ab_trees.py --a /path/venv-a/bin/python --b /path/venv-b/bin/python [--rounds 4]

Each interpreter must have its own checkout installed (``pip install -e``); each round runs
``bench_engine.py --sim-s 60`` and ``bench_lockstep.py --rounds 1`` of checkout A, then of B
(B first in odd rounds), from the checkout each interpreter imports, and parses what they
print. The machine is shared and its speed drifts, so the ratios are taken per round and the
medians of those are printed. Use it for a before/after of a change in one sitting.
"""

from __future__ import annotations

import argparse
import re
import statistics
import subprocess
from pathlib import Path

PATTERNS = {
    "engine W2 x": r"Pioneer.*?step\+sample, whole run:\s+(\d+) x real time",
    "lockstep b x": r"\(b\) closed loop tcp:.*?= (\d+) x real time",
    "lockstep b median step us": r"\(b\) closed loop tcp:.*?median step (\d+) us",
    "lockstep p x": r"\(p\) b with --cpu \d+:.*?= (\d+) x real time",
}


def _root(python: str) -> Path:
    out = subprocess.run([python, "-c", "import ais.proto, pathlib; print(pathlib.Path(ais.proto.__file__).parents[1])"],
                         capture_output=True, text=True, check=True)
    return Path(out.stdout.strip())


def _run(python: str, root: Path) -> dict[str, float]:
    text = ""
    for script, args in (("bench_engine.py", ["--sim-s", "60"]), ("bench_lockstep.py", ["--rounds", "1"])):
        p = subprocess.run([python, str(root / "bench" / script), *args], capture_output=True, text=True, cwd=root)
        if p.returncode != 0:
            raise SystemExit(f"{python} {script} failed: {p.stderr[-2000:]}")
        text += p.stdout
    got = {}
    for name, pat in PATTERNS.items():
        m = re.search(pat, text, re.S)
        if m:
            got[name] = float(m.group(1))
    return got


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--a", required=True, help="python of checkout A (e.g. before)")
    ap.add_argument("--b", required=True, help="python of checkout B (e.g. after)")
    ap.add_argument("--rounds", type=int, default=4)
    args = ap.parse_args()
    roots = {"A": _root(args.a), "B": _root(args.b)}
    print(f"A: {roots['A']}\nB: {roots['B']}", flush=True)
    res: dict[str, list[dict[str, float]]] = {"A": [], "B": []}
    for k in range(args.rounds):
        order = ("A", "B") if k % 2 == 0 else ("B", "A")
        for side in order:
            res[side].append(_run(args.a if side == "A" else args.b, roots[side]))
        line = "  ".join(f"{n}: A {res['A'][-1].get(n, float('nan')):.0f} B {res['B'][-1].get(n, float('nan')):.0f}"
                         for n in PATTERNS)
        print(f"round {k + 1}: {line}", flush=True)
    for name in PATTERNS:
        a = [r[name] for r in res["A"] if name in r]
        b = [r[name] for r in res["B"] if name in r]
        ratios = [y / x for x, y in zip(a, b)]
        if ratios:
            print(f"{name:28s} A median {statistics.median(a):7.0f}  B median {statistics.median(b):7.0f}"
                  f"  B/A per round {', '.join(f'{r:.2f}' for r in ratios)} (median {statistics.median(ratios):.2f})")


if __name__ == "__main__":
    main()
