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

import math
from dataclasses import FrozenInstanceError, dataclass
from functools import reduce
from itertools import chain
from operator import add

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


_ARRAYS = ("p2", "concentration", "stimulation", "suppression")


def _array_field(name: str) -> property:
    def get(self: "_ListSelection") -> np.ndarray:
        d = self.__dict__
        if name not in d:  # the first read of any: all four, as one array's rows
            lists = d["_lists"]
            rows = len(lists[0])
            arrays = np.fromiter(chain(*lists), np.float64, 4 * rows).reshape(4, rows)
            for k, field in enumerate(_ARRAYS):
                d.setdefault(field, arrays[k])
        return d[name]

    def set_(self: "_ListSelection", value: np.ndarray) -> None:  # the dataclass __init__ (replace())
        self.__dict__[name] = value

    return property(get, set_, doc=f"``Selection.{name}``, made from the list when first read")


class _ListSelection(Selection):
    """A Selection made by the network's list path: its four arrays are made from the lists
    when one is first read (a trial reads none of them at most selections; a state publisher
    or a trace reads them all). Equal in every other way; frozen like a Selection."""

    p2 = _array_field("p2")
    concentration = _array_field("concentration")
    stimulation = _array_field("stimulation")
    suppression = _array_field("suppression")

    def __setattr__(self, name: str, value: object) -> None:
        raise FrozenInstanceError(f"cannot assign to field {name!r}")

    @classmethod
    def of(cls, m: int, antigenic: int, chosen: int, lists: tuple[list[float], ...]) -> "_ListSelection":
        """The selection with (P2, C, alpha, delta) as lists."""
        obj = object.__new__(cls)
        object.__setattr__(obj, "__dict__", {"m": m, "antigenic": antigenic, "chosen": chosen, "_lists": lists})
        return obj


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


_F64 = np.dtype(np.float64)  # the native float64 (an array of another byte order is another dtype)


def _argmax(values: np.ndarray, rng: np.random.Generator) -> int:
    """Index of the maximum; ties broken by the seeded generator, not by position."""
    best = np.flatnonzero(values >= values.max() - 1e-12)
    return int(best[0]) if best.size == 1 else int(rng.choice(best))


def _argmax_list(values: list[float], rng: np.random.Generator, finite: bool = False) -> int:
    """``_argmax`` of float64 values as a list, with the same result and the same draws
    (``finite``: the caller knows there is no inf or NaN)."""
    if not finite:
        total = sum(values)  # only to see a NaN (or inf - inf): numpy's max propagates it, Python's does not
        if total != total:
            return _argmax(np.array(values, dtype=float), rng)
    top = max(values)
    threshold = top - 1e-12
    if len(values) == 1 or sorted(values)[-2] < threshold:  # one maximum (the usual case)
        return values.index(top)
    best = [i for i, v in enumerate(values) if v >= threshold]
    return int(rng.choice(np.array(best, dtype=np.intp)))


def _row_sum(a: list[float]) -> float:
    """What numpy's float64 ``sum`` gives for one contiguous row: 0.0 plus its pairwise sum.

    numpy adds a row's pairwise sum to the identity 0.0 (so -0.0 sums to 0.0). Below 8 values
    the pairwise sum is sequential; up to 128 it keeps 8 accumulators (r[k] over a[k], a[k + 8],
    ...), combines them as ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7)) and adds the rest
    in order; above 128 it splits at a multiple of 8 near the middle (numpy/_core/src/umath/
    loops_utils.h.src, ``pairwise_sum``). The order matters to the last bit.
    """
    if len(a) == 8:  # one column per antigen: the only length the controller sums
        return 0.0 + (((a[0] + a[1]) + (a[2] + a[3])) + ((a[4] + a[5]) + (a[6] + a[7])))
    return 0.0 + _pairwise(a, 0, len(a))


def _pairwise(a: list[float], lo: int, n: int) -> float:
    if n < 8:
        res = -0.0
        for i in range(lo, lo + n):
            res += a[i]
        return res
    if n <= 128:
        r = a[lo:lo + 8]
        end = lo + n - n % 8
        for i in range(lo + 8, end, 8):
            for k in range(8):
                r[k] += a[i + k]
        res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
        for i in range(end, lo + n):
            res += a[i]
        return res
    n2 = n // 2
    n2 -= n2 % 8
    return _pairwise(a, lo, n2) + _pairwise(a, lo + n2, n - n2)


