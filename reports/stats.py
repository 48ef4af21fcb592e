"""Batch statistics: P(NMAC) per equipage, the paired risk ratio, path length and latency.

Methods (all intervals 95 %, two-sided):

* P(NMAC) and P(LoWC) per equipage: the **Wilson** score interval.
* Which rows count: a run counts when its status is "ok". With several equipages, the analysis
  is paired: only encounters flown "ok" under every equipage enter the probabilities and the
  ratios (so ``risk_ratio == p_nmac[equipped] / p_nmac[none]`` exactly); runs that failed are
  counted in ``failed`` and ``failed_by_status``.
* Risk ratio RR = P(NMAC | equipped) / P(NMAC | none): point estimate n_eq / n_none; interval
  from a **paired bootstrap over encounters** (4,000 resamples of whole encounters, i.e. of
  (unequipped, equipped) pairs, fixed seed, so deterministic; percentile interval; resamples
  with no NMAC at all (0/0) are dropped, resamples with no unequipped NMAC count as +inf).
  Few discordant pairs (fewer than DISCORDANT_EXACT encounters with the event under one
  equipage only): the bootstrap interval is too short (with none it is [1, 1]), so the
  **exact conditional** interval instead: of the m encounters with the event under either,
  a (under both) ~ Binomial(m, psi); given those, of the d discordant ones, b (equipped only)
  ~ Binomial(d, phi); RR = (psi + (1 - psi) phi) / (psi + (1 - psi)(1 - phi)); Clopper-Pearson
  intervals for psi and phi at 97.5 % each (Bonferroni: jointly at least 95 %) and RR at the
  corners of their box (`conditional_ratio_interval`). With d = 0, phi is anything in [0, 1].
  Zero counts: 0 equipped NMACs -> RR = 0 and the bootstrap degenerates, so the upper bound is
  the exact conditional one (Clopper-Pearson on the discordant pairs: with no NMAC in both,
  b ~ Binomial(b + c, RR / (1 + RR))); 0 unequipped NMACs -> RR undefined: null, with a reason.
  Resampling whole encounters only moves the four paired cells (NMAC under both, equipped
  only, unequipped only, neither), so the bootstrap draws the cells' multinomial from their
  counts (`paired_cells`): its state is four counts and the 4,000 resampled ratios, whatever
  the number of encounters. With weights given to `paired_ratio` (not used for the summary:
  a weighted batch's ratios are MOVER's below), the ratio is no function of the cell counts:
  then a **Poisson bootstrap** (`PoissonBootstrap`): each encounter enters each resample
  Poisson(1) times, drawn from its batch index alone, and only the resamples' sums are kept.
* Induced NMACs: NMAC equipped but not unequipped; resolved: NMAC unequipped but not equipped.
* Importance weights (column ``weight``): when they are not all 1 the batch is weighted and
  the summary adds, beside the sample counts, the estimates for the distribution the model
  stands for (the counts describe the proposal, not the airspace):

  - P(NMAC), P(LoWC): the self-normalised estimate p = sum(w y) / sum(w). Interval: a **gamma
    interval** in the manner of Fay & Feuer (1997, Stat. Med. 16:791): with u = w / sum(w),
    the lower bound is the alpha/2 quantile of the gamma distribution of mean p and variance
    V = n/(n-1) sum u^2 (y - p)^2 (the linearised variance of the self-normalised estimator,
    which counts the noise of the normaliser too), the upper bound the 1 - alpha/2 quantile
    of the gamma of mean p + u_max and variance V + u_max^2: one more event, as heavy as the
    heaviest encounter, that the batch could have missed. Above p = 0.5 the interval is that
    of the other outcome, reflected. It holds its coverage when no encounter can weigh more
    than the heaviest in the batch (true of defensive-mixture proposals, whose every draw
    outside the core carries the largest weight 1 / (1 - f)), including the case that matters
    most: a few events where the proposal is thin, each weighing tens of core events. Wilson
    on raw counts, Wilson on Kish's effective size, the delta method alone and the
    bootstrap do not (tests/reports/test_stats_weighted.py simulates them).
  - Ratios sum(w y_eq) / sum(w y_none): the **MOVER** interval on the log scale (Donner & Zou
    2012) from the two gamma intervals, treating the two estimates as independent, which is
    conservative when they are positively correlated as paired outcomes are; with no equipped
    event, [0, hi_eq / lo_none] from the two intervals at level 1 - alpha/2 (Bonferroni).
  - Kish's effective sample size (sum w)^2 / sum w^2 describes how uneven the weights are
    (``n_effective``; the analysed count when unweighted). It is not used for an interval.
``summarize(frame)`` returns a JSON-safe dict (NaN -> None) holding the ARCHITECTURE.md fields.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from reports.columns import Rows, rows_of
from reports.intervals import (
    BOOT_SEED,
    CONDITIONAL_METHOD,
    DISCORDANT_EXACT,
    N_BOOT,
    WEIGHTED_RATIO_METHOD,
    kish_effective_size,
    paired_ratio,
    weighted_interval,
    weighted_proportion,
    weighted_ratio,
    wilson_interval,
)
from reports.rundir.schema import BASELINE

PATH_PERCENTILES = (5, 50, 95)
WEIGHTED_P_METHOD = (
    "self-normalised weighted estimate; gamma interval (Fay-Feuer largest-weight correction on "
    "the linearised variance)"
)


def is_weighted(weights: pd.Series | None) -> bool:
    """Whether importance weights make a batch weighted: any weight not 1 (NaN is none)."""
    return weights is not None and bool(((weights - 1.0).abs() > 0).any())


def equipage_comparison(analysed: pd.DataFrame, key: str, weighted: bool) -> dict[str, Any]:
    """Every equipped equipage against none, and each pair (`reports.compare`), with this
    module's methods: the paired ratio, Wilson's interval, and the weighted ones when
    `weighted`."""
    from reports.compare import Weighted, compare_equipages  # compare imports nothing of stats

    methods = Weighted(weighted_proportion, weighted_interval, weighted_ratio)
    return compare_equipages(
        analysed, key, paired_ratio, wilson_interval, methods if weighted else None
    )


def _percentiles(values: pd.Series, qs: tuple[int, ...]) -> dict[str, float | None]:
    v = pd.to_numeric(values, errors="coerce").to_numpy(dtype=float)
    v = v[np.isfinite(v)]
    keys = [f"p{q}" for q in qs] + ["mean", "max"]
    if v.size == 0:
        return dict.fromkeys(keys)
    got = np.percentile(v, qs)
    res: dict[str, float | None] = {f"p{q}": float(x) for q, x in zip(qs, got, strict=True)}
    res["mean"] = float(np.mean(v))
    res["max"] = float(np.max(v))
    return res


def _finite(values: pd.Series) -> np.ndarray:
    v: np.ndarray = pd.to_numeric(values, errors="coerce").to_numpy(dtype=float)
    finite: np.ndarray = v[np.isfinite(v)]
    return finite


LATENCY_COLUMNS = ("latency_p50_ms", "latency_p99_ms", "latency_max_ms")


def _latency(p50: np.ndarray, p99: np.ndarray, mx: np.ndarray) -> dict[str, float | None]:
    """Planner latency over the runs: median of per-run p50, p99 of per-run p99, overall max."""
    return {
        "p50": float(np.median(p50)) if p50.size else None,
        "p99": float(np.percentile(p99, 99)) if p99.size else None,
        "max": float(np.max(mx)) if mx.size else None,
    }


def _flag(rows: pd.DataFrame, name: str) -> np.ndarray:
    if name not in rows:
        return np.zeros(len(rows), dtype=bool)
    values = rows[name].astype("boolean")
    if bool(values.isna().any()):
        # Only "ok" runs are analysed and they always have the flag: a gap is a bug upstream.
        raise ValueError(f"{name!r} is missing in {int(values.isna().sum())} analysed row(s)")
    flags: np.ndarray = values.to_numpy(dtype=bool)
    return flags


def _key_column(frame: pd.DataFrame) -> str:
    return "batch_index" if "batch_index" in frame else "encounter_id"


def _equipage_summary(
    rows: pd.DataFrame, n_runs: int, weighted: bool, spread: Mapping[str, Any]
) -> dict[str, Any]:
    """One equipage's counts and probabilities from its analysed rows (flags and weights);
    spread: its path and latency figures, computed a column at a time (`_spreads`)."""
    n = len(rows)
    nmac = _flag(rows, "nmac")
    lowc = _flag(rows, "lowc")
    k, k_lowc = int(nmac.sum()), int(lowc.sum())
    res: dict[str, Any] = {
        "n_runs": n_runs,
        "n_analysed": n,
        "n_failed": n_runs - n,
        "n_nmac": k,
        "p_nmac": k / n if n else None,
        "p_nmac_ci95": list(wilson_interval(k, n)),
        "n_lowc": k_lowc,
        "p_lowc": k_lowc / n if n else None,
        "p_lowc_ci95": list(wilson_interval(k_lowc, n)),
        "path_ratio": spread["path_ratio"],
        "extra_path_m": spread["extra_path_m"],
        "n_path_censored": spread["n_path_censored"],
        "latency_ms": spread["latency_ms"],
        "planning": spread["planning"],
    }
    if weighted and n:
        w = rows["weight"].to_numpy(dtype=float)
        for metric, flags in (("nmac", nmac), ("lowc", lowc)):
            res[f"p_{metric}_weighted"] = weighted_proportion(flags, w)
            res[f"p_{metric}_weighted_ci95"] = list(weighted_interval(flags, w))
        res["n_effective"] = kish_effective_size(w)
    return res


# Read with the flags: what the counts, the pairing and the weighted figures need.
FLAG_COLUMNS = ("nmac", "lowc", "weight")
# What reports.compare reads of the analysed rows, beside the flags.
COMPARE_COLUMNS = (
    "path_length_m",
    "nominal_path_length_m",
    "time_lost_s",
    "latency_p50_ms",
    "latency_p99_ms",
    "mission_complete",
)


def analysed_mask(keys: pd.DataFrame) -> np.ndarray:
    """Which rows the statistics use: runs "ok" of the encounters flown "ok" under every
    equipage of the batch (the paired set), from the keys (key column, equipage, status)."""
    if keys.empty:
        return np.zeros(0, dtype=bool)
    key = _key_column(keys)
    status = keys["status"].astype(str) if "status" in keys else pd.Series("ok", keys.index)
    ok = status == "ok"
    n_equipages = keys["equipage"].astype(str).nunique()
    per_key = ok.groupby(keys[key]).agg(["all", "size"])
    complete = per_key.index[per_key["all"] & (per_key["size"] == n_equipages)]
    mask: np.ndarray = (ok & keys[key].isin(complete)).to_numpy(dtype=bool)
    return mask


def _counts(values: pd.Series | None, picked: np.ndarray) -> np.ndarray:
    """A count column's values of the picked rows (missing as 0)."""
    if values is None:
        return np.zeros(int(picked.sum()), dtype=np.int64)
    counts: np.ndarray = (
        pd.to_numeric(values[picked], errors="coerce").fillna(0).to_numpy(dtype=np.int64)
    )
    return counts


