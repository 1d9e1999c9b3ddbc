"""Params files: the shipped paper.toml is the defaults, every key is documented, bad files are
refused naming the file and the key, and a file's values reach the controller."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from ais.client.controller.main import MainModule
from ais.client.controller.params import (
    SECTIONS,
    ControllerParams,
    ParamsError,
    load_params,
    paper_params_path,
    parse_override,
    shipped_params,
)
from ais.client.controller.params_toml import params_text
from ais.client.controller.profile import resolve_profile
from ais.client.controller.robot import DriveLimits
from ais.client.controller.seedgenes import make_default_genes
from ais.client.ga.evolve import EvolveConfig
from ais.client.ga.jobs import EvalSettings


def test_paper_toml_is_the_defaults_written_out() -> None:
    path = paper_params_path()
    assert load_params(path) == ControllerParams() == ControllerParams.paper()
    from ais.client.controller.params_cli import PAPER_HEADER

    # The shipped file is exactly what its documented command writes.
    assert path.read_text() == params_text(ControllerParams(), header=PAPER_HEADER)
    data = tomllib.loads(path.read_text())
    assert set(data) == set(SECTIONS)
    net = data["network"]
    assert (net["b"], net["k1"], net["k2"], net["k3"], net["phi"], net["n0"], net["rho"]) == (
        200.0, 0.30, 1.85, 0.0, 25.0, 1000.0, 8.0)
    assert data["ga"]["populations"] == 5 and data["ga"]["mutation"] == 0.05 and data["ga"]["rho"] == 1.0


def test_every_key_has_a_reason_and_a_source() -> None:
    lines = paper_params_path().read_text().splitlines()
    keys = [i for i, ln in enumerate(lines) if ln and not ln.startswith(("#", "["))]
    assert len(keys) > 40
    for i in keys:
        assert lines[i - 1].startswith("#") and "]" in lines[i - 1], lines[i]


def test_the_ga_section_matches_the_evolution_defaults() -> None:
    ga, cfg, ev = ControllerParams().ga, EvolveConfig(), EvalSettings()
    assert (ga.populations, ga.size, ga.mutation, ga.generations, ga.patience, ga.complete_fraction, ga.elite,
            ga.rho, ga.initial_score, ga.limits) == (cfg.populations, cfg.size, cfg.mutation, cfg.generations,
                                                     cfg.patience, cfg.complete_fraction, cfg.elite, cfg.rho,
                                                     cfg.initial_score, cfg.limits)
    assert (ga.time_limit_s, ga.replace_below) == (ev.time_limit_s, ev.replace_below)


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "p.toml"
    p.write_text(text)
    return p


def test_unknown_keys_and_out_of_range_values_are_refused_naming_the_key(tmp_path: Path) -> None:
    with pytest.raises(ParamsError, match=r"p\.toml: unknown key 'network\.kk1' \(did you mean 'k1'\?\)"):
        load_params(_write(tmp_path, "[network]\nkk1 = 0.3\n"))
    with pytest.raises(ParamsError, match=r"p\.toml: unknown key 'netwrk'"):
        load_params(_write(tmp_path, "[netwrk]\nk1 = 0.3\n"))
    with pytest.raises(ParamsError, match=r"p\.toml: key 'network\.k3': .*less than or equal to 1"):
        load_params(_write(tmp_path, "[network]\nk3 = 1.5\n"))
    with pytest.raises(ParamsError, match=r"p\.toml: key 'reward\.eta': .*greater than or equal to 0"):
        load_params(_write(tmp_path, "[reward]\neta = -0.1\n"))
    with pytest.raises(ParamsError, match=r"p\.toml: key 'ga\.limits': .*S low 900"):
        load_params(_write(tmp_path, "[ga.limits]\nS = [900, 200]\n"))
    with pytest.raises(ParamsError, match=r"p\.toml: key 'behaviour'.*min_s"):
        load_params(_write(tmp_path, "[behaviour]\nmin_s = 4.0\nmax_s = 3.0\n"))
    with pytest.raises(ParamsError, match=r"period_s"):
        load_params(_write(tmp_path, "period_s = 0.2\n"))
    with pytest.raises(ParamsError, match=r"no such params file"):
        load_params(tmp_path / "missing.toml")
    with pytest.raises(ParamsError, match=r"not valid TOML"):
        load_params(_write(tmp_path, "[network\n"))


def test_a_partial_file_takes_the_defaults_and_round_trips(tmp_path: Path) -> None:
    p = load_params(_write(tmp_path, "[network]\nk1 = 0.6\n[reward]\neta = 0.1\n"))
    assert p.network.k1 == 0.6 and p.reward.eta == 0.1 and p.network.b == 200.0
    assert p.digest() != ControllerParams().digest()
    again = load_params(_write(tmp_path, params_text(p, origins={"network.k1": "by hand"})))
    assert again == p and again.digest() == p.digest()
    assert "[by hand]" in params_text(p, origins={"network.k1": "by hand"})
    assert p.with_values({"network.k1": 0.3, "reward.eta": 0.05}) == ControllerParams()
    with pytest.raises(ValueError, match="no field 'kk1'"):
        p.with_values({"network.kk1": 1.0})


def test_a_file_reaches_the_network_and_the_behaviour_timing(tmp_path: Path) -> None:
    p = load_params(_write(tmp_path, "[network]\nb = 50.0\np_scale = 2.0\nclip_p = true\n"
                                     "[behaviour]\nturn_segment_s = 1.0\n"))
    main = MainModule(make_default_genes(), resolve_profile("pioneer-sim"), DriveLimits(0.095), params=p,
                      rng=np.random.default_rng(0))
    base = MainModule(make_default_genes(), resolve_profile("pioneer-sim"), DriveLimits(0.095),
                      rng=np.random.default_rng(0))
    assert main.network.P == pytest.approx(2.0 * base.network.P)
    assert main._segment_periods == 10 and base._segment_periods == 5
    assert main.network.reinforce(0, 0, -5.0) == 0.0  # clipped at p_min
    assert base.network.reinforce(0, 0, -5.0) < 0.0  # the default, as printed: no bound


def _aisc(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ais.client.cli", *args], capture_output=True, text=True,
                          timeout=120)


def test_aisc_run_refuses_a_bad_params_file_with_code_2(tmp_path: Path) -> None:
    bad = _write(tmp_path, "[network]\nphi = -1\n")
    r = _aisc("run", "idiotypic", "--params", str(bad), "--max-time", "1")
    assert r.returncode == 2
    assert "p.toml: key 'network.phi'" in r.stderr and "Traceback" not in r.stderr


def test_shipped_params_load_by_name_and_an_unknown_name_is_refused(tmp_path: Path) -> None:
    assert "paper" in shipped_params() and load_params("paper") == ControllerParams()
    for name in shipped_params():  # every shipped file is valid
        load_params(name)
    with pytest.raises(ParamsError, match="'nosuch': no such file .*shipped: .*paper"):
        load_params("nosuch")
    r = _aisc("run", "idiotypic", "--params", "nosuch", "--max-time", "1")
    assert r.returncode == 2 and "nosuch" in r.stderr and "Traceback" not in r.stderr


def test_evolve_records_non_default_params_in_its_command() -> None:
    from ais.client.ga.evolve import canonical_command

    cfg = EvolveConfig()
    assert "--params" not in canonical_command(cfg, "g.txt")
    tuned = cfg.model_copy(update={"eval": EvalSettings(controller=ControllerParams().with_values({"reward.eta": 0.1}))})
    assert "--params calibrated.toml --out g.txt" in canonical_command(tuned, "g.txt", "calibrated.toml")


def test_command_line_overrides_parse_to_typed_values_and_validate() -> None:
    assert parse_override("network.clip_p=true") == ("network.clip_p", True)
    assert parse_override("ga.size=3") == ("ga.size", 3) and parse_override("reward.eta=0.1") == ("reward.eta", 0.1)
    assert parse_override("network.fitness=printed") == ("network.fitness", "printed")
    with pytest.raises(ParamsError, match="KEY=VALUE"):
        parse_override("network.clip_p")
    p = ControllerParams().with_values(dict([parse_override("network.k1=0.6"), parse_override("behaviour.max_s=6")]))
    assert p.network.k1 == 0.6 and p.behaviour.max_s == 6.0