def _ones_by_row(i_mat: np.ndarray) -> list[list[int]] | None:
    """Per row i, the columns j with I_ij = 1; None unless every other entry is 0."""
    rows = i_mat.tolist()
    out = [[j for j, v in enumerate(row) if v == 1.0] for row in rows]
    if any(v != 1.0 and v != 0.0 for row in rows for v in row):
        return None
    return out


def _sparse_row_sum(values: list[float], cols: list[int], width: int) -> float:
    """``_row_sum`` of a row of ``width`` that is zero but for ``values`` at ``cols``.

    A zero leaf of the pairwise sum changes nothing but the sign of a zero, and the leading
    0.0 makes a zero +0.0 either way; so one value sums to 0.0 + x and two to 0.0 + (x + y)
    wherever they stand (x + y is y + x). From three on the positions matter: the whole row.
    """
    k = len(values)
    if k == 0:
        return 0.0
    if k == 1:
        return 0.0 + values[0]
    if k == 2:
        return 0.0 + (values[0] + values[1])
    row = [0.0] * width
    for j, v in zip(cols, values):
        row[j] = v
    return _row_sum(row)


def _equations(p: list[list[float]], n: list[list[float]], cols: list[list[int]], l: int, m: int, phi: float,
               total: float, pr: NetworkParams) -> tuple[list[float], list[float], list[float], list[float]]:
    """Equations (2)-(5) for antigen column m and antigenic set l, on lists, as the arrays
    compute them: alpha, delta, P2 and the new clone counts of column m (before the floor).

    C_ij is (phi N_ij) / total as ``concentrations`` computes it. Each row's terms are numpy's,
    in numpy's order, ((1 - P_ij) I_lj) C_ij C_lj and ((P_lj I_ij) C_ij) C_lj, summed as numpy
    sums a row. Only the terms with I = 1 are computed (x * 1.0 is x): the others are zeros
    when P and C are finite, which the caller checks (an inf times 0 would be NaN). One or two
    terms are summed as ``_sparse_row_sum`` sums them, written out (most rows have no more),
    more in a whole row. One pass over the rows: this runs at every selection.
    """
    width = len(p[0])
    k1, k2, b, keep = pr.k1, pr.k2, pr.b, 1.0 - pr.k3
    p_l, n_l, cols_l = p[l], n[l], cols[l]
    k_l = len(cols_l)
    j0 = j1 = 0
    c0 = c1 = 0.0
    if k_l == 1:
        j0 = cols_l[0]
        c0 = phi * n_l[j0] / total
    elif k_l == 2:
        j0, j1 = cols_l
        c0, c1 = phi * n_l[j0] / total, phi * n_l[j1] / total
    elif k_l:
        c_l = [phi * x / total for x in n_l]
    zero1, zero2 = k1 * 0.0, k2 * 0.0
    alpha, delta, p2, n_new = [], [], [], []
    for p_i, n_i, cols_i in zip(p, n, cols):
        if k_l == 0:  # l holds no idiotope: every term of eq. (2) is zero
            a = zero1
        elif k_l == 1:
            a = k1 * (0.0 + ((1.0 - p_i[j0]) * (phi * n_i[j0] / total)) * c0)
        elif k_l == 2:
            a = k1 * (0.0 + (((1.0 - p_i[j0]) * (phi * n_i[j0] / total)) * c0
                             + ((1.0 - p_i[j1]) * (phi * n_i[j1] / total)) * c1))
        else:
            a = k1 * _sparse_row_sum([((1.0 - p_i[j]) * (phi * n_i[j] / total)) * c_l[j] for j in cols_l], cols_l,
                                     width)
        # eq. (3): C_lj once for each of row i's idiotope columns (each column is one row's)
        k = len(cols_i)
        if k == 0:
            d = zero2
        elif k == 1:
            j = cols_i[0]
            d = k2 * (0.0 + (p_l[j] * (phi * n_i[j] / total)) * (phi * n_l[j] / total))
        elif k == 2:
            j, jj = cols_i
            d = k2 * (0.0 + ((p_l[j] * (phi * n_i[j] / total)) * (phi * n_l[j] / total)
                             + (p_l[jj] * (phi * n_i[jj] / total)) * (phi * n_l[jj] / total)))
        else:
            row = [0.0] * width
            for j in cols_i:
                row[j] = (p_l[j] * (phi * n_i[j] / total)) * (phi * n_l[j] / total)
            d = k2 * _row_sum(row)
        q = (p_i[m] + a) - d  # eq. (4)
        alpha.append(a)
        delta.append(d)
        p2.append(q)
        n_new.append(b * q + n_i[m] * keep)  # eq. (5)
    return alpha, delta, p2, n_new


