"""The generic main module driven by proxy-like objects: behaviour timing, scoring, collisions,
determinism, and the same code on an e-puck and a Pioneer profile."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest

from ais.client.controller.antigen import Antigen
from ais.client.controller.seedgenes import make_default_genes
from ais.client.controller.main import ControllerParams, MainModule
from ais.client.controller.profile import resolve_profile
from ais.client.controller.robot import DriveLimits, RobotModule

GENES = make_default_genes()  # the template sequence (the shipped one is evolved)


@dataclass
class Pos:
    """position2d-like: pose, stall and the last set-point."""

    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0
    stall: bool = False
    sent: list[tuple[float, float]] = field(default_factory=list)

    def set_speed(self, v: float, w: float) -> None:
        self.sent.append((v, w))


@dataclass
class Sonar:
    ranges: np.ndarray = field(default_factory=lambda: np.full(16, 5.0))

    @property
    def range_values(self) -> tuple[float, ...]:
        """What SonarProxy.range_values gives: the ranges as Python floats."""
        return tuple(np.asarray(self.ranges, dtype=float).tolist())


@dataclass
class Ir:
    raw: np.ndarray = field(default_factory=lambda: np.full(8, 60.0))

    @property
    def raw_values(self) -> tuple[float, ...]:
        """What IrProxy.raw_values gives: the raw readings as Python floats."""
        return tuple(np.asarray(self.raw, dtype=float).tolist())


@dataclass
class Blob:
    color: int
    area: int
    x: int


@dataclass
class Camera:
    blobs: list = field(default_factory=list)
    width: int = 80
    height: int = 60


def _pioneer(kind: str = "idiotypic", seed: int = 0):
    prof = resolve_profile("pioneer-sim")
    pos, sonar, cam = Pos(), Sonar(), Camera()
    io = RobotModule(profile=prof, position=pos, ranger=sonar, blobfinder=cam, target_color=0x0000FF)
    main = MainModule(GENES, prof, DriveLimits(0.095, 0.5, np.pi / 2), kind=kind, rng=np.random.default_rng(seed))  # type: ignore[arg-type]
    return main, io, pos, sonar, cam


def _tick(main: MainModule, io: RobotModule, t: float) -> tuple[float, float]:
    v, w = main.step(io.read(t))
    io.set_speed(v, w)
    return v, w


def test_a_steady_antigen_is_rescored_every_max_s() -> None:
    main, io, *_ = _pioneer()
    for k in range(61):  # t = 0.0 .. 6.0 s
        _tick(main, io, k * 0.1)
    assert main.selections == 3  # at 0, 3 and 6 s
    assert main.antigen is Antigen.TARGET_UNSEEN and main.antigen_counts[0] == 61


def test_an_antigen_change_waits_for_min_s() -> None:
    main, io, pos, sonar, cam = _pioneer()
    _tick(main, io, 0.0)
    cam.blobs = [Blob(0x0000FF, 40, 40)]  # the target comes into view at 0.1 s
    for k in range(1, 5):
        _tick(main, io, k * 0.1)
    assert main.selections == 1 and main.antigen is Antigen.TARGET_SEEN
    _tick(main, io, 0.5)
    assert main.selections == 2 and main.running is not None and main.running.m == Antigen.TARGET_SEEN.index


def test_higher_danger_pre_empts_at_once_and_is_punished() -> None:
    main, io, pos, sonar, cam = _pioneer()
    _tick(main, io, 0.0)
    first = main.running
    assert first is not None
    p_before = main.network.P[first.chosen, first.m]
    sonar.ranges = np.full(16, 5.0)
    sonar.ranges[6] = 0.03  # collision right at 0.1 s
    _tick(main, io, 0.1)
    assert main.selections == 2 and main.running is not None and main.running.m == Antigen.COLLISION_RIGHT.index
    assert main.last_reward == -1.0
    assert main.network.P[first.chosen, first.m] == pytest.approx(p_before - 0.05)
    assert main.collisions == 1


def test_collisions_count_presentations_and_onsets_apart() -> None:
    # Collision rear from 0.1 s (presented: the danger ends the running behaviour), obstacle at
    # 0.4 s and collision again at 0.5 s within that behaviour's first 0.5 s (an onset, not
    # presented again), free at 0.7 s (a new selection), collision at 0.8 s (onset, presented).
    main, io, pos, sonar, cam = _pioneer()
    pattern = [5.0, 0.03, 0.03, 0.03, 0.10, 0.03, 0.02, 5.0, 0.01]
    for k, r in enumerate(pattern):
        sonar.ranges = np.full(16, 5.0)
        sonar.ranges[12] = r
        _tick(main, io, k * 0.1)
    assert main.collision_onsets == 3
    assert main.collisions == 2  # the paper's count: presentations of antigens 6-8


def test_same_seed_same_commands_different_seed_different() -> None:
    def run(seed: int) -> list[tuple[float, float]]:
        main, io, pos, sonar, cam = _pioneer(seed=seed)
        for k in range(300):
            sonar.ranges = np.full(16, 5.0)
            if (k // 40) % 2:
                sonar.ranges[(k // 7) % 16] = 0.1  # obstacles come and go
            _tick(main, io, k * 0.1)
        return pos.sent

    assert run(5) == run(5)
    assert run(5) != run(6)


def test_rl_only_never_differs() -> None:
    main, io, pos, sonar, cam = _pioneer(kind="rl")
    for k in range(200):
        sonar.ranges = np.full(16, 5.0)
        sonar.ranges[(k // 10) % 16] = 0.1 if k % 20 < 10 else 5.0
        _tick(main, io, k * 0.1)
    assert main.selections > 10 and main.difference_rate == 0.0
    assert (main.network.N == 1000.0).all()


def test_idiotypic_differences_occur() -> None:
    main, io, pos, sonar, cam = _pioneer(kind="idiotypic")
    for k in range(600):
        sonar.ranges = np.full(16, 5.0)
        if k % 30 < 10:
            sonar.ranges[(k // 30) % 16] = 0.03 if k % 60 < 30 else 0.1
        _tick(main, io, k * 0.1)
    assert main.selections > 30 and 0.0 < main.difference_rate < 1.0


def test_the_same_module_runs_an_epuck_profile() -> None:
    prof = resolve_profile("epuck")
    pos, ir, cam = Pos(), Ir(), Camera(width=52, height=39)
    io = RobotModule(profile=prof, position=pos, ranger=ir, blobfinder=cam, target_color=0x0000FF)
    main = MainModule(GENES, prof, DriveLimits(0.0205, 0.1287, 4.95), rng=np.random.default_rng(0))
    ir.raw[0] = 3000.0  # collision right
    v, w = _tick(main, io, 0.0)
    assert main.antigen is Antigen.COLLISION_RIGHT
    g = GENES.sets[main.running.chosen][Antigen.COLLISION_RIGHT.index]  # type: ignore[union-attr]
    assert g.T in (4, 5) and w > 0  # heading turns left, away from the right side
    assert abs(v) <= 0.1287 and abs(w) <= 4.95


def test_params_are_checked() -> None:
    with pytest.raises(ValueError, match="min_s"):
        ControllerParams(behaviour={"min_s": 4.0, "max_s": 3.0})
    with pytest.raises(ValueError, match="'fuzzy'"):
        MainModule(GENES, resolve_profile("epuck"), DriveLimits(0.0205), kind="fuzzy", rng=np.random.default_rng(0))  # type: ignore[arg-type]
