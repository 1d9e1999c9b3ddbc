"""The genetic sequence file: n solution sets of 8 behaviours, 9 integers a line.

Each gene line is ``antigen T S F A D Rf Ra score`` (section 4): the antigen index (0-7, the
Table 1 number minus one, as in the paper's example line ``0 2 537 80 51 2 37 76 50``), the
behaviour type, speed [psi/s], turn frequency [%], turn angle [% wheel reduction], direction
(1 left, 2 right), right-turn frequency [% of turning time], right-turn angle [%], and the
final reinforcement score [%]. Lines that start with ``#`` are comments, and blank lines are
skipped, so any program that skips ``#`` lines reads the genes.

Sets are blocks of 8 consecutive gene lines, each block holding every antigen 0-7 once (any
order). The task results of set k (1-based), which equation (1) needs, are one comment line
anywhere in the file::

    # set k time_s=<seconds> collisions=<count>

Either every set has such a line or none has (then all sets are equally fit).
"""

from __future__ import annotations

import hashlib
import re
from collections.abc import Sequence
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from ais.client.controller.fitness import relative_fitness

N_ANTIGENS = 8
FIELDS = ("antigen", "T", "S", "F", "A", "D", "Rf", "Ra", "score")
# Allowed range of every field, inclusive. S: the e-puck's motors top out near 1000 steps/s.
RANGES: dict[str, tuple[int, int]] = {
    "antigen": (0, 7),
    "T": (1, 6),
    "S": (0, 1000),
    "F": (0, 100),
    "A": (0, 100),
    "D": (1, 2),
    "Rf": (0, 100),
    "Ra": (0, 100),
    "score": (0, 100),
}
_SET_LINE = re.compile(r"^#\s*set\b(.*)$")
_SET_BODY = re.compile(r"^\s+(\d+)\s+time_s=(\S+)\s+collisions=(\S+)\s*$")


class GeneFileError(ValueError):
    """A genetic sequence that cannot be used: names the file, line and field."""


@dataclass(frozen=True)
class Gene:
    """One behaviour (antibody): its antigen and attributes, integers as in the file."""

    antigen: int
    T: int
    S: int
    F: int
    A: int
    D: int
    Rf: int
    Ra: int
    score: int

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            lo, hi = RANGES[f.name]
            if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or not lo <= v <= hi:
                raise ValueError(f"gene field {f.name} = {v!r}: must be an integer in {lo}..{hi}")

    def line(self) -> str:
        """The gene as a file line of 9 integers."""
        return " ".join(str(int(getattr(self, f))) for f in FIELDS)


@dataclass(frozen=True)
class TaskResult:
    """How a solution set did on its task: time [s] and collisions (for equation (1))."""

    time_s: float
    collisions: float


@dataclass(frozen=True)
class GeneticSequence:
    """n solution sets; ``sets[i][j]`` is set i's behaviour for antigen index j (0-7)."""

    sets: tuple[tuple[Gene, ...], ...]
    results: tuple[TaskResult, ...] | None = None

    def __post_init__(self) -> None:
        if not self.sets:
            raise ValueError("genetic sequence: needs at least one solution set")
        for i, s in enumerate(self.sets):
            if [g.antigen for g in s] != list(range(N_ANTIGENS)):
                raise ValueError(f"genetic sequence: set {i + 1} must hold antigens 0-7 in order")
        if self.results is not None and len(self.results) != len(self.sets):
            raise ValueError(f"genetic sequence: {len(self.results)} task results for {len(self.sets)} sets")

    @property
    def n(self) -> int:
        """Number of solution sets."""
        return len(self.sets)

    def scores(self) -> np.ndarray:
        """n x 8 array of the final reinforcement scores [%]."""
        return np.array([[g.score for g in s] for s in self.sets], dtype=float)

    def fitness(self, rho: float, *, form: str = "normalised") -> np.ndarray:
        """Equation (1) over the sets' task results (``form``: see fitness.relative_fitness);
        equal shares 1/n when the file has none."""
        if self.results is None:
            return np.full(self.n, 1.0 / self.n)
        return relative_fitness([r.time_s for r in self.results], [r.collisions for r in self.results], rho=rho,
                                form=form)

    def digest(self) -> str:
        """sha256 of the canonical text (no header): a renamed or re-headed file is the same genes."""
        return hashlib.sha256(self.text().encode()).hexdigest()

    def text(self, header: str = "") -> str:
        """The file text: optional header comment, task-result lines, then the gene blocks."""
        out = [f"# {h}" if h else "#" for h in header.splitlines()] if header else []
        out.append("# antigen T S F A D Rf Ra score  (antigen 0-7 = Table 1 number - 1)")
        for k, s in enumerate(self.sets):
            if self.results is not None:
                r = self.results[k]
                out.append(f"# set {k + 1} time_s={r.time_s:g} collisions={r.collisions:g}")
            out.extend(g.line() for g in s)
        return "\n".join(out) + "\n"