def _finite(rows: list[list[float]]) -> bool:
    """No inf or NaN in any row (a sum of finite values that overflows also says no)."""
    return math.isfinite(sum(map(sum, rows)))


def _accumulators(n: list[list[float]]) -> list[float]:
    """The 8 accumulators of numpy's pairwise sum of a C-ordered (rows, 8) float64 matrix with
    rows <= 16 (at most 128 values, one block): accumulator k adds values k, k + 8, ... in
    turn, which are column k's, row after row (numpy/_core/src/umath/loops_utils.h.src)."""
    r = n[0]
    for row in n[1:]:
        r = list(map(add, r, row))
    return list(r)


def _total(r: list[float]) -> float:
    """``float(N.sum())`` from its 8 accumulators, combined as numpy combines them."""
    return 0.0 + (((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7])))


def _finite_concentrations(n: list[list[float]], phi: float, total: float, nonneg: bool) -> bool:
    """Every (phi N_ij) / total finite, for a finite total > 0 (so every N_ij is finite).

    Clone counts that are not negative (the floor of eq. 5 keeps them so) are at most 2 total
    whatever the rounding of the sum, so (phi N_ij) / total <= (2 phi total) / total and 2 phi
    total finite is enough. Otherwise x -> (phi x) / total is monotone: the extremes.
    """
    if nonneg:
        return math.isfinite(2.0 * phi * total)
    return math.isfinite(phi * min(map(min, n)) / total) and math.isfinite(phi * max(map(max, n)) / total)


