"""Reader of MIT Lincoln Laboratory encounter-model parameter files.

The format (plain text; ../data/README.md names the files shipped): ten sections in this
order, each a line `# name` followed by its data, numbers separated by whitespace.

* `labels_initial`, `labels_transition`: comma-separated quoted variable names. The transition
  network holds the initial variables that do not change (e.g. "G", "L") and a `(t)` and a
  `(t+1)` copy of each dynamic one (e.g. "\\dot h(t)", "\\dot h(t+1)").
* `G_initial`, `G_transition`: n x n adjacency matrices, one row a line; G[i][j] = 1 makes
  variable i a parent of variable j. Both must be acyclic.
* `r_initial`, `r_transition`: the number of bins of each variable.
* `N_initial`, `N_transition`: one line of count tables concatenated in variable order. The
  table of variable i has r_i rows (its bins) and q_i columns (the configurations of its
  parents, q_i the product of their r), stored column-major (bin fastest), configurations
  numbered with the lowest-index parent fastest. `N_transition` holds the tables of the
  `(t+1)` variables only; the other transition variables must have no parents.
* `boundaries`: per initial variable `*` (categorical: the value is the 1-based bin) or its
  r + 1 increasing bin edges.
* `resample_rates`: per initial variable, the probability per second of redrawing its value
  inside its current bin.

Derived on load: the temporal map ((t) variable -> its (t+1) copy), the initial variable each
transition variable copies, the zero bins (edges straddling 0, whose value is exactly 0) and
a topological order of each network. Checked on load: the structure above, counts finite and
non-negative, every table of a network summing to the same total, and every child's table,
summed over its bins, giving each parent's marginal (from the parent's own table, or for a
transition parent without one, the same marginal from each of its children). Any failure is
a MitllFormatError naming the file and the section.
"""

from __future__ import annotations

import hashlib
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from encounters.errors import InputError

FloatArray = npt.NDArray[np.float64]

SECTIONS = (
    "labels_initial",
    "G_initial",
    "r_initial",
    "N_initial",
    "labels_transition",
    "G_transition",
    "r_transition",
    "N_transition",
    "boundaries",
    "resample_rates",
)
# Relative tolerance of the consistency checks (the shipped counts are integers and agree
# exactly; the tolerance only allows for files written with rounded non-integer counts).
CONSISTENCY_RTOL = 1e-9
_T = re.compile(r"^(.*\S)\s*\(t\)$")
_T1 = re.compile(r"^(.*\S)\s*\(t\+1\)$")


class MitllFormatError(InputError):
    """A parameter file that is not a valid MIT LL encounter model: names file and section."""

    def __init__(self, path: str | Path, section: str, problem: str) -> None:
        super().__init__(str(path), section, problem)

    @property
    def section(self) -> str:
        return self.field


@dataclass(frozen=True, eq=False)
class Network:
    """One Bayesian network of a parameter file."""

    labels: tuple[str, ...]
    parents: tuple[tuple[int, ...], ...]  # ascending variable indices
    r: tuple[int, ...]
    # counts[i]: shape (q_i, r_i), row j the counts of i's bins under parent configuration j;
    # None for a variable without a table (a transition variable that is not a (t+1) copy).
    counts: tuple[FloatArray | None, ...]
    order: tuple[int, ...]  # topological: every parent before its children

    def index(self, label: str) -> int:
        return self.labels.index(label)

    def strides(self, i: int) -> tuple[int, ...]:
        """Multiplier of each parent's 0-based bin in i's configuration index."""
        out, stride = [], 1
        for p in self.parents[i]:
            out.append(stride)
            stride *= self.r[p]
        return tuple(out)

    def marginal_counts(self, i: int) -> FloatArray:
        """Counts of i's bins summed over its parents' configurations (needs i's table)."""
        table = self.counts[i]
        if table is None:
            raise ValueError(f"{self.labels[i]} has no count table")
        return np.asarray(table.sum(axis=0), dtype=np.float64)


