"""Exact distributions of an MIT LL model computed from its counts by enumeration, and a
chi-square test against them: for the sampler's tests and its benchmark. Written apart from
the sampler (no shared code path beyond the reader's tables)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from scipy import stats  # type: ignore[import-untyped]

from encounters.mitll import BayesNetModel

FloatArray = npt.NDArray[np.float64]
State = dict[int, int]  # initial variable index -> 0-based bin
Joint = dict[tuple[int, ...], float]  # next bins of the (t+1) variables -> probability


def chi2_p(observed: npt.ArrayLike, probs: npt.ArrayLike) -> float:
    """Pearson's chi-square p-value of counts against probabilities; cells expecting fewer
    than 5 are pooled; any count in a cell of probability 0 gives p = 0."""
    obs = np.asarray(observed, dtype=np.float64).ravel()
    p = np.asarray(probs, dtype=np.float64).ravel()
    p = p / p.sum()
    if obs[p == 0].sum() > 0:
        return 0.0
    expected = p * obs.sum()
    big = expected >= 5
    o = np.append(obs[big], obs[~big].sum())
    e = np.append(expected[big], expected[~big].sum())
    if e[-1] == 0:
        o, e = o[:-1], e[:-1]
    if o.size < 2:
        return 1.0
    return float(stats.chisquare(o, e).pvalue)


def bins_of(model: BayesNetModel, label: str, values: npt.ArrayLike) -> npt.NDArray[np.int64]:
    """0-based bins, computed here from the edges (not with the model's own helper)."""
    i = model.labels.index(label)
    x = np.asarray(values, dtype=np.float64)
    edges = model.params.boundaries[i]
    if edges is None:
        return x.astype(np.int64) - 1
    return np.digitize(x, edges[1:-1]).astype(np.int64)


def next_variables(model: BayesNetModel) -> list[int]:
    """The (t+1) variables (transition indices) in the order the sampler draws them."""
    tr = model.params.transition
    return [j for j in tr.order if tr.counts[j] is not None]


def column(model: BayesNetModel, j: int, state: State, drawn: dict[int, int]) -> FloatArray:
    """P(transition variable j | its parents): state by initial index, drawn by (t+1) index.
    A configuration without counts keeps the bin (the sampler's documented rule)."""
    p, tr = model.params, model.params.transition
    config, stride = 0, 1
    for q in tr.parents[j]:
        config += (drawn[q] if q in drawn else state[p.initial_of[q]]) * stride
        stride *= tr.r[q]
    counts = tr.counts[j]
    assert counts is not None
    col = counts[config]
    if col.sum() == 0:
        return np.asarray(np.eye(tr.r[j])[state[p.initial_of[j]]], dtype=np.float64)
    return np.asarray(col / col.sum(), dtype=np.float64)


def step_joint(model: BayesNetModel, state: State) -> Joint:
    """P(the next bins of the (t+1) variables, in next_variables order) from a state."""
    nexts = next_variables(model)
    out: Joint = {}

    def walk(k: int, drawn: dict[int, int], prob: float) -> None:
        if k == len(nexts):
            out[tuple(drawn[j] for j in nexts)] = prob
            return
        col = column(model, nexts[k], state, drawn)
        for b in np.flatnonzero(col):
            walk(k + 1, {**drawn, nexts[k]: int(b)}, prob * float(col[b]))

    walk(0, {}, 1.0)
    return out


def two_step_joint(model: BayesNetModel, state: State) -> Joint:
    """The Markov chain two steps on: sum over the first step's states of its probability
    times the next step from there."""
    dyn = [model.params.initial_of[j] for j in next_variables(model)]
    out: Joint = {}
    for bins1, w in step_joint(model, state).items():
        s1 = {**state, **dict(zip(dyn, bins1, strict=True))}
        for bins2, w2 in step_joint(model, s1).items():
            out[bins2] = out.get(bins2, 0.0) + w * w2
    return out


def observed_joint(
    model: BayesNetModel, bins: dict[str, npt.NDArray[np.int16]], t: int
) -> dict[tuple[int, ...], int]:
    """Counts of the sampled (t+1) bins at time t (TrackSet.bins, 1-based)."""
    labels = [model.labels[model.params.initial_of[j]] for j in next_variables(model)]
    cols = [bins[label][:, t].astype(np.int64) - 1 for label in labels]
    keys, counts = np.unique(np.stack(cols, axis=1), axis=0, return_counts=True)
    return {tuple(int(x) for x in k): int(c) for k, c in zip(keys, counts, strict=True)}


def compare(observed: dict[tuple[int, ...], int], expected: Joint) -> tuple[float, float]:
    """(chi-square p-value, total variation distance) of sampled counts against a joint."""
    cells = sorted(set(observed) | set(expected))
    obs = np.array([observed.get(c, 0) for c in cells], dtype=np.float64)
    exp = np.array([expected.get(c, 0.0) for c in cells])
    tv = 0.5 * float(np.abs(obs / obs.sum() - exp / exp.sum()).sum())
    return chi2_p(obs, exp), tv


def start_state(model: BayesNetModel, start: dict[str, float]) -> State:
    return {model.labels.index(k): int(bins_of(model, k, [v])[0]) for k, v in start.items()}