def _spreads(
    rows: Rows, mask: np.ndarray, equipage: np.ndarray, equipages: list[str]
) -> dict[str, dict[str, Any]]:
    """Per equipage, the path percentiles and the latency figures over its analysed runs,
    each read as one column of the rows (only that column is held at a time)."""
    out: dict[str, dict[str, Any]] = {eq: {} for eq in equipages}
    for col in ("path_ratio", "extra_path_m"):
        values = _column(rows, col)
        for eq in equipages:
            picked = mask & (equipage == eq)
            out[eq][col] = _percentiles(
                values[picked] if values is not None else pd.Series(dtype=float), PATH_PERCENTILES
            )
    # runs stopped at the time limit: their path cost is NaN (censored), counted here
    complete = _column(rows, "mission_complete")
    censored = (
        np.zeros(len(equipage), dtype=bool)
        if complete is None
        else (complete.astype("boolean") == False).fillna(False).to_numpy(bool)  # noqa: E712
    )
    for eq in equipages:
        out[eq]["n_path_censored"] = int(np.sum(mask & (equipage == eq) & censored))
    # planning cycles, and those whose decision was not conflict-free (the logic's fallback)
    cycles, unresolved = _column(rows, "planner_cycles"), _column(rows, "unresolved_cycles")
    for eq in equipages:
        picked = mask & (equipage == eq)
        c = _counts(cycles, picked)
        u = _counts(unresolved, picked)
        out[eq]["planning"] = (
            {
                "cycles": int(c.sum()),
                "unresolved_cycles": int(u.sum()),
                "runs_unresolved": int(np.sum(u > 0)),
            }
            if unresolved is not None
            else None
        )
    latency: dict[str, list[np.ndarray]] = {eq: [] for eq in equipages}
    for col in LATENCY_COLUMNS:
        values = _column(rows, col)
        for eq in equipages:
            picked = mask & (equipage == eq)
            latency[eq].append(_finite(values[picked]) if values is not None else np.empty(0))
    for eq in equipages:
        out[eq]["latency_ms"] = _latency(*latency[eq])
    return out


