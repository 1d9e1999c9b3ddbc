"""One-at-a-time sweep of the GA's open choices: each setting evolves its own genes, then runs trials.

    python bench/analysis/sweep_ga.py --out-dir runs/sweep_ga [--seeds 1 2] [--evolve-seed 1]
        [--reference-seeds 2 3] [--set KEY=V ...] [--workers 2] [--quick]

The GA's choices that the paper leaves open (``[ga]`` and ``[ga.limits]`` marked "this
implementation" in paper.toml) act on the Pioneer only through the genes they evolve. So for
every setting this runs ``aisc evolve --params <setting>.toml --seed S`` (the public command; the
params file is paper.toml's values with the one key changed), then both controllers on W1-W4 with
the sweep's trial seeds and those genes, and prints the row of ``sweep_params.py`` plus the
evolution's wall time, generations and best costs, and what the genes give the network: in how
many of the 8 columns the antigenic set (the column's best score) holds an idiotope anywhere
(without one, eq. (2) stimulates nobody), and how many of the 40 scores sit at 100. Reference
rows come first: the shipped genes (which ``aisc evolve --seed 1`` reproduces) and the same base
evolved with other seeds, whose differences are the spread one evolution seed alone gives. Genes
and trial results already in ``--out-dir`` are reused, so an interrupted sweep resumes where it
stopped and a finished one reprints its table (delete the directory to measure again).
``--quick``: the shipped genes' row and ``ga.elite = 0`` evolved 5 x 2 for one generation of
5 s runs on one worker, W1, seed 1, 10 s trials, one worker.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import subprocess
import sys
import time
from pathlib import Path

from common import SWEEP_HEADER, SweepTrial, add_quick, apply_quick, run_sweep_trial, sweep_row

# Values beside the base for each open choice (the base's value in the comment). The cap on
# generations gets two: it is what ends every population of the base (docs/fidelity.md).
DEFAULT_SWEEP: list[tuple[str, object]] = [
    ("ga.generations", 5),  # 10
    ("ga.generations", 20),
    ("ga.patience", 1),  # 2
    ("ga.complete_fraction", 0.6),  # 0.8
    ("ga.elite", 0),  # 1
    ("ga.initial_score", 75.0),  # 50
    ("ga.replace_below", 10.0),  # 25
    ("ga.time_limit_s", 150.0),  # 300
    ("ga.limits.S", [400, 900]),  # [200, 900]
]


def genes_structure(genes: Path | None) -> str:
    """Two table cells: columns whose antigenic set holds an idiotope; scores at 100."""
    import numpy as np

    from ais.client.controller.genes import default_genes_path, read_genes
    from ais.client.controller.network import ImmuneNetwork
    from ais.client.controller.params import NetworkParams

    seq = read_genes(genes if genes is not None else default_genes_path())
    net = ImmuneNetwork(seq, NetworkParams(), rng=np.random.default_rng(0))
    antigenic = np.argmax(net.P, axis=0)  # per column, the set with the best score
    holds = net.I.any(axis=1)  # per set: holds the idiotope in some column
    scores = seq.scores()
    return f" {int(holds[antigenic].sum())}/8 | {int((scores >= 100).sum())}/{scores.size} |"


def _slug(key: str, v: object) -> str:
    text = "-".join(str(x) for x in v) if isinstance(v, list) else str(v)
    return f"{key}={text}".replace("/", "_")


def _evolve(aisc: Path, params_file: Path, digest: str, genes: Path, seed: int,
            more: tuple[str, ...] = ()) -> tuple[dict, bool]:
    """``aisc evolve`` for one setting (``more``: further options): its JSON summary (kept
    beside the genes), and whether the genes were already there."""
    summary_file = genes.with_suffix(".json")
    if genes.exists() and summary_file.exists():
        head = genes.read_text().split("# antigen", 1)[0]
        # Reuse only genes made by this setting and seed (the header names both).
        if f" --seed {seed} " in head and f"params sha256 {digest}" in head:
            return json.loads(summary_file.read_text()), True
        raise SystemExit(f"{genes}: made by another setting or seed; delete it or use another --out-dir")
    cmd = [str(aisc), "evolve", "--params", str(params_file), "--seed", str(seed), "--out", str(genes), "--json",
           *more]
    if Path(f"{genes}.ckpt.json").exists():  # an interrupted evolution: go on from it
        cmd.append("--resume")
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited {done.returncode}: {done.stderr.strip()[-2000:]}")
    summary = json.loads(done.stdout.strip().splitlines()[-1])
    summary_file.write_text(json.dumps(summary))
    return summary, False


def _evolution_cells(summary: dict | None) -> str:
    if summary is None:
        return " shipped | - | - |"
    gens = "/".join(str(g) for g in summary["generations"])
    best = "/".join(f"{b:.0f}" for b in summary["best_fitness"])
    return f" {summary['total_wall_seconds'] / 60:.1f} min | {gens} | {best} |"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out-dir", type=Path, required=True, help="params files, genes and summaries")
    ap.add_argument("--worlds", nargs="+", default=["W1", "W2", "W3", "W4"])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--evolve-seed", type=int, default=1, help="seed of every setting's evolution")
    ap.add_argument("--reference-seeds", type=int, nargs="*", default=[2, 3],
                    help="other evolution seeds of the base (the spread of one seed)")
    ap.add_argument("--set", nargs="*", default=None, metavar="KEY=V")
    ap.add_argument("--workers", type=int, default=2)
    add_quick(ap, "the shipped genes and ga.elite = 0 (evolved 5 x 2, one generation of 5 s runs) in W1, seed 1,"
                  " 10 s trials")
    a = apply_quick(ap.parse_args(argv), worlds=["W1"], seeds=[1], reference_seeds=[], set=["ga.elite=0"], workers=1)
    from ais.client.controller.params import ControllerParams, parse_override
    from ais.client.controller.params_toml import params_text

    aisc = Path(sys.executable).parent / "aisc"
    a.out_dir.mkdir(parents=True, exist_ok=True)
    base = ControllerParams.paper()
    max_time_s = None
    if a.quick:
        base = base.with_values({"ga.size": 2, "ga.generations": 1, "ga.time_limit_s": 5.0})
        max_time_s = 10.0
    # KEY=V as every override is read, and KEY=[lo, hi] for an attribute limit
    sweep = DEFAULT_SWEEP if a.set is None else [
        (k, json.loads(kv.split("=", 1)[1]) if isinstance(v, str) and v.startswith("[") else v)
        for kv in a.set for k, v in [parse_override(kv)]]
    # (row name, params, evolution seed or None for the shipped genes, file stem)
    settings: list[tuple[str, ControllerParams, int | None, str]] = [("base (shipped genes)", base, None, "base-shipped")]
    for seed in a.reference_seeds:
        settings.append((f"base, `aisc evolve --seed {seed}`", base, seed, f"base-seed{seed}"))
    for key, v in sweep:
        settings.append((f"`{key} = {v}`", base.with_values({key: v}), a.evolve_seed, _slug(key, v)))
    per = len(a.worlds) * 2 * len(a.seeds)
    print(f"{len(settings)} rows: the base's genes evolved with seeds 1 (shipped), {a.reference_seeds}, then"
          f" each setting's with seed {a.evolve_seed}; {per} trials each ({', '.join(a.worlds)}, seeds"
          f" {a.seeds}); base paper.toml", flush=True)
    print(SWEEP_HEADER + " evolution wall | generations per population | best t + c per population |"
          " antigenic set holds an idiotope | scores at 100 |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    with mp.get_context("spawn").Pool(a.workers) as pool:
        for name, params, seed, slug in settings:
            if a.quick:  # its own files: a quick run never feeds a real one's cache
                slug = f"quick-{slug}"
            genes = None
            summary = None
            if seed is not None:
                pf = a.out_dir / f"{slug}.toml"
                pf.write_text(params_text(params, header=f"bench/analysis/sweep_ga.py setting {name}"))
                genes = a.out_dir / f"{slug}.txt"
                t0 = time.monotonic()
                summary, reused = _evolve(aisc, pf, params.digest(), genes, seed,
                                          ("--workers", "1") if a.quick else ())
                print(f"  {'reused' if reused else 'evolved'} {genes} ({time.monotonic() - t0:.0f} s)",
                      file=sys.stderr, flush=True)
            jobs = [SweepTrial(w, c, s, params, genes, max_time_s)
                    for w in a.worlds for c in ("idiotypic", "rl") for s in a.seeds]
            cached = a.out_dir / f"{slug}.trials.{'-'.join(a.worlds)}.seeds{'-'.join(map(str, a.seeds))}.json"
            if cached.exists():
                rows = json.loads(cached.read_text())
            else:
                rows = pool.map(run_sweep_trial, jobs, chunksize=1)
                cached.write_text(json.dumps(rows))
            print(sweep_row(name, rows) + _evolution_cells(summary) + genes_structure(genes), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
