"""Sampling an MIT LL encounter model, vectorised over many samples with numpy.

Initial network: the variables in topological order, each bin drawn with probability
(N + a) / sum(N + a) over its column for the parents' drawn bins (a: the Dirichlet
pseudo-count, 0 by default). Fixed variables (bins) are exact conditioning: the variables of
their ancestral closure are drawn jointly from the closure's joint distribution given the
fixed bins (the product of its tables, sliced), the rest ancestrally as before.

Dynamic network, 1 Hz, a Markov chain: every second each (t+1) variable is drawn from its
table given its parents' current bins (static variables' bins, the (t) values' bins, and any
(t+1) parent drawn before it), then the (t+1) bins become the (t) bins. (The published
MATLAB fast path picks the columns once from the initial state; not here.) A parent
configuration without counts (reachable: the data never saw it) keeps the variable's bin.
The static variables (G, A, L, v: no (t+1) copy) keep their initial bins in the network.

Values: a bin becomes a value uniform inside it, the zero bin exactly 0, a categorical
variable its 1-based bin. A dynamic variable's value is redrawn inside its bin when its bin
changes, else with its resample rate per second. In tracks L and v are the altitude and
airspeed integrated from the rates (encounters.mitll.tracks), so their resample rates do not
apply. Tracks leaving the limits (TrackLimits) are redrawn whole (or, given a start, their
dynamics). Everything here is in the file's units; encounters.mitll.units converts to SI.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pandas as pd

from encounters.errors import InputError
from encounters.mitll.reader import Network, ParameterFile, read
from encounters.mitll.tracks import TrackLimits, TrackSet, integrate
from encounters.mitll.units import ACCELERATION, ALTITUDE, SPEED, VERTICAL_RATE

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

# The largest joint table drawn for exact conditioning on fixed variables.
MAX_JOINT_CELLS = 20_000_000
# Tracks refused by the limits, per track asked for, before giving up.
MAX_REFUSED_PER_TRACK = 100
PERCENTILES = (0.01, 0.99)


class _Table:
    """One variable's conditional distribution, ready for vectorised draws."""

    def __init__(self, counts: FloatArray, pseudo_count: float) -> None:
        weights = counts + pseudo_count
        totals = weights.sum(axis=1)
        self.empty = totals <= 0.0  # configurations without counts
        cum = np.cumsum(weights, axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            cdf = cum / totals[:, None]  # x / x == 1.0 exactly: the last bin closes at 1
        cdf[self.empty] = np.arange(1, counts.shape[1] + 1) / counts.shape[1]
        self.prob = np.diff(cdf, axis=1, prepend=0.0)
        # cdf[:, k] for k < r - 1, each contiguous: bin = #{k : cdf[j, k] <= u}
        self.columns = tuple(np.ascontiguousarray(cdf[:, k]) for k in range(cdf.shape[1] - 1))
        self.has_empty = bool(self.empty.any())

    def draw(self, config: IntArray, u: FloatArray) -> IntArray:
        # a narrow accumulator: a third less memory traffic than int64
        out = np.zeros(config.shape, dtype=np.int8 if len(self.columns) < 127 else np.int64)
        for column in self.columns:
            out += column.take(config) <= u
        return out.astype(np.int64)


class BayesNetModel:
    """An MIT LL encounter model: its parameter file and the samplers."""

    def __init__(
        self,
        params: ParameterFile,
        *,
        pseudo_count_initial: float = 0.0,
        pseudo_count_transition: float = 0.0,
    ) -> None:
        for name, a in (
            ("pseudo_count_initial", pseudo_count_initial),
            ("pseudo_count_transition", pseudo_count_transition),
        ):
            if not (math.isfinite(a) and a >= 0.0):
                raise InputError(params.path, name, f"{a!r} is not a non-negative number")
        self.params = params
        self.pseudo_count_initial = float(pseudo_count_initial)
        self.pseudo_count_transition = float(pseudo_count_transition)
        net = params.initial
        self.labels = net.labels
        self.categorical = tuple(b is None for b in params.boundaries)
        self._initial = [
            _Table(_table(net, i), self.pseudo_count_initial) for i in range(len(net.labels))
        ]
        self._lo: list[FloatArray] = []
        self._width: list[FloatArray] = []
        for i, edges in enumerate(params.boundaries):
            if edges is None:
                lo, width = np.arange(1.0, net.r[i] + 1.0), np.zeros(net.r[i])
            else:
                lo, width = edges[:-1].copy(), np.diff(edges)
                z = params.zero_bins[i]
                if z is not None:
                    lo[z] = width[z] = 0.0
            self._lo.append(lo)
            self._width.append(width)
        tr = params.transition
        self._next = [j for j in tr.order if tr.counts[j] is not None]
        self._transition = {
            j: _Table(_table(tr, j), self.pseudo_count_transition) for j in self._next
        }
        self.limits = TrackLimits(self._span(SPEED), self._span(VERTICAL_RATE))

    # -- what the model is --------------------------------------------------------------

    @property
    def name(self) -> str:
        return self.params.name

    @property
    def path(self) -> str:
        return self.params.path

    @property
    def sha256(self) -> str:
        return self.params.sha256

    def __repr__(self) -> str:
        return f"BayesNetModel({self.name!r}, {len(self.labels)} variables)"

    def marginal(self, label: str) -> FloatArray:
        """P(bin) of an initial variable from the counts (pseudo-counts not applied)."""
        counts = self.params.initial.marginal_counts(self._index(label))
        return np.asarray(counts / counts.sum(), dtype=np.float64)

    def bins(self, label: str, values: npt.ArrayLike) -> IntArray:
        """1-based bins of values of an initial variable (a categorical's value is its bin)."""
        i = self._index(label)
        x = np.asarray(values, dtype=np.float64)
        edges = self.params.boundaries[i]
        r = self.params.initial.r[i]
        if edges is None:
            if np.any((x != np.round(x)) | (x < 1) | (x > r)):
                raise InputError(self.path, label, f"a categorical value is a bin from 1 to {r}")
            return x.astype(np.int64)
        if np.any((x < edges[0]) | (x > edges[-1])) or not np.all(np.isfinite(x)):
            raise InputError(
                self.path, label, f"outside the model's range [{edges[0]:g}, {edges[-1]:g}]"
            )
        return np.clip(np.searchsorted(edges, x, side="right"), 1, r).astype(np.int64)

    # -- initial network -----------------------------------------------------------------

    def sample_initial(
        self, n: int, rng: np.random.Generator, fixed: Mapping[str, int] | None = None
    ) -> pd.DataFrame:
        """n initial states: one column per initial variable, named as the file labels them,
        in the file's units (categorical variables as their 1-based bin). fixed: label ->
        1-based bin; the others are drawn from the model conditioned on them."""
        _, values = self._draw_initial(n, rng, self._fixed_bins(fixed))
        return self._frame(values)

    def _draw_initial(
        self, n: int, rng: np.random.Generator, fixed: dict[int, int]
    ) -> tuple[IntArray, FloatArray]:
        """(n, variables) 0-based bins and values."""
        net = self.params.initial
        # Column-major: each variable's bins and values contiguous.
        bins = np.zeros((n, len(net.labels)), dtype=np.int64, order="F")
        done = set(fixed)
        for i, b in fixed.items():
            bins[:, i] = b
        if fixed:
            done |= self._draw_closure(bins, rng, fixed)
        for i in net.order:
            if i not in done:
                bins[:, i] = self._initial[i].draw(self._config(net, i, bins), rng.random(n))
        values = np.empty(bins.shape, order="F")
        for i in range(len(net.labels)):
            values[:, i] = self._value(i, bins[:, i], rng)
        return bins, values

    def _draw_closure(
        self, bins: IntArray, rng: np.random.Generator, fixed: dict[int, int]
    ) -> set[int]:
        """Draw the fixed variables' ancestors jointly given the fixed bins; their indices."""
        net = self.params.initial
        closure: set[int] = set()
        todo = list(fixed)
        while todo:
            i = todo.pop()
            if i not in closure:
                closure.add(i)
                todo.extend(net.parents[i])
        members = sorted(closure)
        shape = [net.r[i] for i in members]
        if math.prod(shape) > MAX_JOINT_CELLS:
            raise InputError(
                self.path,
                "fixed",
                "too many variables below the fixed ones to condition on them exactly",
            )
        joint = np.ones(shape)
        for i in members:
            ps = net.parents[i]
            factor = self._initial[i].prob.reshape([net.r[p] for p in ps[::-1]] + [net.r[i]])
            axes = [*ps[::-1], i]
            factor = factor.transpose(np.argsort(axes))  # axes now in ascending variable order
            joint = joint * factor.reshape([net.r[v] if v in axes else 1 for v in members])
        where = tuple(fixed[v] if v in fixed else slice(None) for v in members)
        free = [v for v in members if v not in fixed]
        conditional = np.asarray(joint[where], dtype=np.float64).ravel()
        total = conditional.sum()
        if not total > 0.0:
            named = ", ".join(f"{self.labels[v]}={b + 1}" for v, b in sorted(fixed.items()))
            raise InputError(self.path, "fixed", f"{named} has probability 0 in the model")
        if free:
            n = bins.shape[0]
            cdf = np.cumsum(conditional) / total
            pick = np.minimum(np.searchsorted(cdf, rng.random(n), side="right"), cdf.size - 1)
            for v, b in zip(free, np.unravel_index(pick, [net.r[v] for v in free]), strict=True):
                bins[:, v] = b
        return closure

    def _config(self, net: Network, i: int, bins: IntArray) -> IntArray:
        config = np.zeros(bins.shape[0], dtype=np.int64)
        for p, stride in zip(net.parents[i], net.strides(i), strict=True):
            config += bins[:, p] * stride
        return config

    def _value(self, i: int, bins: IntArray, rng: np.random.Generator) -> FloatArray:
        """Dequantise: uniform inside the bin, 0 in the zero bin, the 1-based bin if categorical."""
        if self.categorical[i]:
            return self._lo[i].take(bins)
        x: FloatArray = rng.random(int(bins.shape[0]))
        x *= self._width[i].take(bins)
        x += self._lo[i].take(bins)
        return x

    def _fixed_bins(self, fixed: Mapping[str, int] | None) -> dict[int, int]:
        out: dict[int, int] = {}
        for label, b in (fixed or {}).items():
            i = self._index(label, "fixed")
            r = self.params.initial.r[i]
            if isinstance(b, bool) or not isinstance(b, int | np.integer) or not 1 <= b <= r:
                raise InputError(self.path, f"fixed.{label}", f"{b!r} is not a bin from 1 to {r}")
            out[i] = int(b) - 1
        return out

    def _index(self, label: str, field: str = "variable") -> int:
        if label not in self.labels:
            raise InputError(
                self.path,
                field,
                f"no variable {label!r} (the model's: " + ", ".join(self.labels) + ")",
            )
        return self.labels.index(label)

    def _frame(self, values: FloatArray) -> pd.DataFrame:
        """The continuous columns as one float block (no copy of F-ordered values), the
        categorical ones inserted as int64."""
        continuous = [i for i, cat in enumerate(self.categorical) if not cat]
        if continuous == list(range(continuous[0], continuous[-1] + 1)) if continuous else False:
            block = values[:, continuous[0] : continuous[-1] + 1]
        else:
            block = values[:, continuous]
        frame = pd.DataFrame(block, columns=[self.labels[i] for i in continuous], copy=False)
        for i, label in enumerate(self.labels):
            if self.categorical[i]:
                frame.insert(i, label, values[:, i].astype(np.int64))
        return frame

    # -- dynamic network and tracks -------------------------------------------------------

    def sample_track(
        self,
        duration_s: float,
        rng: np.random.Generator,
        start: Mapping[str, float] | None = None,
        *,
        fixed: Mapping[str, int] | None = None,
        limits: bool = True,
    ) -> pd.DataFrame:
        """One track at 1 Hz, t_s = 0 .. duration_s, with t_s and a column per variable (the
        file's units). start: label -> initial value (the bins follow); the rest is drawn."""
        return self.sample_tracks(
            1, duration_s, rng, start=start, fixed=fixed, limits=limits
        ).frame(0)

    def sample_tracks(
        self,
        n: int,
        duration_s: float,
        rng: np.random.Generator,
        *,
        start: Mapping[str, float] | None = None,
        fixed: Mapping[str, int] | None = None,
        limits: bool = True,
    ) -> TrackSet:
        """n tracks at once (see TrackSet); with limits, tracks leaving self.limits are
        redrawn until n stay within them."""
        steps = _steps(duration_s, self.path)
        if n < 0:
            raise InputError(self.path, "n", f"{n} tracks: must be >= 0")
        fixed_bins = self._fixed_bins(fixed)
        start_values = self._start(start, fixed_bins)
        if limits and start_values:
            probe = {self.labels[i]: np.full((1, 1), x) for i, x in start_values.items()}
            if not self.limits.accept(probe)[0]:
                raise InputError(self.path, "start", f"outside the track limits ({self.limits})")
        parts: list[tuple[dict[str, FloatArray], dict[str, npt.NDArray[np.int16]]]] = []
        have = rejected = empty = 0
        rate = 1.0
        while not parts or have < n:
            need = n - have
            if rejected > MAX_REFUSED_PER_TRACK * n + 10_000:
                raise InputError(
                    self.path,
                    "limits",
                    f"{rejected} tracks left the limits ({self.limits}) before "
                    f"{n} stayed within them",
                )
            batch = need if rate >= 1.0 else min(int(need / max(rate, 0.01) * 1.1) + 8, 50 * need)
            bins0, values0 = self._draw_initial(batch, rng, fixed_bins)
            for i, x in start_values.items():
                values0[:, i] = x
            values, bins, hits = self._run_chain(bins0, values0, steps, rng)
            empty += hits
            ok = self.limits.accept(values) if limits else np.ones(batch, dtype=bool)
            keep = np.flatnonzero(ok)[:need]
            # Tracks drawn after the n-th accepted one are discarded, not counted as refused.
            seen = int(keep[-1]) + 1 if 0 < keep.size == need else batch
            rejected += seen - keep.size
            rate = max(keep.size, 1) / max(seen, 1)
            parts.append(
                ({k: v[keep] for k, v in values.items()}, {k: v[keep] for k, v in bins.items()})
            )
            have += keep.size
        return TrackSet(
            labels=self.labels,
            categorical=self.categorical,
            t_s=np.arange(steps + 1, dtype=np.int64),
            values={k: np.concatenate([p[0][k] for p in parts]) for k in self.labels},
            bins={k: np.concatenate([p[1][k] for p in parts]) for k in self.labels},
            rejected=rejected,
            empty_columns=empty,
        )

    def _start(
        self, start: Mapping[str, float] | None, fixed_bins: dict[int, int]
    ) -> dict[int, float]:
        """The start's values by variable, adding their 0-based bins to fixed_bins."""
        out: dict[int, float] = {}
        for label, value in (start or {}).items():
            i = self._index(label, "start")
            b = int(self.bins(label, value)) - 1
            if fixed_bins.get(i, b) != b:
                raise InputError(self.path, f"start.{label}", "contradicts the fixed bin")
            fixed_bins[i] = b
            out[i] = float(value)
        return out

    def _run_chain(
        self, bins0: IntArray, values0: FloatArray, steps: int, rng: np.random.Generator
    ) -> tuple[dict[str, FloatArray], dict[str, npt.NDArray[np.int16]], int]:
        """The Markov chain from the initial states: (values, 1-based bins, empty draws)."""
        params, tr = self.params, self.params.transition
        n = int(bins0.shape[0])
        state = bins0.copy(order="F")
        current = {
            params.initial_of[j]: values0[:, params.initial_of[j]].copy() for j in self._next
        }
        # Time-major while sampling (each second's row contiguous); (n, T+1) views at the end.
        dyn_values = {i: np.empty((steps + 1, n)) for i in current}
        dyn_bins = {i: np.empty((steps + 1, n), dtype=np.int16) for i in current}
        for i in current:
            dyn_values[i][0] = current[i]
            dyn_bins[i][0] = state[:, i]
        # Parent sources: ("next", j) for a (t+1) parent drawn this step, else the state.
        plans = []
        for j in self._next:
            sources = [
                (
                    p in self._transition,
                    p if p in self._transition else params.initial_of[p],
                    stride,
                )
                for p, stride in zip(tr.parents[j], tr.strides(j), strict=True)
            ]
            plans.append((j, params.initial_of[j], sources))
        empty = 0
        for t in range(1, steps + 1):
            drawn: dict[int, IntArray] = {}
            for j, i, sources in plans:
                config = np.zeros(n, dtype=np.int64)
                for is_next, k, stride in sources:
                    config += (drawn[k] if is_next else state[:, k]) * stride
                table = self._transition[j]
                b = table.draw(config, rng.random(n))
                if table.has_empty:
                    miss = table.empty.take(config)
                    empty += int(miss.sum())
                    b = np.where(miss, state[:, i], b)
                drawn[j] = b
            for j, i, _ in plans:
                b = drawn[j]
                redraw = (b != state[:, i]) | (rng.random(n) < params.resample_rates[i])
                fresh = self._value(i, b, rng)
                current[i] = np.where(redraw, fresh, current[i])
                dyn_values[i][t] = current[i]
                dyn_bins[i][t] = b
            for j, i, _ in plans:
                state[:, i] = drawn[j]
        values: dict[str, FloatArray] = {}
        bins: dict[str, npt.NDArray[np.int16]] = {}
        for i, label in enumerate(self.labels):
            if i in dyn_values:
                values[label] = dyn_values[i].T
                bins[label] = (dyn_bins[i] + np.int16(1)).T
            else:
                values[label] = np.broadcast_to(values0[:, i : i + 1], (n, steps + 1))
                bins[label] = np.broadcast_to(
                    (bins0[:, i : i + 1] + 1).astype(np.int16), (n, steps + 1)
                )
        # The altitude and airspeed follow the rates (hdot in ft/min, 1 s steps).
        if ALTITUDE in values and VERTICAL_RATE in values and not self._is_cat(ALTITUDE):
            values[ALTITUDE] = integrate(
                values0[:, self.labels.index(ALTITUDE)], values[VERTICAL_RATE] / 60.0
            )
        if SPEED in values and ACCELERATION in values and not self._is_cat(SPEED):
            values[SPEED] = integrate(values0[:, self.labels.index(SPEED)], values[ACCELERATION])
        return values, bins, empty

    def _is_cat(self, label: str) -> bool:
        return self.categorical[self.labels.index(label)]

    def _span(self, label: str) -> tuple[float, float] | None:
        """Edges of the bins holding the 1st and the 99th percentile of label's marginal."""
        if label not in self.labels or self._is_cat(label):
            return None
        edges = self.params.boundaries[self.labels.index(label)]
        assert edges is not None
        cum = np.cumsum(self.marginal(label))
        lo = int(np.searchsorted(cum, PERCENTILES[0] - 1e-12))
        hi = int(np.searchsorted(cum, PERCENTILES[1] - 1e-12))
        return float(edges[lo]), float(edges[min(hi, edges.size - 2) + 1])


def _table(net: Network, i: int) -> FloatArray:
    table = net.counts[i]
    assert table is not None
    return table


def _steps(duration_s: float, source: str) -> int:
    steps = round(float(duration_s))
    if steps < 0 or not math.isclose(steps, float(duration_s), abs_tol=1e-9):
        raise InputError(
            source, "duration_s", f"{duration_s!r} is not a whole number of seconds >= 0 (1 Hz)"
        )
    return int(steps)


def load(
    path: str | Path, *, pseudo_count_initial: float = 0.0, pseudo_count_transition: float = 0.0
) -> BayesNetModel:
    """Read an MIT LL parameter file (MitllFormatError if it is not one) into a model."""
    return BayesNetModel(
        read(path),
        pseudo_count_initial=pseudo_count_initial,
        pseudo_count_transition=pseudo_count_transition,
    )
