"""The immune network of the short-term learning phase (section 3.3, equations 2-6).

P (n x y, paratope) holds each antibody's degree of match: its final reinforcement score as
a fraction (file score / 100) times its set's relative fitness (equation 1, rho = 8). I (the
idiotope) has a 1 at the minimum P of every column and stays fixed. N holds clone counts
(N0 = 1000 each) and c = phi N / sum(N) the concentrations (equation 6, summed over the whole
n x y matrix).

For a presented antigen m, the antigenic antibody l is the row with the highest P_im. The
idiotypic step then computes, for every set i, the stimulation alpha_i (eq. 2) and suppression
delta_i (eq. 3) with the concentrations as they stand, the new affinity P2 = P + alpha - delta
(eq. 4), the clone counts N_im <- b P2_im + N_im (1 - k3) (eq. 5; floored at 0 if
``floor_n``), the concentrations (eq. 6), and chooses the row with the highest c_im. When
that is not l an idiotypic difference occurs. P itself changes only through reinforcement
(kept in [p_min, p_max] if ``clip_p``). What the paper leaves open is in params.NetworkParams.
The RL-only controller chooses l and never touches N.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ais.client.controller.genes import GeneticSequence
from ais.client.controller.params import NetworkParams

__all__ = ["ImmuneNetwork", "NetworkParams", "Selection", "concentrations", "idiotope", "paratope", "stimulation",
           "suppression"]


@dataclass(frozen=True)
class Selection:
    """One behaviour selection for antigen column m."""

    m: int  # antigen column (0-7)
    antigenic: int  # set l with the highest P_im
    chosen: int  # set whose behaviour runs
    p2: np.ndarray | None = None  # (n,) new affinities (idiotypic only)
    concentration: np.ndarray | None = None  # (n,) c_im after the update (idiotypic only)
    stimulation: np.ndarray | None = None  # (n,) alpha_i of eq. (2) (idiotypic only)
    suppression: np.ndarray | None = None  # (n,) delta_i of eq. (3) (idiotypic only)

    @property
    def idiotypic_difference(self) -> bool:
        """The network chose another antibody than the antigenic one."""
        return self.chosen != self.antigenic


def paratope(seq: GeneticSequence, rho: float, *, scale: float = 1.0, fitness: str = "normalised") -> np.ndarray:
    """P_ij = scale (score_ij / 100) mu_i, mu by eq. (1) read as ``fitness`` (params.NetworkParams)."""
    return scale * seq.scores() / 100.0 * seq.fitness(rho, form=fitness)[:, None]


def idiotope(p: np.ndarray) -> np.ndarray:
    """I: 1.0 at the minimum of each column of P (the first row on a tie), 0.0 elsewhere."""
    out = np.zeros_like(p, dtype=float)
    out[np.argmin(p, axis=0), np.arange(p.shape[1])] = 1.0
    return out


def concentrations(n_clones: np.ndarray, phi: float) -> np.ndarray:
    """Equation (6): c = phi N / sum(N); zero everywhere when no clones are left."""
    total = float(n_clones.sum())
    if total <= 0.0:
        return np.zeros_like(n_clones, dtype=float)
    return phi * n_clones / total


def stimulation(p: np.ndarray, i_mat: np.ndarray, c: np.ndarray, l: int, k1: float) -> np.ndarray:
    """Equation (2): alpha_i = k1 sum_j (1 - P_ij) I_lj C_ij C_lj, for every set i."""
    return k1 * ((1.0 - p) * i_mat[l] * c * c[l]).sum(axis=1)


def suppression(p: np.ndarray, i_mat: np.ndarray, c: np.ndarray, l: int, k2: float) -> np.ndarray:
    """Equation (3): delta_i = k2 sum_j P_lj I_ij C_ij C_lj, for every set i."""
    return k2 * (p[l] * i_mat * c * c[l]).sum(axis=1)


def _argmax(values: np.ndarray, rng: np.random.Generator) -> int:
    """Index of the maximum; ties broken by the seeded generator, not by position."""
    best = np.flatnonzero(values >= values.max() - 1e-12)
    return int(best[0]) if best.size == 1 else int(rng.choice(best))


class ImmuneNetwork:
    """P, I, N and the selection rule; ``idiotypic=False`` is the RL-only controller."""

    def __init__(
        self,
        seq: GeneticSequence,
        params: NetworkParams = NetworkParams(),
        *,
        idiotypic: bool = True,
        rng: np.random.Generator,
    ) -> None:
        self.params = params
        self.idiotypic = idiotypic
        self._rng = rng
        self.P = paratope(seq, params.rho, scale=params.p_scale, fitness=params.fitness)
        self.I = idiotope(self.P)
        self.N = np.full_like(self.P, params.n0)
        self.selections = 0
        self.differences = 0

    @property
    def n(self) -> int:
        """Number of solution sets."""
        return self.P.shape[0]

    @property
    def c(self) -> np.ndarray:
        """Current concentrations (equation 6)."""
        return concentrations(self.N, self.params.phi)

    @property
    def difference_rate(self) -> float:
        """Share of selections with an idiotypic difference (0 before any selection)."""
        return self.differences / self.selections if self.selections else 0.0

    def antigenic(self, m: int) -> int:
        """The set with the highest P_im."""
        return _argmax(self.P[:, m], self._rng)

    def select(self, m: int) -> Selection:
        """Choose the behaviour for antigen column m (and, if idiotypic, update N)."""
        if not 0 <= m < self.P.shape[1]:
            raise ValueError(f"antigen column {m} outside 0..{self.P.shape[1] - 1}")
        l = self.antigenic(m)
        self.selections += 1
        if not self.idiotypic:
            return Selection(m=m, antigenic=l, chosen=l)
        pr = self.params
        c_now = self.c
        alpha = stimulation(self.P, self.I, c_now, l, pr.k1)
        delta = suppression(self.P, self.I, c_now, l, pr.k2)
        p2 = self.P[:, m] + alpha - delta
        n_new = pr.b * p2 + self.N[:, m] * (1.0 - pr.k3)
        self.N[:, m] = np.maximum(n_new, 0.0) if pr.floor_n else n_new
        c_new = self.c
        # Which concentrations choose: after this presentation's eq. (5) (default), or as they
        # stood before it (the pseudo code's block 9 before block 10).
        c_sel = c_new if pr.select_after_update else c_now
        chosen = _argmax(c_sel[:, m], self._rng)
        sel = Selection(m=m, antigenic=l, chosen=chosen, p2=p2, concentration=c_sel[:, m].copy(),
                        stimulation=np.asarray(alpha, dtype=float).copy(), suppression=np.asarray(delta, dtype=float).copy())
        if sel.idiotypic_difference:
            self.differences += 1
        return sel

    def reinforce(self, i: int, m: int, delta: float) -> float:
        """RL update after a behaviour: P_im += delta, kept in [p_min, p_max] if clip_p; the new P_im."""
        value = self.P[i, m] + delta
        pr = self.params
        self.P[i, m] = float(min(max(value, pr.p_min), pr.p_max)) if pr.clip_p else float(value)
        return float(self.P[i, m])
