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
  Zero counts: 0 equipped NMACs -> RR = 0 and the bootstrap degenerates, so the upper bound is
  the exact conditional one (Clopper-Pearson on the discordant pairs: with no NMAC in both,
  b ~ Binomial(b + c, RR / (1 + RR))); 0 unequipped NMACs -> RR undefined: null, with a reason.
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
from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats as sps  # type: ignore[import-untyped]

Z95 = float(sps.norm.ppf(0.975))
BASELINE = "none"
N_BOOT = 4000
BOOT_SEED = 20170101  # fixed: the same rows always give the same interval
PATH_PERCENTILES = (5, 50, 95)
WEIGHTED_P_METHOD = (
    "self-normalised weighted estimate; gamma interval (Fay-Feuer largest-weight correction on "
    "the linearised variance)"
)
WEIGHTED_RATIO_METHOD = "MOVER on the log scale from the two weighted gamma intervals"


def wilson_interval(successes: float, n: float, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion; (nan, nan) when n == 0."""
    if n <= 0:
        return (math.nan, math.nan)
    p = successes / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2.0 * n)) / denom
    half = z * math.sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n)) / denom
    lo = 0.0 if successes <= 0 else max(0.0, centre - half)  # exact ends, not round-off
    hi = 1.0 if successes >= n else min(1.0, centre + half)
    return (lo, hi)


def clopper_pearson_interval(successes: int, n: int, alpha: float = 0.05) -> tuple[float, float]:
    """Exact (Clopper-Pearson) interval for a binomial proportion; (nan, nan) when n == 0."""
    if n <= 0:
        return (math.nan, math.nan)
    ci = sps.binomtest(successes, n).proportion_ci(confidence_level=1.0 - alpha, method="exact")
    return (float(ci.low), float(ci.high))


def kish_effective_size(weights: np.ndarray) -> float:
    """Kish's effective sample size (sum w)^2 / sum w^2 (n when all weights are equal)."""
    w = np.asarray(weights, dtype=float)
    total_sq = float(np.sum(w * w))
    return float(w.sum() ** 2 / total_sq) if total_sq > 0 else 0.0


def weighted_proportion(y: np.ndarray, weights: np.ndarray) -> float:
    """The self-normalised estimate sum(w y) / sum(w); nan when there is no weight."""
    w = np.asarray(weights, dtype=float)
    total = float(w.sum())
    return float(np.sum(w * np.asarray(y, dtype=bool)) / total) if total > 0 else math.nan


def weighted_interval(
    y: np.ndarray, weights: np.ndarray, alpha: float = 0.05
) -> tuple[float, float]:
    """Gamma interval of the self-normalised weighted proportion (the module docstring):
    Fay & Feuer's largest-weight correction on the linearised variance; (nan, nan) when empty."""
    flags = np.asarray(y, dtype=bool)
    w = np.asarray(weights, dtype=float)
    n = flags.size
    total = float(w.sum())
    if n == 0 or total <= 0:
        return (math.nan, math.nan)
    u = w / total
    p = float(np.sum(u * flags))
    if p > 0.5:  # the rarer outcome's interval, reflected
        lo, hi = weighted_interval(~flags, w, alpha)
        return (1.0 - hi, 1.0 - lo)
    if n < 2:
        return (0.0, 1.0)
    var = float(np.sum(u * u * (flags - p) ** 2)) * n / (n - 1)
    heaviest = float(u.max())
    lo = 0.0 if p <= 0.0 else float(sps.gamma.ppf(alpha / 2, p * p / var, scale=var / p))
    mean_hi, var_hi = p + heaviest, var + heaviest * heaviest
    hi = float(sps.gamma.ppf(1 - alpha / 2, mean_hi * mean_hi / var_hi, scale=var_hi / mean_hi))
    return (lo, min(1.0, hi))


def weighted_ratio(
    y_eq: np.ndarray, y_base: np.ndarray, weights: np.ndarray, alpha: float = 0.05
) -> dict[str, Any]:
    """Ratio sum(w y_eq) / sum(w y_base) with the MOVER interval of the module docstring.

    Returns {"ratio", "ci95", "method", "note"} as paired_ratio does; None where undefined.
    """
    eq = np.asarray(y_eq, dtype=bool)
    base = np.asarray(y_base, dtype=bool)
    w = np.asarray(weights, dtype=float)
    out: dict[str, Any] = {"ratio": None, "ci95": None, "method": WEIGHTED_RATIO_METHOD,
                           "note": ""}
    if eq.size == 0:
        out["note"] = "no paired encounters"
        return out
    p_eq, p_base = weighted_proportion(eq, w), weighted_proportion(base, w)
    if not p_base > 0.0:
        out["note"] = "no unequipped events: the ratio is undefined"
        return out
    ratio = p_eq / p_base
    out["ratio"] = ratio
    if p_eq <= 0.0:
        # Bonferroni: each bound at 1 - alpha/2 holds with 1 - alpha/4 on its side.
        _, hi_eq = weighted_interval(eq, w, alpha / 2)
        lo_base, _ = weighted_interval(base, w, alpha / 2)
        out["ci95"] = [0.0, hi_eq / lo_base if lo_base > 0 else math.inf]
        out["method"] = "Bonferroni bound from the gamma intervals at 97.5 %"
        out["note"] = "no equipped events: ratio 0 with an upper bound"
        return out
    lo_eq, hi_eq = weighted_interval(eq, w, alpha)
    lo_base, hi_base = weighted_interval(base, w, alpha)
    log_ratio = math.log(ratio)
    lo = -math.inf
    if lo_eq > 0:
        lo = log_ratio - math.hypot(math.log(p_eq / lo_eq), math.log(hi_base / p_base))
    hi = math.inf
    if lo_base > 0:
        hi = log_ratio + math.hypot(math.log(hi_eq / p_eq), math.log(p_base / lo_base))
    out["ci95"] = [math.exp(lo) if lo > -math.inf else 0.0, math.exp(hi)]
    return out


def paired_ratio(
    y_eq: np.ndarray, y_base: np.ndarray, weights: np.ndarray | None = None
) -> dict[str, Any]:
    """Ratio sum(w y_eq) / sum(w y_base) over paired encounters with a 95 % interval.

    y_eq, y_base: 0/1 outcomes of the same encounters equipped and unequipped.
    Returns {"ratio", "ci95", "method", "note"}; None where undefined.
    """
    y_eq = np.asarray(y_eq, dtype=bool)
    y_base = np.asarray(y_base, dtype=bool)
    n = y_eq.size
    w = np.ones(n) if weights is None else np.asarray(weights, dtype=float)
    out: dict[str, Any] = {"ratio": None, "ci95": None, "method": "paired bootstrap", "note": ""}
    if n == 0:
        out["note"] = "no paired encounters"
        return out
    num = float(np.sum(w * y_eq))
    den = float(np.sum(w * y_base))
    if den == 0.0:
        out["note"] = "no unequipped events: the ratio is undefined"
        return out
    out["ratio"] = num / den
    if num == 0.0:
        # The bootstrap cannot move off zero: exact conditional bound on the discordant pairs.
        c = int(np.sum(y_base & ~y_eq))
        _, phi_hi = clopper_pearson_interval(0, c)
        upper = math.inf if phi_hi >= 1.0 else phi_hi / (1.0 - phi_hi)
        out["ci95"] = [0.0, upper]
        out["method"] = "exact conditional (Clopper-Pearson on discordant pairs)"
        out["note"] = "no equipped events: ratio 0 with an exact upper bound"
        return out
    rng = np.random.default_rng(BOOT_SEED)
    if weights is None:
        # Resampling encounters is a multinomial over the four paired cells.
        cells = np.array(
            [
                np.sum(y_eq & y_base),
                np.sum(y_eq & ~y_base),
                np.sum(~y_eq & y_base),
                np.sum(~y_eq & ~y_base),
            ],
            dtype=float,
        )
        draws = rng.multinomial(n, cells / n, size=N_BOOT)
        nums = (draws[:, 0] + draws[:, 1]).astype(float)
        dens = (draws[:, 0] + draws[:, 2]).astype(float)
    else:
        nums = np.empty(N_BOOT)
        dens = np.empty(N_BOOT)
        block = max(1, 2_000_000 // n)
        for start in range(0, N_BOOT, block):
            stop = min(N_BOOT, start + block)
            idx = rng.integers(0, n, size=(stop - start, n))
            nums[start:stop] = np.sum((w * y_eq)[idx], axis=1)
            dens[start:stop] = np.sum((w * y_base)[idx], axis=1)
    keep = (nums > 0) | (dens > 0)
    with np.errstate(divide="ignore"):
        ratios = np.where(dens > 0, nums / np.where(dens > 0, dens, 1.0), math.inf)[keep]
    lo, hi = np.percentile(ratios, [2.5, 97.5], method="inverted_cdf")
    out["ci95"] = [float(lo), float(hi)]
    return out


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


def _latency(rows: pd.DataFrame) -> dict[str, float | None]:
    """Planner latency over the runs: median of per-run p50, p99 of per-run p99, overall max."""

    def col(name: str) -> np.ndarray:
        if name not in rows:
            return np.empty(0)
        v: np.ndarray = pd.to_numeric(rows[name], errors="coerce").to_numpy(dtype=float)
        finite: np.ndarray = v[np.isfinite(v)]
        return finite

    p50, p99, mx = col("latency_p50_ms"), col("latency_p99_ms"), col("latency_max_ms")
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


def _equipage_summary(rows: pd.DataFrame, n_runs: int, weighted: bool) -> dict[str, Any]:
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
        "path_ratio": _percentiles(
            rows.get("path_ratio", pd.Series(dtype=float)), PATH_PERCENTILES
        ),
        "extra_path_m": _percentiles(
            rows.get("extra_path_m", pd.Series(dtype=float)), PATH_PERCENTILES
        ),
        "latency_ms": _latency(rows),
    }
    if weighted and n:
        w = rows["weight"].to_numpy(dtype=float)
        for metric, flags in (("nmac", nmac), ("lowc", lowc)):
            res[f"p_{metric}_weighted"] = weighted_proportion(flags, w)
            res[f"p_{metric}_weighted_ci95"] = list(weighted_interval(flags, w))
        res["n_effective"] = kish_effective_size(w)
    return res


def summarize(frame: pd.DataFrame, equipped: str = "local-level") -> dict[str, Any]:
    """summary.json's content from result rows (one row per encounter and equipage)."""
    key = _key_column(frame)
    status = frame["status"].astype(str) if "status" in frame else pd.Series("ok", frame.index)
    ok = status == "ok"
    equipages = sorted(frame["equipage"].astype(str).unique(), key=lambda e: (e != BASELINE, e))
    # Paired set: encounters flown "ok" under every equipage of the batch.
    ok_per_key = ok.groupby(frame[key]).agg(["all", "size"])
    complete = ok_per_key.index[ok_per_key["all"] & (ok_per_key["size"] == len(equipages))]
    analysed = frame[ok & frame[key].isin(complete)]
    weights = pd.to_numeric(frame["weight"], errors="coerce") if "weight" in frame else None
    weighted = weights is not None and bool(((weights - 1.0).abs() > 0).any())
    failed = frame[~ok]
    out: dict[str, Any] = {
        "n_encounters": int(frame[key].nunique()),
        "n_analysed": len(complete),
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
        },
    }
    for eq in equipages:
        rows = analysed[analysed["equipage"] == eq]
        n_runs = int((frame["equipage"] == eq).sum())
        out["equipages"][eq] = _equipage_summary(rows, n_runs, weighted)
    out.update(_paired(analysed, key, equipped, weighted))
    # One weight per encounter: Kish's size over the paired set (its count when unweighted).
    first = analysed.drop_duplicates(key)
    out["n_effective"] = (
        kish_effective_size(pd.to_numeric(first["weight"]).to_numpy(dtype=float))
        if weighted and len(first) else float(len(complete))
    )
    if weighted:
        out["methods"]["p_nmac_weighted_ci95"] = WEIGHTED_P_METHOD
        out["methods"]["risk_ratio_weighted_ci95"] = (
            WEIGHTED_RATIO_METHOD + "; Bonferroni bound at 97.5 % when no equipped event")
    from reports.compare import compare_equipages  # many equipages: each against none, pairs
    out["comparison"] = compare_equipages(analysed, key, paired_ratio, wilson_interval)
    out["wall_time_s"] = _percentiles(frame.get("wall_time_s", pd.Series(dtype=float)), (50, 95))
    result: dict[str, Any] = json_safe(out)
    return result