def _column(rows: Rows, name: str) -> pd.Series | None:
    """One column of the rows (None when they have none such), reset to positions."""
    got = rows.frame([name])
    return got[name].reset_index(drop=True) if name in got else None


DEFAULT_EQUIPPED = "local-level"


def ordered_equipages(flown: set[str], order: Sequence[str] | None = None) -> list[str]:
    """The baseline first, then the equipages in the order asked for (`order`), then any
    other flown, alphabetically."""
    asked = [e for e in (order or ()) if e in flown and e != BASELINE]
    rest = sorted(flown - set(asked) - {BASELINE})
    return ([BASELINE] if BASELINE in flown else []) + list(dict.fromkeys(asked)) + rest


def choose_equipped(equipages: Sequence[str], equipped: str | None = None) -> str | None:
    """The equipage compared at summary.json's top: `equipped` when flown, else local-level
    when flown, else the first equipped one; None when every run flew unequipped."""
    others = [e for e in equipages if e != BASELINE]
    for preferred in (equipped, DEFAULT_EQUIPPED):
        if preferred in others:
            return preferred
    return others[0] if others else None


def summarize(
    frame: pd.DataFrame | Rows,
    equipped: str | None = DEFAULT_EQUIPPED,
    order: Sequence[str] | None = None,
    sampled: bool = True,
) -> dict[str, Any]:
    """summary.json's content from result rows (one row per encounter and equipage): a
    DataFrame, or a run directory's parts (`reports.columns.PartScan`) read a few columns at a
    time: the flags, then each percentile's column alone. order: the equipages as asked for
    (the batch's --equipage), the order summary.json lists them in after the baseline;
    equipped: the one compared at the top (`choose_equipped`; null with no equipped run);
    sampled: False for a batch of chosen encounter files (its figures are counts, no
    population: the report gives no intervals)."""
    rows = rows_of(frame)
    flags = rows.frame(FLAG_COLUMNS).reset_index(drop=True)
    key = _key_column(flags)
    status = flags["status"].astype(str) if "status" in flags else pd.Series("ok", flags.index)
    ok = status == "ok"
    equipage = flags["equipage"].astype(str).to_numpy()
    equipages = ordered_equipages(set(equipage), order)
    equipped = choose_equipped(equipages, equipped)
    mask = analysed_mask(flags)
    analysed = flags[mask]
    weights = pd.to_numeric(flags["weight"], errors="coerce") if "weight" in flags else None
    weighted = is_weighted(weights)
    failed = flags[~ok]
    out: dict[str, Any] = {
        "n_encounters": int(flags[key].nunique()),
        "n_analysed": int(analysed[key].nunique()),
        "baseline": BASELINE,
        "equipped": equipped,
        "equipages": {},
        "failed": len(failed),
        "failed_encounters": int(failed[key].nunique()),
        "failed_by_status": {str(s): int(c) for s, c in failed["status"].value_counts().items()},
        "weighted": weighted,
        "methods": {
            "p_nmac_ci95": "Wilson score interval",
            "risk_ratio_ci95": (
                f"paired bootstrap over encounters ({N_BOOT} resamples, seed {BOOT_SEED}, "
                "percentile); exact conditional Clopper-Pearson bound when no equipped NMAC"
            ),
            "few_discordant": (
                f"with fewer than {DISCORDANT_EXACT} discordant encounters, a ratio's interval "
                "is the exact conditional one ("
                + CONDITIONAL_METHOD.removeprefix("exact conditional: ")
                + ")"
            ),
        },
    }
    spreads = _spreads(rows, mask, equipage, equipages)
    for eq in equipages:
        eq_rows = analysed[equipage[mask] == eq]
        n_runs = int((equipage == eq).sum())
        out["equipages"][eq] = _equipage_summary(eq_rows, n_runs, weighted, spreads[eq])
    out.update(_paired(analysed, key, equipped, weighted))
    # One weight per encounter: Kish's size over the paired set (its count when unweighted).
    first = analysed.drop_duplicates(key)
    out["n_effective"] = (
        kish_effective_size(pd.to_numeric(first["weight"]).to_numpy(dtype=float))
        if weighted and len(first)
        else float(out["n_analysed"])
    )
    if weighted:
        out["methods"]["p_nmac_weighted_ci95"] = WEIGHTED_P_METHOD
        out["methods"]["risk_ratio_weighted_ci95"] = (
            WEIGHTED_RATIO_METHOD + "; Bonferroni bound at 97.5 % when no equipped event"
        )
    compared = rows.frame([*FLAG_COLUMNS, *COMPARE_COLUMNS]).reset_index(drop=True)[mask]
    out["comparison"] = equipage_comparison(compared, key, weighted)
    del compared
    out["sampled"] = sampled
    out["drawn_geometry"] = _drawn_geometry(rows)
    wall = _column(rows, "wall_time_s")
    out["wall_time_s"] = _percentiles(
        wall if wall is not None else pd.Series(dtype=float), (50, 95)
    )
    result: dict[str, Any] = json_safe(out)
    return result