@dataclass(frozen=True, eq=False)
class ParameterFile:
    """Everything a parameter file says, with what is derived from it."""

    path: str
    sha256: str
    initial: Network
    transition: Network
    boundaries: tuple[FloatArray | None, ...]  # r + 1 edges; None for a categorical variable
    resample_rates: tuple[float, ...]
    temporal_map: tuple[tuple[int, int], ...]  # (index of X(t), index of X(t+1)), transition
    initial_of: tuple[int, ...]  # per transition variable, the initial variable it copies
    zero_bins: tuple[int | None, ...]  # per initial variable, 0-based

    @property
    def name(self) -> str:
        return Path(self.path).stem

    @property
    def dynamic(self) -> tuple[int, ...]:
        """Initial indices of the dynamic variables (those with (t) and (t+1) copies)."""
        return tuple(self.initial_of[t] for t, _ in self.temporal_map)


def read(path: str | Path) -> ParameterFile:
    """Read and check one parameter file; MitllFormatError on anything wrong."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise MitllFormatError(path, "file", f"cannot read: {exc.strerror or exc}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise MitllFormatError(path, "file", "not a text file") from None
    sections = _split(path, text)
    return _parse(path, hashlib.sha256(raw).hexdigest(), sections)


def _split(path: Path, text: str) -> dict[str, list[str]]:
    """The data lines of each section, checking the headers' names and order."""
    out: dict[str, list[str]] = {}
    current: str | None = None
    for line in text.splitlines():
        stripped = line.strip()
        if not stripped:
            continue
        if stripped.startswith("#"):
            name = stripped[1:].strip()
            expected = SECTIONS[len(out)] if len(out) < len(SECTIONS) else None
            if name != expected:
                where = f"expected '# {expected}'" if expected else "after resample_rates"
                raise MitllFormatError(path, name or "#", f"unexpected section header ({where})")
            out[name] = []
            current = name
        elif current is None:
            raise MitllFormatError(path, SECTIONS[0], "text before the first section header")
        else:
            out[current].append(stripped)
    if len(out) < len(SECTIONS):
        missing = SECTIONS[len(out)]
        after = f"the file ends after {SECTIONS[len(out) - 1]}" if out else "the file is empty"
        raise MitllFormatError(path, missing, f"missing ({after}; truncated?)")
    return out


def _parse(path: Path, sha256: str, sec: dict[str, list[str]]) -> ParameterFile:
    labels_i = _labels(path, "labels_initial", sec["labels_initial"])
    n_i = len(labels_i)
    g_i = _graph(path, "G_initial", sec["G_initial"], labels_i)
    order_i = _topological(path, "G_initial", labels_i, _parents(g_i))
    r_i = _bins(path, "r_initial", sec["r_initial"], n_i)
    tables_i = tuple(range(n_i))
    counts_i = _tables(path, "N_initial", sec["N_initial"], labels_i, g_i, r_i, tables_i)
    initial = Network(labels_i, _parents(g_i), r_i, counts_i, order_i)

    labels_t = _labels(path, "labels_transition", sec["labels_transition"])
    n_t = len(labels_t)
    initial_of, temporal_map, nexts = _temporal(path, labels_t, labels_i)
    g_t = _graph(path, "G_transition", sec["G_transition"], labels_t)
    order_t = _topological(path, "G_transition", labels_t, _parents(g_t))
    for j in range(n_t):
        if j not in nexts and g_t[:, j].any():
            raise MitllFormatError(
                path,
                "G_transition",
                f"{_q(labels_t[j])} has parents; only (t+1) variables may have parents",
            )
    r_t = _bins(path, "r_transition", sec["r_transition"], n_t)
    for j, i in enumerate(initial_of):
        if r_t[j] != r_i[i]:
            raise MitllFormatError(
                path,
                "r_transition",
                f"{_q(labels_t[j])} has {r_t[j]} bins but {_q(labels_i[i])} has {r_i[i]}",
            )
    counts_t = _tables(
        path, "N_transition", sec["N_transition"], labels_t, g_t, r_t, tuple(sorted(nexts))
    )
    transition = Network(labels_t, _parents(g_t), r_t, counts_t, order_t)

    boundaries = _boundaries(path, sec["boundaries"], labels_i, r_i)
    rates = _numbers(path, "resample_rates", " ".join(sec["resample_rates"]).split())
    if rates.size != n_i:
        raise MitllFormatError(
            path,
            "resample_rates",
            f"{_count(rates.size, 'number')}, expected {n_i} (one a variable)",
        )
    if np.any((rates < 0) | (rates > 1)):
        bad = int(np.flatnonzero((rates < 0) | (rates > 1))[0])
        raise MitllFormatError(
            path, "resample_rates", f"{_q(labels_i[bad])}: {rates[bad]:g} is not a probability"
        )

    _check_consistency(path, "N_initial", initial)
    _check_consistency(path, "N_transition", transition)
    return ParameterFile(
        path=str(path),
        sha256=sha256,
        initial=initial,
        transition=transition,
        boundaries=boundaries,
        resample_rates=tuple(float(x) for x in rates),
        temporal_map=temporal_map,
        initial_of=initial_of,
        zero_bins=tuple(_zero_bin(b) for b in boundaries),
    )


