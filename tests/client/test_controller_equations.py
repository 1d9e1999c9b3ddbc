"""Equations (1)-(6) on small cases computed by hand."""

from __future__ import annotations

import numpy as np
import pytest

from ais.client.controller.fitness import relative_fitness
from ais.client.controller.genes import Gene, GeneticSequence, TaskResult
from ais.client.controller.network import (
    ImmuneNetwork,
    NetworkParams,
    concentrations,
    idiotope,
    paratope,
    stimulation,
    suppression,
)


def _seq(scores: list[list[int]], results: list[tuple[float, float]] | None = None) -> GeneticSequence:
    sets = tuple(
        tuple(Gene(antigen=j, T=1, S=500, F=10, A=20, D=1, Rf=50, Ra=20, score=s) for j, s in enumerate(row))
        for row in scores
    )
    res = tuple(TaskResult(t, c) for t, c in results) if results else None
    return GeneticSequence(sets=sets, results=res)


def test_eq1_relative_fitness_by_hand() -> None:
    # costs 100 + 8*0 = 100 and 200 + 8*5 = 240: mu = (1/100, 1/240) / (17/1200) = (12/17, 5/17)
    mu = relative_fitness([100.0, 200.0], [0, 5], rho=8)
    assert mu == pytest.approx([12 / 17, 5 / 17])
    assert mu.sum() == pytest.approx(1.0)
    # rho = 1 (the GA's weight): costs 100, 205
    assert relative_fitness([100.0, 200.0], [0, 5], rho=1) == pytest.approx([205 / 305, 100 / 305])
    with pytest.raises(ValueError, match="cost"):
        relative_fitness([0.0, 10.0], [0, 0], rho=8)
    with pytest.raises(ValueError, match="equal"):
        relative_fitness([1.0], [0, 0], rho=8)


def test_paratope_and_idiotope_from_a_sequence() -> None:
    seq = _seq([[50, 100, 20, 40, 40, 40, 40, 40], [100, 50, 80, 40, 40, 40, 40, 40]], [(100.0, 0), (200.0, 5)])
    p = paratope(seq, rho=8)
    assert p[0, 0] == pytest.approx(0.5 * 12 / 17) and p[1, 0] == pytest.approx(1.0 * 5 / 17)
    assert p[0, 2] == pytest.approx(0.2 * 12 / 17) and p[1, 2] == pytest.approx(0.8 * 5 / 17)
    i = idiotope(p)
    # column minima: col 0 -> set 1 (0.294 < 0.353), col 1 -> set 1, col 2 -> set 0 (0.141 < 0.235)
    assert i[:, 0].tolist() == [0.0, 1.0] and i[:, 1].tolist() == [0.0, 1.0] and i[:, 2].tolist() == [1.0, 0.0]
    assert i.sum(axis=0).tolist() == [1.0] * 8
    # no task results: equal fitness 1/n
    assert paratope(_seq([[50] * 8, [100] * 8]), rho=8)[:, 0] == pytest.approx([0.25, 0.5])


# The 2 x 2 case: P, I, N chosen so every term is easy to follow.
P = np.array([[0.6, 0.2], [0.4, 0.5]])
N = np.array([[100.0, 300.0], [200.0, 400.0]])


def test_eq6_concentrations() -> None:
    c = concentrations(N, phi=1.0)
    assert c == pytest.approx(np.array([[0.1, 0.3], [0.2, 0.4]]))
    assert concentrations(N, phi=25.0) == pytest.approx(25 * c)
    assert concentrations(np.zeros((2, 2)), phi=25.0).tolist() == [[0.0, 0.0], [0.0, 0.0]]


