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
* Importance weights (column ``weight``, where the encounter model gives them): when they are
  not all equal, self-normalised weighted estimates sum(w y) / sum(w), with a Wilson interval
  on Kish's effective sample size (sum w)^2 / sum w^2 (approximate), and a weighted risk ratio
  sum(w y_eq) / sum(w y_none) with a weighted paired bootstrap.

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
        n_eff = float(w.sum() ** 2 / np.sum(w * w))
        p_w = float(np.sum(w * nmac) / w.sum())
        res["p_nmac_weighted"] = p_w
        res["p_nmac_weighted_ci95"] = list(wilson_interval(p_w * n_eff, n_eff))
        res["n_effective"] = n_eff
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
            rw = paired_ratio(y_eq, y_base, w)
            res[f"{prefix}_weighted"] = rw["ratio"]
            res[f"{prefix}_weighted_ci95"] = rw["ci95"]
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
        rows.append(row)
    return pd.DataFrame(rows)
