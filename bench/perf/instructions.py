"""Instructions per step of the main job's in-process W2 trial, counted by valgrind: an A/B
that the shared machine's speed does not move.

    python bench/perf/instructions.py [--a OLD/bin/python] [--b NEW/bin/python] [--trials N]
                                      [--no-prime] [--quick] [--json [FILE]]

(``--trials`` defaults to 3.)

Wall-clock A/B on this 2-core VM moves by 15 % between rounds of the same code (ab_trees.py's
engine part, the same code on both sides, gave B/A 0.85-0.98 on 23 December), more than most
changes to the step. Instructions executed do not depend on the host's load or clock: this
script runs, under ``valgrind --tool=cachegrind --cache-sim=no``, a process that opens the
main job's in-process server (W2, one Pioneer, seed 0, the shipped genes and params), runs
its trial once (the cold one: numba's cache, first allocations), then ``--trials`` more, and
once more with no more; the difference of the two counts over the steps of those trials is
the instructions of one warm step. Each interpreter runs the checkout it imports (``pip
install -e``); the two checkouts are counted side by side (two processes, two cores).

What it does not see: cache misses, branch mispredictions and the memory system, which
separate instructions from time (a cold step costs about 1.5 x a warm one in the loop, see
lockstep.py's (a)). It is the measure of how much work a step does, not of how long it takes;
lockstep.py measures that. PYTHONHASHSEED is fixed so both counts of one checkout run the
same dict layouts; what still varies (addresses, the files numba's cache reads at start-up)
moved the count of the same checkout by about 1 % a step with one warm trial (449,179 and
455,042 on 23 December), which the default of three spreads over three times the steps.

``--prime`` (the default) first runs each checkout once uncounted: valgrind's virtual CPU
differs from the host's, so numba's cache misses on the first run under it and compiles the
kernels (tens of billions of instructions, several minutes). ``--quick``: a 60 s trial limit
(600 steps) instead of the whole trial, one checkout; a smoke test.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from harness import Record, add_options

_CHILD = r"""
import sys
from ais.client.embedded import open_embedded
from ais.client.trial import TrialSpec, run_trial
limit = float(sys.argv[2])
spec = TrialSpec(robot="pioneer", controller="idiotypic", seed=0, **({"max_time_s": limit} if limit > 0 else {}))
with open_embedded("W2", ["pioneer"], seed=0, transport="inproc") as emb:
    r = run_trial(emb.client, spec)  # the cold trial, in both counts
    steps = 0
    for _ in range(int(sys.argv[1])):
        r = run_trial(emb.client, spec)
        steps += r.steps
print("RESULT", steps, round(r.time_s, 6), r.collisions, r.selections, flush=True)
"""

_REFS = re.compile(r"I\s+refs:\s+([\d,]+)")


def counted(cmd: list[str], out: Path) -> tuple[int, str]:
    """(instructions, the RESULT line it printed) of ``cmd`` run under cachegrind."""
    env = {**os.environ, "PYTHONHASHSEED": "0"}
    proc = subprocess.run(["valgrind", "--tool=cachegrind", "--cache-sim=no", f"--cachegrind-out-file={out}", *cmd],
                          capture_output=True, text=True, env=env, check=False)
    got = _REFS.search(proc.stderr)
    result = next((ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT")), None)
    if proc.returncode != 0 or got is None or result is None:
        raise SystemExit(f"{cmd[0]} under valgrind failed (exit {proc.returncode}):\n{proc.stderr[-2000:]}")
    return int(got.group(1).replace(",", "")), result


def _count(python: str, trials: int, limit_s: float, work: Path, tag: str) -> tuple[int, str]:
    """(instructions, the child's RESULT line) of one trial process under cachegrind."""
    return counted([python, "-c", _CHILD, str(trials), str(limit_s)], work / f"cg.{tag}")


def per_step(python: str, trials: int, limit_s: float, prime: bool, work: Path, tag: str) -> dict[str, object]:
    """Instructions of one warm step of ``python``'s checkout, and what the counts were."""
    if prime:
        _count(python, 0, limit_s, work, f"{tag}.prime")
    base, _ = _count(python, 0, limit_s, work, f"{tag}.0")
    more, result = _count(python, trials, limit_s, work, f"{tag}.{trials}")
    steps = int(result.split()[1])
    if more <= base:  # the shorter count did work the longer did not: numba compiled in it
        raise SystemExit(f"{python}: the count without more trials ({base:,}) is not below the one with them"
                         f" ({more:,}): numba compiled its kernels in the first (run without --no-prime)")
    return {"python": python, "instructions_base": base, "instructions_more": more, "steps": steps,
            "per_step": (more - base) / steps, "result": result}


def _real(python: str) -> str:
    """The interpreter itself, as it names itself (valgrind follows no pyenv shim script; a
    venv's interpreter stays the venv's, with its checkout)."""
    return subprocess.run([python, "-c", "import sys; print(sys.executable)"], capture_output=True, text=True,
                          check=True).stdout.strip()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--a", help="python of checkout A (e.g. before); without it only B is counted")
    ap.add_argument("--b", default=sys.executable, help="python of checkout B (default: this one)")
    ap.add_argument("--trials", type=int, default=3, help="warm trials in the longer count")
    ap.add_argument("--no-prime", dest="prime", action="store_false", help="skip the uncounted first run")
    args = add_options(ap).parse_args()
    if shutil.which("valgrind") is None:
        raise SystemExit("valgrind not found (Debian: apt install valgrind)")
    limit_s = 60.0 if args.quick else 0.0
    if args.quick:
        args.a = None
    rec = Record(__file__, args)
    sides = {"B": _real(args.b)} if args.a is None else {"A": _real(args.a), "B": _real(args.b)}
    with tempfile.TemporaryDirectory() as tmp, ThreadPoolExecutor(len(sides)) as pool:
        futures = {tag: pool.submit(per_step, py, args.trials, limit_s, args.prime, Path(tmp), tag)
                   for tag, py in sides.items()}
        got = {tag: f.result() for tag, f in futures.items()}
    for tag, g in got.items():
        print(f"{tag}: {g['python']}: {g['per_step']:,.0f} instructions a warm step over {g['steps']} steps"
              f" ({g['instructions_more']:,} - {g['instructions_base']:,}); {g['result']}")
    rec.results = got
    if "A" in got:
        a, b = got["A"], got["B"]
        same = a["result"] == b["result"]
        ratio = b["per_step"] / a["per_step"]  # type: ignore[operator]
        rec.results["ratio"] = ratio
        rec.results["same_result"] = same
        print(f"B/A {ratio:.3f} instructions a step; same trial result: {same}")
    rec.finish(args.json)


if __name__ == "__main__":
    main()