def _drawn_geometry(rows: Rows) -> dict[str, list[float]]:
    """The nominal miss distances the batch drew, [least, most] m, over every row: what the
    report's conditions box states."""
    out: dict[str, list[float]] = {}
    for key in ("hmd_m", "vmd_m"):
        values = _column(rows, f"geom_{key}")
        v = _finite(values) if values is not None else np.empty(0)
        if v.size:
            out[key] = [float(v.min()), float(v.max())]
    return out


def _paired(
    analysed: pd.DataFrame, key: str, equipped: str | None, weighted: bool
) -> dict[str, Any]:
    empty: dict[str, Any] = {
        "risk_ratio": None,
        "risk_ratio_ci95": None,
        "risk_ratio_note": "",
        "induced_nmac": None,
        "resolved_nmac": None,
        "both_nmac": None,
        "lowc_ratio": None,
        "lowc_ratio_ci95": None,
        "induced_lowc": None,
        "resolved_lowc": None,
    }
    if equipped is None:
        empty["risk_ratio_note"] = "no equipped equipage flown: every run flew unequipped"
        return empty
    eq_rows = analysed[analysed["equipage"] == equipped].set_index(key).sort_index()
    base_rows = analysed[analysed["equipage"] == BASELINE].set_index(key).sort_index()
    if eq_rows.empty or base_rows.empty:
        empty["risk_ratio_note"] = f"needs both equipages {BASELINE!r} and {equipped!r}"
        return empty
    base_rows = base_rows.loc[eq_rows.index]
    w = base_rows["weight"].to_numpy(dtype=float) if weighted else None
    res = dict(empty)
    for metric, prefix in (("nmac", "risk_ratio"), ("lowc", "lowc_ratio")):
        y_eq, y_base = _flag(eq_rows, metric), _flag(base_rows, metric)
        r = paired_ratio(y_eq, y_base)
        res[prefix] = r["ratio"]
        res[f"{prefix}_ci95"] = r["ci95"]
        res[f"{prefix}_method"] = r["method"]
        res[f"{prefix}_note"] = r["note"]
        name = "nmac" if metric == "nmac" else "lowc"
        res[f"induced_{name}"] = int(np.sum(y_eq & ~y_base))
        res[f"resolved_{name}"] = int(np.sum(~y_eq & y_base))
        res[f"both_{name}"] = int(np.sum(y_eq & y_base))
        if w is not None:
            rw = weighted_ratio(y_eq, y_base, w)
            res[f"{prefix}_weighted"] = rw["ratio"]
            res[f"{prefix}_weighted_ci95"] = rw["ci95"]
            res[f"{prefix}_weighted_method"] = rw["method"]
            res[f"{prefix}_weighted_note"] = rw["note"]
    return res


