"""One-at-a-time sweep of the controller's open choices: their effect on e and on task time.

    python bench/analysis/sweep_params.py [--params BASE] [--worlds W1 W2 W3 W4] [--seeds 1 2 3 4]
        [--set KEY=V1,V2 ...] [--workers 2] [--quick]

From the base params (default: paper.toml's values), each key is set to each of its values in
turn, all else kept; for every setting, both controllers run in every world with every seed
(the same seeds for every setting), and a Markdown row gives the mean idiotypic e, the median
task time (failures at the limit) and median collisions of each controller and the completed
share. ``--set`` replaces the default list of choices; a value ``x0.5`` means half the base's.
The base row comes first. ``--quick``: the base and one setting, W1, seed 1, 10 s trials.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import sys
from pathlib import Path

from common import SWEEP_HEADER, SweepTrial, add_quick, apply_quick, run_sweep_trial, sweep_row

# The choices the paper leaves open (docs/fidelity.md), one or two values each beside the base.
DEFAULT_SWEEP: dict[str, list[object]] = {
    "network.p_scale": ["x0.5", "x2"],
    "network.clip_p": [True],
    "network.floor_n": [False],
    "network.select_after_update": [False],
    "network.fitness": ["printed"],
    "behaviour.min_s": [1.0],
    "behaviour.max_s": [1.5, 6.0],
    "behaviour.danger_ends": [False],
    "behaviour.turn_segment_s": [0.2, 1.0],
    "reward.eta": ["x0.5", "x2"],
    "reward.w_progress": [0.0, 1.0],
    "reward.v_seen": [0.25, 1.0],
    "reward.w_collision": [0.0, 1.0],
    "reward.v_collision": [-0.25],
    "reward.v_obstacle": [0.0],
    "reward.w_approach": [0.0],
    "reward.w_no_escape": [0.0],
    "reward.w_stall": [0.0],
    "reward.w_goal": [0.0],
    "drive.clamp": [False],
    "drive.max_speed_mps": [0.25],
    "drive.max_yaw_rate_radps": [0.8],
}


def _relative(base: object, key: str, v: object) -> object:
    """'x0.5' means half the base's value (for knobs a calibration may have moved)."""
    if not (isinstance(v, str) and v.startswith("x")):
        return v
    from ais.client.controller.dotted import get_dotted

    return float(f"{float(get_dotted(base, key, 'sweep key')) * float(v[1:]):.4g}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--params", type=Path)
    ap.add_argument("--worlds", nargs="+", default=["W1", "W2", "W3", "W4"])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4])
    ap.add_argument("--set", nargs="*", default=None, metavar="KEY=V1,V2")
    ap.add_argument("--workers", type=int, default=2)
    add_quick(ap, "the base and behaviour.min_s = 1.0 in W1, seed 1, 10 s trials, one worker")
    a = apply_quick(ap.parse_args(argv), worlds=["W1"], seeds=[1], set=["behaviour.min_s=1.0"], workers=1)
    max_time_s = 10.0 if a.quick else None
    from ais.client.controller.params import parse_value, resolve_params

    base = resolve_params(a.params)
    sweep = DEFAULT_SWEEP if a.set is None else {
        kv.split("=")[0]: [parse_value(v) for v in kv.split("=", 1)[1].split(",")] for kv in a.set}
    settings: list[tuple[str, object, object]] = [("base", "", base)]
    for key, values in sweep.items():
        for v in values:
            v = _relative(base, key, v)
            settings.append((key, v, base.with_values({key: v})))
    jobs = [SweepTrial(w, c, s, p, None, max_time_s)
            for _, _, p in settings for w in a.worlds for c in ("idiotypic", "rl") for s in a.seeds]
    per = len(a.worlds) * 2 * len(a.seeds)
    print(f"{len(settings)} settings x {per} trials ({', '.join(a.worlds)}, seeds {a.seeds}), base"
          f" {'paper.toml' if a.params is None else a.params}", flush=True)
    print(SWEEP_HEADER)
    print("|---|---|---|---|---|---|")
    with mp.get_context("spawn").Pool(a.workers) as pool:
        # One queue for all settings (ordered results): no worker idles at a setting's end
        # while the other finishes a 900 s trial.
        results = pool.imap(run_sweep_trial, jobs, chunksize=1)
        for k, (key, v, _) in enumerate(settings):
            rows = [next(results) for _ in range(per)]
            name = "base" if key == "base" else f"`{key} = {str(v).lower() if isinstance(v, bool) else v}`"
            print(sweep_row(name, rows), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