def _floor_zero(values: list[float]) -> list[float] | None:
    """``np.maximum(values, 0.0)`` where it is plain: no zero (numpy picks the sign of a zero
    result) and no NaN; None otherwise."""
    if all(v > 0.0 or v < 0.0 for v in values):
        return [v if v > 0.0 else 0.0 for v in values]
    return None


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
        self._cols_of: tuple[tuple, list[list[int]] | None] | None = None  # I's shape and bytes, its columns
        # P as lists and whether all of it is finite, while P is what it was (reinforce keeps it)
        self._p_left: tuple[tuple, list[list[float]], bool] | None = None
        # N as the last selection left it (lists), its sum's accumulators, no count negative
        self._left: tuple[list[list[float]], list[float] | None, bool] | None = None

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
        if self.P.dtype is _F64:
            return _argmax_list(self.P[:, m].tolist(), self._rng)
        return _argmax(self.P[:, m], self._rng)

    def _idiotope_columns(self) -> list[list[int]] | None:
        """``_ones_by_row(self.I)``, worked out again only when I has changed."""
        key = (self.I.shape, self.I.tobytes())  # I is fixed, but a test or a tool may set it
        if self._cols_of is None or self._cols_of[0] != key:
            self._cols_of = (key, _ones_by_row(self.I))
        return self._cols_of[1]

    def select(self, m: int) -> Selection:
        """Choose the behaviour for antigen column m (and, if idiotypic, update N)."""
        if not 0 <= m < self.P.shape[1]:
            raise ValueError(f"antigen column {m} outside 0..{self.P.shape[1] - 1}")
        p, finite = self._p_lists() if self.P.dtype is _F64 else (None, False)
        # antigenic(m), from the rows already read
        l = _argmax_list([row[m] for row in p], self._rng, finite) if p is not None else self.antigenic(m)
        self.selections += 1
        if not self.idiotypic:
            return Selection(m=m, antigenic=l, chosen=l)
        sel = self._select_lists(m, l, p) if p is not None and finite else None
        if sel is None:
            sel = self._select_arrays(m, l)
        if sel.idiotypic_difference:
            self.differences += 1
        return sel

    def _p_lists(self) -> tuple[list[list[float]], bool]:
        """P (float64) as lists, and whether all of it is finite; kept while P is unchanged."""
        P = self.P
        key = (P.shape, P.tobytes())
        left = self._p_left
        if left is not None and left[0] == key:
            return left[1], left[2]
        p = P.tolist()
        finite = _finite(p)
        self._p_left = (key, p, finite)
        return p, finite

    def _select_arrays(self, m: int, l: int) -> Selection:
        """Equations (2)-(6) on the arrays: the reference for ``_select_lists``."""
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
        return Selection(m=m, antigenic=l, chosen=chosen, p2=p2, concentration=c_sel[:, m].copy(),
                         stimulation=np.asarray(alpha, dtype=float).copy(),
                         suppression=np.asarray(delta, dtype=float).copy())

    def _select_lists(self, m: int, l: int, p: list[list[float]]) -> Selection | None:
        """``_select_arrays`` on Python floats, the same to the last bit (on a 5 x 8 matrix
        numpy costs a microsecond an operation, Python a few hundredths); ``p`` is P as lists.
        None where it cannot promise that: N not float64 or not P's shape, I not 0/1, no
        clones left, an inf or NaN in C (the caller has seen to P). The caller then uses the
        arrays."""
        shape = self.P.shape
        N = self.N
        if N.dtype is not _F64 or self.I.shape != shape or N.shape != shape:
            return None
        cols = self._idiotope_columns()
        if cols is None:
            return None
        pr = self.params
        phi = pr.phi
        n = N.tolist()
        # float(N.sum()) as ``concentrations`` sums it. For one block of 8 columns in C order
        # it is the accumulators' (only column m's changes here), which are kept with N's
        # other facts until the next selection, unless N was changed in between.
        left = self._left
        if left is not None and left[0] == n:
            _, acc, nonneg = left
        else:
            acc = _accumulators(n) if shape[1] == 8 and shape[0] <= 16 and N.flags.c_contiguous else None
            nonneg = min(map(min, n)) >= 0.0
        total = _total(acc) if acc is not None else float(N.sum())
        if not (math.isfinite(total) and total > 0.0 and _finite_concentrations(n, phi, total, nonneg)):
            self._left = None
            return None
        alpha, delta, p2, n_new = _equations(p, n, cols, l, m, phi, total, pr)
        written = False
        if pr.floor_n:
            floored = _floor_zero(n_new)
            if floored is None:  # a zero or a NaN: numpy's own maximum
                N[:, m] = np.maximum(np.array(n_new), 0.0)
                n_new, written = N[:, m].tolist(), True
            else:
                n_new = floored
        if acc is None and not written:
            N[:, m] = n_new  # before the sum below; otherwise with the arrays, at the end
            written = True
        if acc is not None:
            acc[m] = reduce(add, n_new)
        if pr.select_after_update:
            total = _total(acc) if acc is not None else float(N.sum())
            c_sel = [0.0] * len(p) if total <= 0.0 else [phi * x / total for x in n_new]
        else:
            c_sel = [phi * row[m] / total for row in n]
        for row, x in zip(n, n_new):  # n is now N as this selection leaves it
            row[m] = x
        self._left = (n, acc, nonneg and min(n_new) >= 0.0)
        chosen = _argmax_list(c_sel, self._rng)
        if not written:
            N[:, m] = n_new
        return _ListSelection.of(m, l, chosen, (p2, c_sel, alpha, delta))

    def reinforce(self, i: int, m: int, delta: float) -> float:
        """RL update after a behaviour: P_im += delta, kept in [p_min, p_max] if clip_p; the new P_im."""
        left = self._p_left
        kept = left is not None and left[0] == (self.P.shape, self.P.tobytes())
        value = self.P[i, m] + delta
        pr = self.params
        self.P[i, m] = float(min(max(value, pr.p_min), pr.p_max)) if pr.clip_p else float(value)
        new = float(self.P[i, m])
        if kept:  # the lists select reads: this one entry changed
            assert left is not None
            left[1][i][m] = new
            self._p_left = ((self.P.shape, self.P.tobytes()), left[1], left[2] and math.isfinite(new))
        return new
