"""aisc calibrate: on a small budget it writes a params file whose measured e is the e it
printed, records where every value comes from, and refuses bad input with code 2."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from ais.client.calibrate.search import CalibrationSpec, TrialPool, calibration_seed, measure
from ais.client.controller.params import ControllerParams, load_params
from ais.client.trial import load_genes


def _aisc(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ais.client.cli", *args], capture_output=True, text=True,
                          timeout=600)


def test_a_small_calibration_writes_params_whose_e_is_what_it_printed(tmp_path: Path) -> None:
    out = tmp_path / "cal.toml"
    r = _aisc("calibrate", "--target-e", "0.75", "--band", "0.05", "--world", "W4", "--runs", "2", "--budget", "2",
              "--max-time", "40", "--knob", "reward.eta=0.02:0.4", "--knob", "network.phi=5:200", "--workers", "2",
              "--out", str(out), "--json")
    assert r.returncode in (0, 1), r.stderr  # 1: the budget ran out before the band, still written
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    printed = float(r.stdout.split("mean e = ")[1].split()[0])
    assert printed == pytest.approx(summary["mean_e"], abs=5e-5)
    assert summary["candidates"] == 2 and summary["trials"] == 2
    params = load_params(out)
    assert params.reward.eta == summary["values"]["reward.eta"] and params.network.phi == summary["values"]["network.phi"]
    # Every other parameter is the default, and the file says where each value comes from.
    assert params.with_values({"reward.eta": 0.05, "network.phi": 25.0}) == ControllerParams()
    text = out.read_text()
    assert text.startswith("# Calibrated by: aisc calibrate --target-e 0.75 --band 0.05 --world W4 --runs 2")
    assert "calibrated: mean e" in text and "[paper, section 5.1]" in text
    # Measured again on the same calibration trials, the written params give the printed e.
    spec = CalibrationSpec(target_e=0.75, band=0.05, worlds=("W4",), runs=2, max_time_s=40.0)
    with TrialPool(2) as pool:
        mean_e, es, _ = measure(params, spec, load_genes(None), pool)
    assert mean_e == pytest.approx(summary["mean_e"], abs=1e-12)
    assert len(es) == 2


def test_calibration_seeds_are_not_the_experiments() -> None:
    spec = CalibrationSpec(worlds=("W1", "W2"), runs=3, seed=0)
    seeds = [s for _, s in spec.trials()]
    assert len(set(seeds)) == 6 and seeds[0] == calibration_seed(0, "W1", 0)
    assert calibration_seed(1, "W1", 0) != seeds[0]


def test_bad_input_is_refused_with_code_2(tmp_path: Path) -> None:
    r = _aisc("calibrate", "--knob", "network.kk1=0.1:1", "--out", str(tmp_path / "x.toml"))
    assert r.returncode == 2 and "network.kk1" in r.stderr and "Traceback" not in r.stderr
    r = _aisc("calibrate", "--knob", "network.k1=1:0.1", "--out", str(tmp_path / "x.toml"))
    assert r.returncode == 2 and "low < high" in r.stderr
    r = _aisc("calibrate", "--band", "0", "--out", str(tmp_path / "x.toml"))
    assert r.returncode == 2 and "band" in r.stderr
    r = _aisc("calibrate", "--target-e", "2", "--out", str(tmp_path / "x.toml"))
    assert r.returncode == 2 and r.stderr.strip() == (
        "aisc calibrate: error: --target-e 2.0: input should be less than or equal to 1")  # no pydantic dump
    assert not (tmp_path / "x.toml").exists()


def test_the_search_screens_each_knob_then_walks_to_the_band() -> None:
    # e rising with log k2 and log phi (a made-up surface, so the search itself is what is
    # tested): the base gives e near 0.2 and the band needs both knobs 10-20 times larger.
    import math

    from ais.client.calibrate.search import search_knobs

    def evaluate(v: dict[str, float]) -> tuple[float, list[float], int]:
        z = 0.5 * math.log(v["k2"] / 1.85) + 0.5 * math.log(v["phi"] / 25.0) + 0.0 * v["b"]
        e = 1.0 / (1.0 + math.exp(-(z - 2.5)))
        return e, [e], 1

    knobs = {"k2": (0.2, 200.0), "phi": (5.0, 1000.0), "b": (20.0, 2000.0)}
    base = {"k2": 1.85, "phi": 25.0, "b": 200.0}
    best, history = search_knobs(evaluate, knobs, base, target_e=0.75, band=0.05, budget=12, seed=0)
    assert history[0].values == base
    # The screening: each knob alone, a factor of 4 up.
    for c, key in zip(history[1:4], ["k2", "phi", "b"]):
        assert [k for k in base if c.values[k] != base[k]] == [key]
        assert c.values[key] == pytest.approx(4 * base[key], rel=1e-3)
    assert abs(best.mean_e - 0.75) <= 0.05 and history[-1] is best and len(history) <= 7
    assert all(abs(c.mean_e - 0.75) > 0.05 for c in history[:-1])
    assert all(lo <= c.values[k] <= hi for c in history for k, (lo, hi) in knobs.items())
    # b does not move e, so the walk leaves it where it was.
    assert best.values["b"] == 200.0


def test_an_unreachable_band_spends_the_budget_and_returns_the_nearest() -> None:
    from ais.client.calibrate.search import search_knobs

    def evaluate(v: dict[str, float]) -> tuple[float, list[float], int]:
        e = min(0.3, 0.1 + 0.01 * v["eta"])  # never reaches 0.75
        return e, [e], 1

    best, history = search_knobs(evaluate, {"eta": (0.01, 10.0)}, {"eta": 0.05}, target_e=0.75, band=0.1,
                                 budget=6, seed=0)
    assert len(history) == 6 and best.mean_e == max(c.mean_e for c in history)