def json_safe(value: Any) -> Any:
    """NaN and infinities -> None, numpy scalars -> Python, tuples -> lists (recursively)."""
    if isinstance(value, Mapping):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def summary_table(summary: Mapping[str, Any]) -> pd.DataFrame:
    """summary.csv: one row per equipage, the headline figures (ratios on the equipped row)."""
    rows = []
    for eq, s in summary["equipages"].items():
        lo, hi = s["p_nmac_ci95"]
        row = {
            "equipage": eq,
            "n_runs": s["n_runs"],
            "n_analysed": s["n_analysed"],
            "n_failed": s["n_failed"],
            "n_nmac": s["n_nmac"],
            "p_nmac": s["p_nmac"],
            "p_nmac_lo95": lo,
            "p_nmac_hi95": hi,
            "n_lowc": s["n_lowc"],
            "p_lowc": s["p_lowc"],
            "path_ratio_p50": s["path_ratio"]["p50"],
            "path_ratio_p95": s["path_ratio"]["p95"],
            "latency_p50_ms": s["latency_ms"]["p50"],
            "latency_p99_ms": s["latency_ms"]["p99"],
        }
        paired = against_baseline(summary, eq)
        ci = paired.get("risk_ratio_ci95") or [None, None]
        row["risk_ratio"] = paired.get("risk_ratio")
        row["risk_ratio_lo95"] = ci[0]
        row["risk_ratio_hi95"] = ci[1]
        row["induced_nmac"] = paired.get("induced_nmac")
        row["resolved_nmac"] = paired.get("resolved_nmac")
        if summary.get("weighted"):
            row.update(_weighted_columns(paired, s))
        rows.append(row)
    return pd.DataFrame(rows)