def _parse_set_comment(body: str, where: str) -> tuple[int, TaskResult]:
    m = _SET_BODY.match(body)
    if not m:
        raise GeneFileError(f"{where}: task-result comment must read '# set K time_s=T collisions=C'")
    k = int(m.group(1))
    try:
        t, c = float(m.group(2)), float(m.group(3))
    except ValueError:
        raise GeneFileError(f"{where}: time_s and collisions must be numbers, got {m.group(2)!r} {m.group(3)!r}") from None
    if k < 1 or t < 0 or c < 0:
        raise GeneFileError(f"{where}: need set >= 1, time_s >= 0, collisions >= 0")
    return k, TaskResult(time_s=t, collisions=c)


def parse_genes(text: str, *, source: str = "<genes>") -> GeneticSequence:
    """Parse a genetic sequence; raises GeneFileError naming the line, field and allowed range."""
    genes: list[tuple[int, Gene]] = []
    results: dict[int, TaskResult] = {}
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        where = f"{source}:{lineno}"
        if not line:
            continue
        if line.startswith("#"):
            m = _SET_LINE.match(line)
            if m:
                k, r = _parse_set_comment(m.group(1), where)
                if k in results:
                    raise GeneFileError(f"{where}: task results for set {k} given twice")
                results[k] = r
            continue
        parts = line.split()
        if len(parts) != len(FIELDS):
            raise GeneFileError(f"{where}: expected 9 integers ({' '.join(FIELDS)}), got {len(parts)} values")
        values: dict[str, int] = {}
        for name, tok in zip(FIELDS, parts):
            lo, hi = RANGES[name]
            try:
                v = int(tok)
            except ValueError:
                raise GeneFileError(f"{where}: field {name} = {tok!r} is not an integer (allowed {lo}..{hi})") from None
            if not lo <= v <= hi:
                raise GeneFileError(f"{where}: field {name} = {v} is outside the allowed range {lo}..{hi}")
            values[name] = v
        genes.append((lineno, Gene(**values)))
    if not genes:
        raise GeneFileError(f"{source}: no gene lines")
    if len(genes) % N_ANTIGENS:
        raise GeneFileError(
            f"{source}: {len(genes)} gene lines is not a whole number of sets of {N_ANTIGENS} (one per antigen 0-7)"
        )
    sets: list[tuple[Gene, ...]] = []
    for start in range(0, len(genes), N_ANTIGENS):
        block = genes[start:start + N_ANTIGENS]
        k = start // N_ANTIGENS + 1
        seen: dict[int, int] = {}
        for lineno, g in block:
            if g.antigen in seen:
                raise GeneFileError(
                    f"{source}:{lineno}: set {k} (lines {block[0][0]}-{block[-1][0]}) has antigen {g.antigen}"
                    f" twice (also line {seen[g.antigen]}); each set needs antigens 0-7 once"
                )
            seen[g.antigen] = lineno
        sets.append(tuple(sorted((g for _, g in block), key=lambda g: g.antigen)))
    res: tuple[TaskResult, ...] | None = None
    if results:
        missing = [k for k in range(1, len(sets) + 1) if k not in results]
        extra = [k for k in results if k > len(sets)]
        if missing or extra:
            raise GeneFileError(
                f"{source}: task-result lines must cover every set 1..{len(sets)} or none;"
                f" missing {missing}, unknown {extra}"
            )
        res = tuple(results[k] for k in range(1, len(sets) + 1))
    return GeneticSequence(sets=tuple(sets), results=res)


def read_genes(path: str | Path) -> GeneticSequence:
    """Read a genetic sequence file; GeneFileError names the file, line and field."""
    p = Path(path)
    try:
        text = p.read_text()
    except FileNotFoundError:
        raise GeneFileError(f"{p}: no such genetic sequence file") from None
    except UnicodeDecodeError:
        raise GeneFileError(f"{p}: not a text file") from None
    return parse_genes(text, source=str(p))


def write_genes(
    path: str | Path,
    sets: Sequence[Sequence[Gene]],
    results: Sequence[TaskResult] | None = None,
    *,
    header: str = "",
) -> GeneticSequence:
    """Write sets (each 8 genes, antigen order is fixed here) and optional task results."""
    seq = GeneticSequence(
        sets=tuple(tuple(sorted(s, key=lambda g: g.antigen)) for s in sets),
        results=tuple(results) if results is not None else None,
    )
    Path(path).write_text(seq.text(header))
    return seq


def default_genes_path() -> Path:
    """The genetic sequence shipped with the package (client/data/default_genes.txt)."""
    from importlib import resources

    return Path(str(resources.files("ais.client") / "data" / "default_genes.txt"))