def _paired(analysed: pd.DataFrame, key: str, equipped: str, weighted: bool) -> dict[str, Any]:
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
        is_eq = eq == summary.get("equipped")
        ci = summary.get("risk_ratio_ci95") or [None, None]
        row["risk_ratio"] = summary.get("risk_ratio") if is_eq else None
        row["risk_ratio_lo95"] = ci[0] if is_eq else None
        row["risk_ratio_hi95"] = ci[1] if is_eq else None
        row["induced_nmac"] = summary.get("induced_nmac") if is_eq else None
        row["resolved_nmac"] = summary.get("resolved_nmac") if is_eq else None
        if summary.get("weighted"):
            row.update(_weighted_columns(summary, s, is_eq))
        rows.append(row)
    return pd.DataFrame(rows)


def _weighted_columns(summary: Mapping[str, Any], s: Mapping[str, Any],
                      is_eq: bool) -> dict[str, Any]:
    """summary.csv's importance-weighted columns (a weighted batch only)."""
    row: dict[str, Any] = {"n_effective": s.get("n_effective")}
    for metric in ("nmac", "lowc"):
        lo, hi = s.get(f"p_{metric}_weighted_ci95") or [None, None]
        row[f"p_{metric}_weighted"] = s.get(f"p_{metric}_weighted")
        row[f"p_{metric}_weighted_lo95"] = lo
        row[f"p_{metric}_weighted_hi95"] = hi
    for prefix in ("risk_ratio_weighted", "lowc_ratio_weighted"):
        lo, hi = (summary.get(f"{prefix}_ci95") or [None, None]) if is_eq else [None, None]
        row[prefix] = summary.get(prefix) if is_eq else None
        row[f"{prefix}_lo95"] = lo
        row[f"{prefix}_hi95"] = hi
    return row