# summary.json's names of the paired figures at its top, and comparison/against_none's.
PAIRED_NAMES = {"risk_ratio": "nmac_ratio", "lowc_ratio": "lowc_ratio"}
PAIRED_COUNTS = ("induced_nmac", "resolved_nmac", "induced_lowc", "resolved_lowc")


def against_baseline(summary: Mapping[str, Any], equipage: str) -> dict[str, Any]:
    """An equipage's paired figures against the baseline, named as summary.json's top names
    the batch's equipped one's (risk_ratio, lowc_ratio, their _ci95, _weighted, induced_nmac,
    ...): from the top for it, from comparison/against_none for the others; {} for the
    baseline."""
    if equipage == BASELINE:
        return {}
    if equipage == summary.get("equipped"):
        return dict(summary)
    against = (summary.get("comparison") or {}).get("against_none") or {}
    c = against.get(equipage) or {}
    out: dict[str, Any] = {k: c.get(k) for k in PAIRED_COUNTS}
    for top, name in PAIRED_NAMES.items():
        for tail in ("", "_ci95", "_method", "_note", "_weighted", "_weighted_ci95"):
            if f"{name}{tail}" in c:
                out[f"{top}{tail}"] = c[f"{name}{tail}"]
    return out


def _weighted_columns(paired: Mapping[str, Any], s: Mapping[str, Any]) -> dict[str, Any]:
    """summary.csv's importance-weighted columns (a weighted batch only)."""
    row: dict[str, Any] = {"n_effective": s.get("n_effective")}
    for metric in ("nmac", "lowc"):
        lo, hi = s.get(f"p_{metric}_weighted_ci95") or [None, None]
        row[f"p_{metric}_weighted"] = s.get(f"p_{metric}_weighted")
        row[f"p_{metric}_weighted_lo95"] = lo
        row[f"p_{metric}_weighted_hi95"] = hi
    for prefix in ("risk_ratio_weighted", "lowc_ratio_weighted"):
        lo, hi = paired.get(f"{prefix}_ci95") or [None, None]
        row[prefix] = paired.get(prefix)
        row[f"{prefix}_lo95"] = lo
        row[f"{prefix}_hi95"] = hi
    return row