def test_eq2_eq3_stimulation_and_suppression() -> None:
    i_mat = idiotope(P)  # col 0 min at row 1, col 1 min at row 0
    assert i_mat.tolist() == [[0.0, 1.0], [1.0, 0.0]]
    c = concentrations(N, phi=1.0)
    l = 0  # the antigenic antibody for column 0 (0.6 > 0.4)
    # alpha_i = k1 (1 - P_i1) C_i1 C_01, only j = 1 has I_0j = 1
    assert stimulation(P, i_mat, c, l, k1=0.3) == pytest.approx([0.3 * 0.8 * 0.3 * 0.3, 0.3 * 0.5 * 0.4 * 0.3])
    # delta_0 = k2 P_01 C_01 C_01 (I_01 = 1); delta_1 = k2 P_00 C_10 C_00 (I_10 = 1)
    assert suppression(P, i_mat, c, l, k2=1.85) == pytest.approx([1.85 * 0.2 * 0.3 * 0.3, 1.85 * 0.6 * 0.2 * 0.1])


def _net(params: NetworkParams, idiotypic: bool = True) -> ImmuneNetwork:
    net = ImmuneNetwork(_seq([[50] * 8, [50] * 8]), params, idiotypic=idiotypic, rng=np.random.default_rng(0))
    net.P, net.I, net.N = P.copy(), idiotope(P), N.copy()
    return net


def test_eq4_eq5_selection_and_idiotypic_difference() -> None:
    net = _net(NetworkParams(b=200, k1=0.3, k2=1.85, k3=0.0, phi=1.0))
    sel = net.select(0)
    alpha = np.array([0.0216, 0.018])
    delta = np.array([0.0333, 0.0222])
    p2 = P[:, 0] + alpha - delta  # eq 4: [0.5883, 0.3958]
    assert sel.p2 == pytest.approx(p2)
    n_new = 200 * p2 + N[:, 0]  # eq 5 with k3 = 0: [217.66, 279.16]
    assert net.N[:, 0] == pytest.approx(n_new)
    assert net.N[:, 1].tolist() == [300.0, 400.0]  # only the presented antigen's column changes
    assert sel.antigenic == 0 and sel.chosen == 1 and sel.idiotypic_difference
    total = n_new.sum() + 700.0
    assert sel.concentration == pytest.approx(n_new / total)  # eq 6 after the update
    assert net.difference_rate == 1.0 and net.selections == 1


def test_eq5_death_rate_and_floor() -> None:
    net = _net(NetworkParams(b=200, k1=0.3, k2=1.85, k3=0.5, phi=1.0))
    sel = net.select(0)
    assert net.N[:, 0] == pytest.approx(200 * sel.p2 + 0.5 * N[:, 0])
    # Unfloored (eq. 5 without the count's floor): a strongly negative affinity takes the count below 0 ...
    net = _net(NetworkParams(b=200, k1=0.0, k2=1000.0, phi=1.0, floor_n=False))
    sel = net.select(0)
    assert sel.p2.min() < -0.5 and net.N[:, 0] == pytest.approx(200 * sel.p2 + N[:, 0])
    assert (net.N[:, 0] < 0).any()
    # ... and floor_n (the default: N is a number of clones) keeps it at 0.
    net = _net(NetworkParams(b=200, k1=0.0, k2=1000.0, phi=1.0))
    sel = net.select(0)
    assert net.N[:, 0] == pytest.approx(np.maximum(200 * sel.p2 + N[:, 0], 0.0)) and (net.N >= 0).all()


def test_selection_before_or_after_the_update() -> None:
    # After (default): c from the N that eq. (5) has just updated; before: c as it stood.
    after = _net(NetworkParams(b=200, k1=0.3, k2=1.85, phi=1.0))
    c0 = after.c[:, 0].copy()
    sel = after.select(0)
    assert sel.concentration == pytest.approx(after.c[:, 0])
    before = _net(NetworkParams(b=200, k1=0.3, k2=1.85, phi=1.0, select_after_update=False))
    sel_b = before.select(0)
    assert sel_b.concentration == pytest.approx(c0)
    assert sel_b.chosen == int(np.argmax(c0))
    assert before.N[:, 0] == pytest.approx(after.N[:, 0])  # the update itself is the same


def test_rl_only_selects_highest_p_and_keeps_n() -> None:
    net = _net(NetworkParams(phi=1.0), idiotypic=False)
    sel = net.select(0)
    assert sel.chosen == sel.antigenic == 0 and not sel.idiotypic_difference
    assert net.N.tolist() == N.tolist()
    net.reinforce(0, 0, -0.3)  # P_00 = 0.3 < P_10 = 0.4: the choice follows P
    assert net.P[0, 0] == pytest.approx(0.3)
    assert net.select(0).chosen == 1
    assert net.difference_rate == 0.0


