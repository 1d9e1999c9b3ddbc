"""The controller's per-step fast paths give the reference formulas' results bit for bit.

The network's selection, the antigen coding, the behaviours and equations (7) and (8) run on
Python floats, with what does not change per step worked out once. Each test here writes the
reference computation out (the paper's equations as plain numpy, the old loops) and compares
with ``==`` on the bits (``tobytes``, signed zeros included), on random inputs: a change in
the order of the floating-point operations fails them.
"""

from __future__ import annotations

import math
import pickle
import random
from dataclasses import FrozenInstanceError, asdict, fields, replace

import numpy as np
import pytest

from ais.client.controller.antigen import Antigen, closest_reading, encode_antigen
from ais.client.controller.behaviours import BehaviourRunner, VelocityMap, Wheels, to_velocity
from ais.client.controller.blobinfo import BlobInfo, Direction
from ais.client.controller.genes import Gene, GeneticSequence
from ais.client.controller.network import (ImmuneNetwork, NetworkParams, Selection, _pairwise, _row_sum,
                                           idiotope)
from ais.client.controller.profile import resolve_profile
from ais.client.controller.robot import Perception, RobotModule


# -- the immune network: equations (2)-(6) ---------------------------------------------------
def _reference_select(P: np.ndarray, I: np.ndarray, N: np.ndarray, m: int, pr: NetworkParams,
                      rng: np.random.Generator) -> tuple[int, int, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One idiotypic selection as the equations read in numpy; updates N in place."""

    def argmax(values: np.ndarray) -> int:
        best = np.flatnonzero(values >= values.max() - 1e-12)
        return int(best[0]) if best.size == 1 else int(rng.choice(best))

    def conc(n: np.ndarray) -> np.ndarray:
        total = float(n.sum())
        return np.zeros_like(n) if total <= 0.0 else pr.phi * n / total  # eq. (6)

    l = argmax(P[:, m])
    c = conc(N)
    alpha = pr.k1 * ((1.0 - P) * I[l] * c * c[l]).sum(axis=1)  # eq. (2)
    delta = pr.k2 * (P[l] * I * c * c[l]).sum(axis=1)  # eq. (3)
    p2 = P[:, m] + alpha - delta  # eq. (4)
    n_new = pr.b * p2 + N[:, m] * (1.0 - pr.k3)  # eq. (5)
    N[:, m] = np.maximum(n_new, 0.0) if pr.floor_n else n_new
    c_sel = (conc(N) if pr.select_after_update else c)[:, m].copy()
    return l, argmax(c_sel), p2, c_sel, alpha, delta


def _seq(n: int) -> GeneticSequence:
    return GeneticSequence(sets=tuple(
        tuple(Gene(antigen=j, T=1, S=500, F=10, A=20, D=1, Rf=50, Ra=20, score=50) for j in range(8))
        for _ in range(n)))


def _random_params(rng: np.random.Generator) -> NetworkParams:
    return NetworkParams(b=float(rng.uniform(0, 400)), k1=float(rng.uniform(0, 2)), k2=float(rng.uniform(0, 20)),
                         k3=float(rng.choice([0.0, rng.uniform(0, 1)])), phi=float(rng.uniform(0.1, 50)),
                         floor_n=bool(rng.integers(2)), select_after_update=bool(rng.integers(2)))


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


@pytest.mark.parametrize("seed", range(6))
def test_selection_equals_the_numpy_equations_bit_for_bit(seed: int) -> None:
    rng = np.random.default_rng(seed)
    for _ in range(8):
        rows = int(rng.choice([1, 2, 3, 5, 5, 9, 16, 17]))  # 17 x 8: more than one block of numpy's sum
        pr = _random_params(rng) if seed else NetworkParams()
        P = rng.uniform(-0.3, 1.3, size=(rows, 8)) * (rng.random((rows, 8)) < 0.9)
        if rows > 1 and rng.random() < 0.5:
            P[-1] = P[0]  # ties: the generator breaks them, in the same draws
        net = ImmuneNetwork(_seq(rows), pr, rng=np.random.default_rng(seed + 100))
        net.P, net.I = P.copy(), idiotope(P)
        net.N = rng.uniform(0, 2000, size=(rows, 8))
        if rng.random() < 0.2:
            net.N = np.asfortranarray(net.N)  # numpy sums it in another order
        ref_n, ref_rng = net.N.copy(order="K"), np.random.default_rng(seed + 100)
        for _ in range(60):
            m = int(rng.integers(8))
            sel = net.select(m)
            l, chosen, p2, c_sel, alpha, delta = _reference_select(net.P, net.I, ref_n, m, pr, ref_rng)
            assert (sel.antigenic, sel.chosen) == (l, chosen)
            for got, want in ((sel.p2, p2), (sel.concentration, c_sel), (sel.stimulation, alpha),
                              (sel.suppression, delta), (net.N, ref_n)):
                assert _same_bits(got, want)
            i, j = int(rng.integers(rows)), int(rng.integers(8))
            net.reinforce(i, j, float(rng.normal(0, 0.1)))
            if rng.random() < 0.1:  # N changed from outside between two selections
                i, j = int(rng.integers(rows)), int(rng.integers(8))
                net.N[i, j] = ref_n[i, j] = float(rng.choice([0.0, -5.0, rng.uniform(0, 3000)]))
            if rng.random() < 0.1:  # and P (as the GA's main module does)
                net.P[int(rng.integers(rows)), int(rng.integers(8))] = float(rng.uniform(-0.2, 1.2))
        assert net.selections == 60
        assert net._rng.bit_generator.state == ref_rng.bit_generator.state


def test_the_default_network_takes_the_list_path_and_odd_values_the_arrays() -> None:
    net = ImmuneNetwork(_seq(5), NetworkParams(), rng=np.random.default_rng(0))
    net.P = np.random.default_rng(1).uniform(0.2, 0.9, size=(5, 8))
    net.I = idiotope(net.P)
    used = []
    arrays = net._select_arrays
    net._select_arrays = lambda m, l: used.append(m) or arrays(m, l)  # type: ignore[method-assign]
    for m in range(8):
        net.select(m)
    assert used == []
    # an inf in P (inf x 0 is NaN in the dropped terms; choosing by the concentrations before
    # the update keeps the choice defined) and an I that is not 0/1: the arrays, which give what
    # the equations give
    for change in ("P", "I"):
        a = ImmuneNetwork(_seq(5), NetworkParams(select_after_update=False), rng=np.random.default_rng(0))
        a.P = np.random.default_rng(2).uniform(0.2, 0.9, size=(5, 8))
        a.I = idiotope(a.P)
        if change == "P":
            a.P[4, 3] = math.inf
        else:
            a.I = a.I * 0.5
        ref_n, ref_rng = a.N.copy(), np.random.default_rng(0)
        used.clear()
        arrays_a = a._select_arrays
        a._select_arrays = lambda m, l: used.append(m) or arrays_a(m, l)  # type: ignore[method-assign]
        with np.errstate(invalid="ignore"):
            sel = a.select(1)
            want = _reference_select(a.P, a.I, ref_n, 1, a.params, ref_rng)
        assert used == [1]
        assert (sel.antigenic, sel.chosen) == want[:2]
        assert _same_bits(sel.stimulation, want[4]) and _same_bits(a.N, ref_n)


def test_a_list_path_selection_is_an_ordinary_selection() -> None:
    net = ImmuneNetwork(_seq(5), NetworkParams(), rng=np.random.default_rng(0))
    net.P = np.random.default_rng(3).uniform(0.2, 0.9, size=(5, 8))
    net.I = idiotope(net.P)
    sel = net.select(2)
    ref_n, ref_rng = np.full((5, 8), 1000.0), np.random.default_rng(0)
    want = _reference_select(net.P, net.I, ref_n, 2, net.params, ref_rng)
    assert isinstance(sel, Selection) and fields(sel) == fields(Selection)
    for got, ref in zip((sel.p2, sel.concentration, sel.stimulation, sel.suppression), want[2:]):
        assert isinstance(got, np.ndarray) and _same_bits(got, ref)
    assert sel.p2 is sel.p2  # made once
    again = pickle.loads(pickle.dumps(sel))
    assert _same_bits(again.suppression, want[5]) and again.chosen == sel.chosen
    moved = replace(sel, chosen=4)
    assert moved.chosen == 4 and _same_bits(moved.p2, want[2])
    assert _same_bits(asdict(sel)["concentration"], want[3])
    assert "(m=2, antigenic=" in repr(sel) and "p2=array(" in repr(sel)
    with pytest.raises(FrozenInstanceError):
        sel.chosen = 1  # type: ignore[misc]
    fresh = net.select(3)  # read before anything else: all four arrays at once
    assert fresh.stimulation.shape == (5,) and fresh.idiotypic_difference == (fresh.chosen != fresh.antigenic)


def test_row_sum_is_numpys_pairwise_sum() -> None:
    # numpy does not add left to right: here the two orders give 2.001 and 3.001.
    row = [1e16, 1.0, -1e16, 1.0, 1.0, 1.0, 1e-3, -0.0]
    left_to_right = 0.0
    for x in row:
        left_to_right += x
    assert _row_sum(row) == float(np.array(row).sum()) != left_to_right
    rng = random.Random(4)
    for n in list(range(0, 140)) + [255, 256, 300, 1000]:
        for _ in range(10):
            a = [rng.choice([-0.0, 0.0, rng.uniform(-1, 1) * 10.0 ** rng.randint(-12, 12)]) for _ in range(n)]
            want = float(np.array(a, dtype=float).sum())
            got = _row_sum(a)
            assert got == want and math.copysign(1.0, got) == math.copysign(1.0, want)
            assert 0.0 + _pairwise(a, 0, n) == want
    for rows in (1, 5, 17):  # numpy sums the rows of a (rows, 8) matrix one by one, so
        g = np.random.default_rng(rows)
        m = g.normal(size=(rows, 8)) * 10.0 ** g.integers(-8, 8, size=(rows, 8))
        assert [_row_sum(r) for r in m.tolist()] == m.sum(axis=1).tolist()


# -- antigens (Table 1) -----------------------------------------------------------------------
def _reference_closest(readings: np.ndarray, spec) -> tuple[int, float]:
    values = np.asarray(readings, dtype=float).tolist()
    most = spec.closest == "max"
    none = -math.inf if most else math.inf
    order = spec.right + spec.rear + spec.left
    best_i, best = order[0], none
    for i in order:
        v = values[i]
        if v != v:
            v = none
        if (v > best) if most else (v < best):
            best_i, best = i, v
    return best_i, float(best)


def _reference_encode(readings: np.ndarray, spec, target_seen: bool) -> Antigen:
    index, value = _reference_closest(readings, spec)
    side = next(s for s, g in enumerate((spec.right, spec.rear, spec.left)) if index in g)
    passes = (lambda v, t: v >= t) if spec.closest == "max" else (lambda v, t: v <= t)
    if passes(value, spec.collision_threshold):
        return Antigen(Antigen.COLLISION_RIGHT + side)
    if passes(value, spec.obstacle_threshold):
        return Antigen(Antigen.OBSTACLE_RIGHT + side)
    return Antigen.TARGET_SEEN if target_seen else Antigen.TARGET_UNSEEN


@pytest.mark.parametrize("name", ["epuck", "pioneer-sim", "pioneer-real"])
def test_antigen_coding_equals_the_loop(name: str) -> None:
    spec = resolve_profile(name).distance
    rng = random.Random(name)
    lo, hi = (0.0, 4095.0) if spec.closest == "max" else (0.0, 1.0)
    special = [math.nan, math.inf, -math.inf, 0.0, -0.0, spec.obstacle_threshold, spec.collision_threshold]
    for _ in range(4000):
        n = spec.count_needed + rng.randint(0, 2)
        r = np.array([rng.choice(special) if rng.random() < 0.15 else rng.uniform(lo, hi) for _ in range(n)])
        if rng.random() < 0.2:
            r[:] = r[0]  # all equal: the first in group order
        got, want = closest_reading(r, spec), _reference_closest(r, spec)
        assert got == want and math.copysign(1.0, got[1]) == math.copysign(1.0, want[1])
        seen = rng.random() < 0.5
        want = _reference_encode(r, spec, seen)
        assert encode_antigen(r, spec, target_seen=seen) is want
        assert encode_antigen(tuple(r.tolist()), spec, target_seen=seen) is want  # a Perception's readings
    with pytest.raises(ValueError, match="need at least"):
        encode_antigen(np.ones(spec.count_needed - 1), spec, target_seen=False)
    with pytest.raises(ValueError, match="need at least"):
        encode_antigen((1.0,) * (spec.count_needed - 1), spec, target_seen=False)


def test_antigen_properties() -> None:
    for a in Antigen:
        assert a.index == int(a) - 1
        assert a.is_collision is (a >= Antigen.COLLISION_RIGHT)
        assert a.is_obstacle is (Antigen.OBSTACLE_RIGHT <= a <= Antigen.OBSTACLE_LEFT)
        assert a.danger == (2 if a >= 6 else 1 if a >= 3 else 0)


# -- behaviours and equations (7), (8) ---------------------------------------------------------
def _reference_wheels(gene: Gene, rng: np.random.Generator, state: dict, blob: BlobInfo) -> tuple[float, float]:
    """BehaviourRunner.step as a plain function of the gene (state: segment and mode)."""

    def turn(s: float, cut: float, direction: int) -> tuple[float, float]:
        inner = s * (1.0 - cut / 100.0)
        return (inner, s) if direction == 1 else (s, inner)

    g, s = gene, float(gene.S)
    if g.T in (1, 2):
        if state["left"] <= 0:
            if not rng.random() < g.F / 100.0:
                state["mode"] = "straight"
            elif g.T == 1:
                state["mode"] = "left" if g.D == 1 else "right"
            else:
                state["mode"] = "right" if rng.random() < g.Rf / 100.0 else "left"
            state["left"] = 5
        state["left"] -= 1
        if state["mode"] == "straight":
            return s, s
        if state["mode"] == "right":
            return turn(s, g.Ra if g.T == 2 else g.A, 2)
        return turn(s, g.A, 1)
    if g.T == 3:
        return turn(s, g.A, g.D)
    if g.T == 4:
        return (-s, s) if g.D == 1 else (s, -s)
    if g.T == 5:
        cut = -s * (1.0 - g.A / 100.0)
        return (-s, cut) if g.D == 1 else (cut, -s)
    if not blob.seen or blob.direction == Direction.CENTRE:
        return s, s
    return turn(s, g.A, 1 if blob.direction == Direction.LEFT else 2)


def test_behaviours_equal_the_reference_draw_for_draw() -> None:
    rng = random.Random(7)
    blobs = [BlobInfo.unseen()] + [BlobInfo(seen=True, direction=d, area_frac=0.1) for d in Direction]
    for k in range(300):
        gene = Gene(antigen=0, T=rng.randint(1, 6), S=rng.randint(0, 1000), F=rng.randint(0, 100),
                    A=rng.randint(0, 100), D=rng.randint(1, 2), Rf=rng.randint(0, 100), Ra=rng.randint(0, 100),
                    score=50)
        runner, ref_rng, state = BehaviourRunner(gene, np.random.default_rng(k)), np.random.default_rng(k), {"left": 0}
        for _ in range(40):
            blob = rng.choice(blobs)
            w = runner.step(blob)
            assert (w.left, w.right) == _reference_wheels(gene, ref_rng, state, blob)
        assert runner._rng.bit_generator.state == ref_rng.bit_generator.state


def test_velocity_map_equals_equations_7_and_8() -> None:
    rng = random.Random(8)
    for name in ("epuck", "pioneer-sim", "pioneer-real"):
        tr = resolve_profile(name).transfer
        for caps in ((None, None), (0.5, math.pi / 2), (0.1287, 4.95)):
            r_p = tr.wheel_radius_m or 0.095
            vmap = VelocityMap(tr, wheel_radius_m=r_p, max_speed_mps=caps[0], max_yaw_rate_radps=caps[1])
            for _ in range(2000):
                w = Wheels(rng.uniform(-1000, 1000), rng.choice([0.0, -0.0, rng.uniform(-1000, 1000)]))
                psi = tr.psi_rad
                v = psi * r_p * (w.right + w.left) / 2.0  # eq. (7)
                om = tr.zeta * psi * tr.epuck_wheel_radius_m * (w.right - w.left) / tr.epuck_axle_m  # eq. (8)
                if caps[0] is not None:
                    v = min(max(v, -caps[0]), caps[0])
                    om = min(max(om, -caps[1]), caps[1])
                got = vmap(w)
                assert got == (v, om) == to_velocity(w, tr, wheel_radius_m=r_p, max_speed_mps=caps[0],
                                                     max_yaw_rate_radps=caps[1])
                assert [math.copysign(1.0, x) for x in got] == [math.copysign(1.0, x) for x in (v, om)]


# -- the robot module's perception -------------------------------------------------------------
class _Obj:
    def __init__(self, **kw) -> None:
        self.__dict__.update(kw)


def test_perception_from_read_is_an_ordinary_perception() -> None:
    prof = resolve_profile("pioneer-sim")
    blob = _Obj(color=0x0000FF, area=120, x=10, y=10)
    io = RobotModule(profile=prof, position=_Obj(x=np.float64(1.5), y=2, yaw=0.25, stall=0),
                     ranger=_Obj(range_values=(0.5,) * 16), blobfinder=_Obj(blobs=[blob], width=80, height=60),
                     target_color=0x0000FF)
    got = io.read(np.float64(3.0))
    want = Perception(time_s=3.0, readings=(0.5,) * 16, blob=io.blob(), x=1.5, y=2.0, yaw=0.25, stall=False)
    assert list(vars(got)) == list(vars(want))  # the fields, in their order
    for k, v in vars(want).items():
        g = getattr(got, k)
        assert type(g) is type(v) and (np.array_equal(g, v) if isinstance(v, np.ndarray) else g == v)
    assert got.blob.seen and got.blob.direction is Direction.LEFT
    with pytest.raises(AttributeError):
        got.x = 0.0  # type: ignore[misc]
    again = pickle.loads(pickle.dumps(got))
    assert again.time_s == 3.0 and again.readings == got.readings
    assert replace(got, x=9.0).x == 9.0 and asdict(got)["stall"] is False
    assert "Perception(time_s=3.0" in repr(got)
