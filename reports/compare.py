"""Many equipages in one batch: each equipped equipage against the unequipped baseline, and
each pair of equipped equipages against each other, on the same encounters.

    comparison = compare_equipages(analysed, key, paired_ratio, wilson_interval)

`analysed` holds the rows that enter the analysis (encounters flown "ok" under every
equipage), `key` the encounter column. The ratio and interval methods are handed in by the
caller (reports.stats), so both modules state one method each and neither imports the other.
For an importance-weighted batch (the MIT LL model's proposal) the caller hands in its weighted
methods too (`Weighted`): each equipage against none then carries the weighted estimates beside
the sample's (p_nmac_weighted, nmac_ratio_weighted, ... with their _ci95), as summary.json's top
does for the batch's equipped equipage. The pairwise tests stay on the sample's encounters.

Against "none", per equipped equipage: P(NMAC), P(LoWC) with intervals, the NMAC and LoWC
ratios with paired intervals, induced / resolved counts, the paired extra path (flown minus
the unequipped path of the same encounter, in metres and in % of the nominal path) and the
paired time lost, over the encounters whose runs both completed their mission (the others'
path cost is censored: n_path_censored counts them), and planner latency (median of the
per-run p50, 99th percentile of the per-run p99).

Between two equipped equipages A and B, for NMAC and for LoWC: the discordant encounters
(b: event under A only, c: under B only), the paired difference P(A) - P(B) = (b - c) / n,
McNemar's exact test (two-sided binomial test of b against Binomial(b + c, 1/2),
scipy.stats.binomtest) and an exact conditional interval for the difference
pi (2 phi - 1): Clopper-Pearson on the discordant share pi = (b + c) / n and on A's share
phi = b / (b + c) of the discordant, Bonferroni-combined
(`reports.intervals.paired_difference_interval`), which keeps its coverage with no discordant
encounter (the interval is then [-pi_hi, pi_hi], not [0, 0]).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
import pandas as pd
from scipy import stats as sps  # type: ignore[import-untyped]

from reports.intervals import DIFFERENCE_METHOD, paired_difference_interval
from reports.rundir.schema import BASELINE

RatioFn = Callable[[np.ndarray, np.ndarray], dict[str, Any]]
IntervalFn = Callable[[float, float], tuple[float, float]]
METRICS = ("nmac", "lowc")


class Weighted(NamedTuple):
    """The weighted methods (reports.stats): P(event), its interval, the paired ratio."""

    proportion: Callable[[np.ndarray, np.ndarray], float]
    interval: Callable[[np.ndarray, np.ndarray], tuple[float, float]]
    ratio: Callable[[np.ndarray, np.ndarray, np.ndarray], dict[str, Any]]


def compare_equipages(
    analysed: pd.DataFrame,
    key: str,
    ratio: RatioFn,
    interval: IntervalFn,
    weighted: Weighted | None = None,
) -> dict[str, Any]:
    """{"against_none": {equipage: {...}}, "pairwise": [{...}], "methods": {...}};
    `weighted` for a weighted batch (its rows' `weight` column)."""
    by_eq = {
        str(eq): rows.set_index(key).sort_index()
        for eq, rows in analysed.groupby(analysed["equipage"].astype(str))
    }
    equipped = sorted(e for e in by_eq if e != BASELINE)
    out: dict[str, Any] = {
        "against_none": {},
        "pairwise": [],
        "methods": {
            "ratios": "the caller's paired ratio (reports.intervals.paired_ratio)",
            "pairwise": "McNemar's exact test on the discordant encounters "
            "(scipy.stats.binomtest, two-sided); difference interval "
            f"{DIFFERENCE_METHOD}",
        },
    }
    base = by_eq.get(BASELINE)
    for eq in equipped:
        rows = by_eq[eq]
        out["against_none"][eq] = _against(
            rows, base.loc[rows.index] if base is not None else None, ratio, interval, weighted
        )
    for a, b in itertools.combinations(equipped, 2):
        ra, rb = by_eq[a], by_eq[b]
        common = ra.index.intersection(rb.index)
        entry: dict[str, Any] = {"a": a, "b": b, "n": len(common)}
        for metric in METRICS:
            entry[metric] = mcnemar(_flag(ra.loc[common], metric), _flag(rb.loc[common], metric))
        out["pairwise"].append(entry)
    return out


def mcnemar(y_a: np.ndarray, y_b: np.ndarray) -> dict[str, Any]:
    """Paired comparison of two 0/1 outcomes on the same encounters (see the module)."""
    y_a, y_b = np.asarray(y_a, dtype=bool), np.asarray(y_b, dtype=bool)
    n = int(y_a.size)
    b, c = int(np.sum(y_a & ~y_b)), int(np.sum(~y_a & y_b))
    res: dict[str, Any] = {
        "n_a": int(y_a.sum()),
        "n_b": int(y_b.sum()),
        "a_only": b,
        "b_only": c,
        "difference": (b - c) / n if n else None,
        "difference_ci95": None,
        "difference_method": DIFFERENCE_METHOD,
        "p_value": None,
    }
    if n == 0:
        return res
    res["difference_ci95"] = list(paired_difference_interval(b, c, n))
    res["p_value"] = 1.0 if b + c == 0 else float(sps.binomtest(b, b + c, 0.5).pvalue)
    return res


def _against(
    rows: pd.DataFrame,
    base: pd.DataFrame | None,
    ratio: RatioFn,
    interval: IntervalFn,
    weighted: Weighted | None = None,
) -> dict[str, Any]:
    n = len(rows)
    res: dict[str, Any] = {"n": n}
    w = _num(rows, "weight") if weighted is not None else None  # one weight per encounter
    for metric in METRICS:
        y = _flag(rows, metric)
        k = int(y.sum())
        res[f"n_{metric}"] = k
        res[f"p_{metric}"] = k / n if n else None
        res[f"p_{metric}_ci95"] = list(interval(k, n))
        if weighted is not None and w is not None:
            res[f"p_{metric}_weighted"] = weighted.proportion(y, w)
            res[f"p_{metric}_weighted_ci95"] = list(weighted.interval(y, w))
        if base is None:
            continue
        y_base = _flag(base, metric)
        r = ratio(y, y_base)
        res[f"{metric}_ratio"] = r["ratio"]
        res[f"{metric}_ratio_ci95"] = r["ci95"]
        res[f"{metric}_ratio_method"] = r["method"]
        res[f"{metric}_ratio_note"] = r["note"]
        if weighted is not None and w is not None:
            rw = weighted.ratio(y, y_base, w)
            res[f"{metric}_ratio_weighted"] = rw["ratio"]
            res[f"{metric}_ratio_weighted_ci95"] = rw["ci95"]
            res[f"{metric}_ratio_weighted_note"] = rw["note"]
        res[f"induced_{metric}"] = int(np.sum(y & ~y_base))
        res[f"resolved_{metric}"] = int(np.sum(~y & y_base))
    if base is not None:
        # a run stopped at the time limit has no path (NaN): its pair is left out, counted
        res["n_path_censored"] = int(np.sum(_censored(rows) | _censored(base)))
        extra = _num(rows, "path_length_m") - _num(base, "path_length_m")
        nominal = _num(rows, "nominal_path_length_m")
        res["paired_extra_path_m"] = _spread(extra)
        res["paired_extra_path_pct"] = _spread(
            100.0 * extra / np.where(nominal > 0, nominal, np.nan)
        )
        res["paired_time_lost_s"] = _spread(_num(rows, "time_lost_s") - _num(base, "time_lost_s"))
    p50, p99 = _finite(_num(rows, "latency_p50_ms")), _finite(_num(rows, "latency_p99_ms"))
    res["latency_ms"] = {
        "p50": float(np.median(p50)) if p50.size else None,
        "p99": float(np.percentile(p99, 99)) if p99.size else None,
    }
    return res


def _spread(values: np.ndarray) -> dict[str, float | None]:
    v = _finite(values)
    if not v.size:
        return {"mean": None, "p50": None, "p95": None}
    return {"mean": float(v.mean()), "p50": float(np.median(v)), "p95": float(np.percentile(v, 95))}


def _num(rows: pd.DataFrame, name: str) -> np.ndarray:
    if name not in rows:
        return np.full(len(rows), math.nan)
    out: np.ndarray = pd.to_numeric(rows[name], errors="coerce").to_numpy(dtype=float)
    return out


def _finite(v: np.ndarray) -> np.ndarray:
    out: np.ndarray = v[np.isfinite(v)]
    return out


def _censored(rows: pd.DataFrame) -> np.ndarray:
    """Runs whose path cost is censored: mission_complete false (stopped at the time limit)."""
    if "mission_complete" not in rows:
        return np.zeros(len(rows), dtype=bool)
    out: np.ndarray = (
        (rows["mission_complete"].astype("boolean") == False)  # noqa: E712
        .fillna(False)
        .to_numpy(dtype=bool)
    )
    return out


def _flag(rows: pd.DataFrame, name: str) -> np.ndarray:
    if name not in rows:
        return np.zeros(len(rows), dtype=bool)
    out: np.ndarray = rows[name].astype("boolean").fillna(False).to_numpy(dtype=bool)
    return out