def test_reinforcement_bounds() -> None:
    # As printed, P has no bound: RL takes it below 0 and above 1 ...
    net = _net(NetworkParams(phi=1.0), idiotypic=False)
    assert net.reinforce(1, 0, 5.0) == pytest.approx(0.4 + 5.0)
    assert net.reinforce(1, 0, -10.0) == pytest.approx(0.4 + 5.0 - 10.0)
    # ... clip_p keeps it in [p_min, p_max].
    net = _net(NetworkParams(phi=1.0, clip_p=True), idiotypic=False)
    assert net.reinforce(1, 0, 5.0) == 1.0 and net.reinforce(1, 0, -5.0) == 0.0
    net = _net(NetworkParams(phi=1.0, clip_p=True, p_min=-1.0, p_max=2.0), idiotypic=False)
    assert net.reinforce(1, 0, 5.0) == 2.0 and net.reinforce(1, 0, -5.0) == -1.0
    with pytest.raises(ValueError, match="p_min"):
        NetworkParams(p_min=1.0, p_max=0.5)


def test_an_antibody_zeroed_by_rl_still_gains_clones_when_p_is_floored() -> None:
    # Set 2's P for antigen 0 is 0 (RL zeroed it) and it holds no idiotope, so eq. (3) leaves
    # it alone (delta = 0) while eq. (2) stimulates it through the antigenic set's idiotope
    # (column 1): P2 = 0 + alpha > 0 and eq. (5) adds b alpha clones at every presentation
    # (docs/fidelity.md, W3 seed 5). Only a P below -alpha, which a floor at 0 forbids, makes
    # its clone count fall.
    net = ImmuneNetwork(_seq([[50] * 8] * 3), NetworkParams(), rng=np.random.default_rng(0))
    net.P[:, :3] = [[0.6, 0.1, 0.5], [0.0, 0.3, 0.2], [0.0, 0.5, 0.4]]
    net.P[:, 3:] = np.array([[0.5], [0.1], [0.4]])
    net.I = idiotope(net.P)
    assert net.I[2].sum() == 0 and net.I[0].tolist() == [0, 1, 0, 0, 0, 0, 0, 0]
    n_before = net.N[2, 0]
    sel = net.select(0)
    assert sel.antigenic == 0
    alpha = stimulation(net.P, net.I, concentrations(np.full((3, 8), 1000.0), 25.0), 0, 0.3)
    assert sel.p2[2] == pytest.approx(alpha[2]) and alpha[2] > 0
    assert net.N[2, 0] == pytest.approx(n_before + 200 * alpha[2])
    net.P[2, 0] = -0.5  # unbounded RL (clip_p off): the affinity can end below zero
    sel = net.select(0)
    assert sel.p2[2] < 0 and net.N[2, 0] < n_before + 200 * alpha[2]


def test_strong_suppression_keeps_concentrations_meaningful_only_with_the_floor() -> None:
    # k2 at the scale a calibration without the floor picked (docs/fidelity.md, section 4):
    # with the floor every count stays >= 0 and the concentrations keep summing to phi; without
    # it the total falls below 0, eq. (6) has no meaning left (zero everywhere here) and the
    # choice is a coin toss, which is what made e high.
    rng = np.random.default_rng(3)
    scores = rng.integers(30, 95, size=(5, 8)).tolist()
    for floor, expect_meaningful in ((True, True), (False, False)):
        net = ImmuneNetwork(_seq(scores), NetworkParams(k2=42.66, phi=41.8, b=370.3, k1=0.157, floor_n=floor),
                            rng=np.random.default_rng(0))
        for m in rng.integers(0, 8, size=400):
            net.select(int(m))
        meaningful = bool((net.N >= 0).all() and net.c.sum() == pytest.approx(41.8))
        assert meaningful == expect_meaningful
        if not floor:
            assert net.N.sum() <= 0 and not net.c.any()