def _q(label: str) -> str:
    """A variable named as the file quotes it."""
    return f'"{label}"'


def _count(n: int, word: str) -> str:
    return f"{n} {word}" if n == 1 else f"{n} {word}s"


def _one_line(path: Path, section: str, lines: list[str]) -> str:
    if len(lines) != 1:
        raise MitllFormatError(path, section, f"{_count(len(lines), 'line')}, expected 1")
    return lines[0]


def _labels(path: Path, section: str, lines: list[str]) -> tuple[str, ...]:
    out: list[str] = []
    for item in _one_line(path, section, lines).split(","):
        item = item.strip()
        if len(item) < 3 or item[0] != '"' or item[-1] != '"' or '"' in item[1:-1]:
            raise MitllFormatError(path, section, f"not a quoted variable name: {item!r}")
        name = item[1:-1].strip()
        if not name:
            raise MitllFormatError(path, section, "an empty variable name")
        if name in out:
            raise MitllFormatError(path, section, f"variable {_q(name)} named twice")
        out.append(name)
    return tuple(out)


def _numbers(path: Path, section: str, tokens: list[str]) -> FloatArray:
    try:
        values = np.array(tokens, dtype=np.float64)
    except ValueError:
        for k, token in enumerate(tokens):
            try:
                float(token)
            except ValueError:
                raise MitllFormatError(
                    path, section, f"not a number: {token[:20]!r} (number {k + 1})"
                ) from None
        raise  # unreachable: numpy refused a token float() accepts
    if not np.all(np.isfinite(values)):
        k = int(np.flatnonzero(~np.isfinite(values))[0])
        raise MitllFormatError(path, section, f"not finite: {tokens[k]!r} (number {k + 1})")
    return values


def _integers(path: Path, section: str, tokens: list[str]) -> npt.NDArray[np.int64]:
    values = _numbers(path, section, tokens)
    if np.any(values != np.round(values)):
        k = int(np.flatnonzero(values != np.round(values))[0])
        raise MitllFormatError(path, section, f"not an integer: {tokens[k]!r}")
    return values.astype(np.int64)


def _graph(
    path: Path, section: str, lines: list[str], labels: tuple[str, ...]
) -> npt.NDArray[np.bool_]:
    n = len(labels)
    if len(lines) != n:
        raise MitllFormatError(
            path, section, f"{_count(len(lines), 'row')}, expected {n} (one a variable)"
        )
    rows = []
    for k, line in enumerate(lines):
        row = _integers(path, section, line.split())
        if row.size != n:
            raise MitllFormatError(
                path, section, f"row {k + 1}: {_count(row.size, 'number')}, expected {n}"
            )
        if np.any((row != 0) & (row != 1)):
            raise MitllFormatError(path, section, f"row {k + 1}: entries must be 0 or 1")
        rows.append(row)
    return np.asarray(np.array(rows, dtype=np.int64) == 1, dtype=np.bool_)


def _bins(path: Path, section: str, lines: list[str], n: int) -> tuple[int, ...]:
    r = _integers(path, section, _one_line(path, section, lines).split())
    if r.size != n:
        raise MitllFormatError(
            path, section, f"{_count(r.size, 'number')}, expected {n} (one a variable)"
        )
    if np.any(r < 1):
        raise MitllFormatError(path, section, "a variable with fewer than 1 bin")
    return tuple(int(x) for x in r)


def _tables(
    path: Path,
    section: str,
    lines: list[str],
    labels: tuple[str, ...],
    g: npt.NDArray[np.bool_],
    r: tuple[int, ...],
    with_table: tuple[int, ...],
) -> tuple[FloatArray | None, ...]:
    sizes = {i: r[i] * math.prod(r[p] for p in np.flatnonzero(g[:, i])) for i in with_table}
    expected = sum(sizes.values())
    tokens = " ".join(lines).split()
    if len(tokens) != expected:
        raise MitllFormatError(
            path,
            section,
            f"{_count(len(tokens), 'number')}, expected {expected} (the count tables of "
            f"{_count(len(with_table), 'variable')}; truncated?)",
        )
    values = _numbers(path, section, tokens)
    if np.any(values < 0):
        k = int(np.flatnonzero(values < 0)[0])
        raise MitllFormatError(path, section, f"negative count {tokens[k]} (number {k + 1})")
    out: list[FloatArray | None] = [None] * len(labels)
    start = 0
    for i in with_table:
        table = values[start : start + sizes[i]].reshape(-1, r[i])  # row = configuration
        table.setflags(write=False)
        out[i] = table
        start += sizes[i]
    return tuple(out)


def _parents(g: npt.NDArray[np.bool_]) -> tuple[tuple[int, ...], ...]:
    return tuple(tuple(int(p) for p in np.flatnonzero(g[:, i])) for i in range(g.shape[0]))


def _topological(
    path: Path, section: str, labels: tuple[str, ...], parents: tuple[tuple[int, ...], ...]
) -> tuple[int, ...]:
    """Kahn's order (lowest index first among the ready); MitllFormatError on a cycle."""
    n = len(labels)
    waiting = [len(p) for p in parents]
    children: list[list[int]] = [[] for _ in range(n)]
    for j, ps in enumerate(parents):
        for p in ps:
            children[p].append(j)
    ready = sorted(i for i in range(n) if waiting[i] == 0)
    order: list[int] = []
    while ready:
        i = ready.pop(0)
        order.append(i)
        for j in children[i]:
            waiting[j] -= 1
            if waiting[j] == 0:
                ready.append(j)
        ready.sort()
    if len(order) < n:
        raise MitllFormatError(
            path,
            section,
            "a cycle: "
            + " -> ".join(labels[i] for i in _a_cycle(parents, set(range(n)) - set(order))),
        )
    return tuple(order)


def _a_cycle(parents: tuple[tuple[int, ...], ...], left: set[int]) -> list[int]:
    """A cycle among the variables Kahn's order could not place (each has a parent there)."""
    walk = [min(left)]
    while True:
        step = min(p for p in parents[walk[-1]] if p in left)
        if step in walk:
            cycle = walk[walk.index(step) :] + [step]
            return cycle[::-1]  # parent -> child
        walk.append(step)


def _temporal(
    path: Path, labels_t: tuple[str, ...], labels_i: tuple[str, ...]
) -> tuple[tuple[int, ...], tuple[tuple[int, int], ...], set[int]]:
    """(initial variable of each transition variable, temporal map, the (t+1) indices)."""
    section = "labels_transition"
    initial_of: list[int] = []
    copies: dict[str, dict[str, int]] = {"": {}, "(t)": {}, "(t+1)": {}}
    for j, label in enumerate(labels_t):
        m_t, m_t1 = _T.match(label), _T1.match(label)
        base, kind = (
            (m_t.group(1), "(t)") if m_t else (m_t1.group(1), "(t+1)") if m_t1 else (label, "")
        )
        if base not in labels_i:
            raise MitllFormatError(
                path, section, f"{_q(label)}: no initial variable {_q(base)} in labels_initial"
            )
        if base in copies[kind]:
            raise MitllFormatError(path, section, f"{_q(label)}: {_q(base)} copied twice")
        copies[kind][base] = j
        initial_of.append(labels_i.index(base))
    static, now, nexts = copies[""], copies["(t)"], copies["(t+1)"]
    for base in sorted(now.keys() ^ nexts.keys()):
        has, lacks = ("(t)", "(t+1)") if base in now else ("(t+1)", "(t)")
        raise MitllFormatError(path, section, f"{_q(base)} has a {has} copy but no {lacks} copy")
    for base in sorted(static.keys() & now.keys()):
        raise MitllFormatError(path, section, f"{_q(base)} is both static and dynamic")
    tmap = tuple(sorted((now[b], nexts[b]) for b in now))
    return tuple(initial_of), tmap, set(nexts.values())


def _boundaries(
    path: Path, lines: list[str], labels: tuple[str, ...], r: tuple[int, ...]
) -> tuple[FloatArray | None, ...]:
    if len(lines) != len(labels):
        raise MitllFormatError(
            path,
            "boundaries",
            f"{_count(len(lines), 'line')}, expected {len(labels)} (one a variable)",
        )
    out: list[FloatArray | None] = []
    for i, line in enumerate(lines):
        if line == "*":
            out.append(None)
            continue
        edges = _numbers(path, "boundaries", line.split())
        if edges.size != r[i] + 1:
            raise MitllFormatError(
                path,
                "boundaries",
                f"{_q(labels[i])}: {edges.size} edges, expected {r[i] + 1} ({r[i]} bins)",
            )
        if np.any(np.diff(edges) <= 0):
            raise MitllFormatError(path, "boundaries", f"{_q(labels[i])}: edges not increasing")
        edges.setflags(write=False)
        out.append(edges)
    return tuple(out)


def _zero_bin(edges: FloatArray | None) -> int | None:
    if edges is None:
        return None
    hits = np.flatnonzero((edges[:-1] < 0) & (edges[1:] > 0))
    return int(hits[0]) if hits.size else None


def _parent_marginals(net: Network, j: int) -> dict[int, FloatArray]:
    """Marginal counts of each parent of j, from j's table."""
    table = net.counts[j]
    assert table is not None
    ps = net.parents[j]
    joint = table.sum(axis=1).reshape([net.r[p] for p in ps], order="F")  # axis a = ps[a]
    return {p: joint.sum(axis=tuple(b for b in range(len(ps)) if b != a)) for a, p in enumerate(ps)}


def _check_consistency(path: Path, section: str, net: Network) -> None:
    with_table = [i for i, t in enumerate(net.counts) if t is not None]
    if not with_table:
        return
    first = with_table[0]
    total = float(net.marginal_counts(first).sum())
    for i in with_table[1:]:
        other = float(net.marginal_counts(i).sum())
        if not math.isclose(other, total, rel_tol=CONSISTENCY_RTOL):
            raise MitllFormatError(
                path,
                section,
                f"table totals differ: {_q(net.labels[first])} {total:.17g}, "
                f"{_q(net.labels[i])} {other:.17g}",
            )
    reference: dict[int, tuple[int, FloatArray]] = {
        i: (i, net.marginal_counts(i)) for i in with_table
    }
    for j in with_table:
        for p, marginal in _parent_marginals(net, j).items():
            if p not in reference:
                reference[p] = (j, marginal)
                continue
            source, expected = reference[p]
            if not np.allclose(marginal, expected, rtol=CONSISTENCY_RTOL, atol=0.0):
                k = int(np.argmax(np.abs(marginal - expected)))
                whose = "its own table" if source == p else f"{_q(net.labels[source])}'s table"
                raise MitllFormatError(
                    path,
                    section,
                    f"{_q(net.labels[j])}'s table gives {_q(net.labels[p])} bin {k + 1} a count "
                    f"of {marginal[k]:.17g}, {whose} {expected[k]:.17g}",
                )
