"""The report's tables as DataFrames, from a batch's rows and its summary.

Every function takes the rows (`encounters.csv` / the parts) or summary.json's dict and returns a
DataFrame that a notebook can show as it is; the HTML report renders the same frames.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any, cast

import numpy as np
import pandas as pd

from reports.intervals import weighted_interval, wilson_interval
from reports.rundir.schema import BASELINE
from reports.stats import is_weighted

if TYPE_CHECKING:
    from reports.rundir.manifest import Manifest

DEFAULT_EQUIPPED = "local-level"  # reports.stats.summarize's default comparison
SCRIPTED = "scripted (no geometry)"
PERCENTILES = (5, 25, 50, 75, 95, 99)
# Approach angle at CPA, intruder course minus ownship course: 0 deg same direction (overtaking),
# +-180 deg head-on, +90 deg the intruder flies to the ownship's right.
APPROACH_BINS_DEG = (-180.0, -135.0, -90.0, -45.0, 0.0, 45.0, 90.0, 135.0, 180.0)


def ok_rows(frame: pd.DataFrame) -> pd.DataFrame:
    """The runs that finished (status "ok")."""
    return frame[frame["status"] == "ok"]


def analysed_rows(frame: pd.DataFrame) -> pd.DataFrame:
    """The rows summary.json's statistics use (reports.stats): the encounters whose runs are
    "ok" under every equipage of the batch, so that comparisons are paired."""
    if frame.empty:
        return frame
    key = "batch_index" if "batch_index" in frame else "encounter_id"
    ok = frame["status"].astype(str) == "ok"
    n_equipages = frame["equipage"].nunique()
    per_key = ok.groupby(frame[key]).agg(["all", "size"])
    complete = per_key.index[per_key["all"] & (per_key["size"] == n_equipages)]
    return frame[ok & frame[key].isin(complete)]


def equipped_name(frame: pd.DataFrame, summary: Mapping[str, Any] | None = None) -> str:
    """The equipage compared against the unequipped baseline: summary.json's "equipped" when
    the batch flew it, else "local-level" when flown, else the first other equipage flown."""
    names: list[str] = []
    if summary is not None:
        names += [str(k) for k in summary.get("equipages", {}) or {}]
    if "equipage" in frame:
        names += [str(v) for v in pd.unique(frame["equipage"])]
    others = [n for n in names if n != BASELINE]
    for preferred in (summary.get("equipped") if summary is not None else None, DEFAULT_EQUIPPED):
        if preferred in others:
            return str(preferred)
    return others[0] if others else DEFAULT_EQUIPPED


def equipped_names(frame: pd.DataFrame) -> list[str]:
    """Every equipage flown but the baseline: the batch's equipped one first, then the rest."""
    main = equipped_name(frame)
    others = (
        sorted({str(v) for v in pd.unique(frame["equipage"])} - {BASELINE, main})
        if "equipage" in frame
        else []
    )
    flown = "equipage" in frame and main in set(map(str, pd.unique(frame["equipage"])))
    return ([main] if flown else []) + others


def _flag(values: pd.Series) -> np.ndarray:
    """A bool column (nullable or not) as a numpy bool array, missing as False."""
    return np.asarray(values.astype("boolean").fillna(False), dtype=bool)


def _pair(value: Any) -> tuple[float, float]:
    if isinstance(value, Sequence) and not isinstance(value, str) and len(value) == 2:
        return (_num(value[0]), _num(value[1]))
    return (math.nan, math.nan)


def _num(value: Any) -> float:
    if value is None or isinstance(value, str):
        return math.nan
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def headline_figures(summary: Mapping[str, Any], equipped: str = "local-level") -> dict[str, Any]:
    """summary.json's headline figures, flat, keyed as the HTML headline table's rows."""
    eqs = summary.get("equipages", {}) or {}
    out: dict[str, Any] = {
        "n_encounters": _num(summary.get("n_encounters")),
        "n_analysed": _num(summary.get("n_analysed")),
        "failed": _num(summary.get("failed")),
        "failed_encounters": _num(summary.get("failed_encounters")),
    }
    for label, name in (("unequipped", BASELINE), ("equipped", equipped)):
        eq = eqs.get(name, {}) or {}
        low, high = _pair(eq.get("p_nmac_ci95"))
        out[f"p_nmac_{label}"] = _num(eq.get("p_nmac"))
        out[f"p_nmac_{label}_ci95_low"] = low
        out[f"p_nmac_{label}_ci95_high"] = high
        out[f"n_nmac_{label}"] = _num(eq.get("n_nmac"))
        low, high = _pair(eq.get("p_lowc_ci95"))
        out[f"p_lowc_{label}"] = _num(eq.get("p_lowc"))
        out[f"p_lowc_{label}_ci95_low"] = low
        out[f"p_lowc_{label}_ci95_high"] = high
        out[f"n_lowc_{label}"] = _num(eq.get("n_lowc"))
        for metric in ("nmac", "lowc"):
            if f"p_{metric}_weighted" in eq:
                low, high = _pair(eq.get(f"p_{metric}_weighted_ci95"))
                out[f"p_{metric}_weighted_{label}"] = _num(eq.get(f"p_{metric}_weighted"))
                out[f"p_{metric}_weighted_{label}_ci95_low"] = low
                out[f"p_{metric}_weighted_{label}_ci95_high"] = high
    if summary.get("weighted"):
        out["n_effective"] = _num(summary.get("n_effective"))
    for prefix in ("risk_ratio", "risk_ratio_weighted", "lowc_ratio", "lowc_ratio_weighted"):
        if prefix.endswith("_weighted") and prefix not in summary:
            continue
        low, high = _pair(summary.get(f"{prefix}_ci95"))
        out[prefix] = _num(summary.get(prefix))
        out[f"{prefix}_ci95_low"] = low
        out[f"{prefix}_ci95_high"] = high
    for count in ("induced_nmac", "resolved_nmac", "induced_lowc", "resolved_lowc"):
        out[count] = _num(summary.get(count))
    return out


# (key in headline_figures, label, has an interval)
HEADLINE_ROWS: tuple[tuple[str, str, bool], ...] = (
    ("n_encounters", "Encounters", False),
    ("n_analysed", "Encounters analysed (every run ok, paired)", False),
    ("p_nmac_unequipped", "P(NMAC) unequipped", True),
    ("n_nmac_unequipped", "NMACs unequipped", False),
    ("p_nmac_equipped", "P(NMAC) equipped", True),
    ("n_nmac_equipped", "NMACs equipped", False),
    ("p_lowc_unequipped", "P(LoWC) unequipped", True),
    ("n_lowc_unequipped", "Losses of well clear unequipped", False),
    ("p_lowc_equipped", "P(LoWC) equipped", True),
    ("n_lowc_equipped", "Losses of well clear equipped", False),
    ("p_nmac_weighted_unequipped", "P(NMAC) unequipped, importance-weighted", True),
    ("p_nmac_weighted_equipped", "P(NMAC) equipped, importance-weighted", True),
    ("p_lowc_weighted_unequipped", "P(LoWC) unequipped, importance-weighted", True),
    ("p_lowc_weighted_equipped", "P(LoWC) equipped, importance-weighted", True),
    ("risk_ratio", "NMAC ratio (equipped / unequipped)", True),
    ("risk_ratio_weighted", "NMAC ratio, importance-weighted", True),
    ("induced_nmac", "Induced NMACs (NMAC equipped only)", False),
    ("resolved_nmac", "Resolved NMACs (NMAC unequipped only)", False),
    ("lowc_ratio", "Loss-of-well-clear ratio (equipped / unequipped)", True),
    ("lowc_ratio_weighted", "Loss-of-well-clear ratio, importance-weighted", True),
    ("induced_lowc", "Induced losses of well clear (equipped only)", False),
    ("resolved_lowc", "Resolved losses of well clear (unequipped only)", False),
    ("failed", "Failed runs", False),
    ("failed_encounters", "Encounters with a failed run", False),
)


# A weighted batch (importance sampling): the estimates for the model's airspace first; the
# sample's own counts follow, named as such (they describe the proposal).
_SAMPLE = {
    "p_nmac_unequipped",
    "p_nmac_equipped",
    "p_lowc_unequipped",
    "p_lowc_equipped",
    "risk_ratio",
    "lowc_ratio",
}
HEADLINE_ROWS_WEIGHTED: tuple[tuple[str, str, bool], ...] = (
    ("n_encounters", "Encounters", False),
    ("n_analysed", "Encounters analysed (every run ok, paired)", False),
    ("n_effective", "Effective sample size (Kish, of the importance weights)", False),
    ("p_nmac_weighted_unequipped", "P(NMAC) unequipped, importance-weighted", True),
    ("p_nmac_weighted_equipped", "P(NMAC) equipped, importance-weighted", True),
    ("risk_ratio_weighted", "NMAC ratio, importance-weighted", True),
    ("p_lowc_weighted_unequipped", "P(LoWC) unequipped, importance-weighted", True),
    ("p_lowc_weighted_equipped", "P(LoWC) equipped, importance-weighted", True),
    ("lowc_ratio_weighted", "Loss-of-well-clear ratio, importance-weighted", True),
    *(
        (
            key,
            f"{label} in the sample (the proposal, not the airspace)" if key in _SAMPLE else label,
            has_ci,
        )
        for key, label, has_ci in HEADLINE_ROWS
        if key not in ("n_encounters", "n_analysed") and "weighted" not in key
    ),
)


def headline_table(summary: Mapping[str, Any], equipped: str = "local-level") -> pd.DataFrame:
    """The headline figures as rows (value, 95% interval), indexed by figure key; weighted
    figures first in a weighted batch."""
    figures = headline_figures(summary, equipped)
    records = []
    order = HEADLINE_ROWS_WEIGHTED if summary.get("weighted") else HEADLINE_ROWS
    for key, label, has_ci in order:
        if key not in figures:
            continue  # weighted rows only when the model gives weights
        low = figures.get(f"{key}_ci95_low", math.nan) if has_ci else math.nan
        high = figures.get(f"{key}_ci95_high", math.nan) if has_ci else math.nan
        records.append(
            {"key": key, "figure": label, "value": figures[key], "ci95_low": low, "ci95_high": high}
        )
    return pd.DataFrame.from_records(records).set_index("key")


PERCENTILE_COLUMNS = ["equipage", "quantity", "n", *(f"p{q}" for q in PERCENTILES), "mean", "max"]


def _percentile_record(equipage: object, quantity: str, column: pd.Series) -> dict[str, Any]:
    """One row of a percentile table: the column's finite numbers' percentiles, mean and max."""
    values = pd.to_numeric(column, errors="coerce").dropna().to_numpy(float)
    rec: dict[str, Any] = {"equipage": equipage, "quantity": quantity, "n": int(values.size)}
    for q in PERCENTILES:
        rec[f"p{q}"] = float(np.percentile(values, q)) if values.size else math.nan
    rec["mean"] = float(values.mean()) if values.size else math.nan
    rec["max"] = float(values.max()) if values.size else math.nan
    return rec


def _percentile_rows(
    frame: pd.DataFrame, columns: Sequence[str], censored: bool = False
) -> pd.DataFrame:
    """censored: a column counting each equipage's runs whose path cost is censored (stopped
    at the time limit, mission_complete false; left out of the percentiles)."""
    records = []
    for eq, group in analysed_rows(frame).groupby("equipage", sort=True):
        for col in columns:
            rec = _percentile_record(eq, col, group[col])
            if censored:
                rec["censored"] = int(_censored(group).sum())
            records.append(rec)
    return pd.DataFrame.from_records(
        records, columns=[*PERCENTILE_COLUMNS, *(["censored"] if censored else [])]
    )


def _censored(rows: pd.DataFrame) -> pd.Series:
    """Whether each run's path cost is censored (mission_complete false)."""
    if "mission_complete" not in rows:
        return pd.Series(False, index=rows.index)
    return (rows["mission_complete"].astype("boolean") == False).fillna(False)  # noqa: E712


def path_length_percentiles(frame: pd.DataFrame) -> pd.DataFrame:
    """Percentiles of flown/nominal path length and of the extra distance, per equipage, over
    the runs that completed their mission (the censored ones counted beside)."""
    return _percentile_rows(frame, ("path_ratio", "extra_path_m", "path_length_m"), True)


def paired_paths(frame: pd.DataFrame, equipped: str | None = None) -> pd.DataFrame:
    """The avoidance cost per encounter, paired: the equipped flown path against the same
    encounter's unequipped flown path (both "ok"), as a ratio and a difference (m)."""
    cols = [
        "encounter_id",
        "batch_index",
        "equipped_path_m",
        "unequipped_path_m",
        "path_ratio",
        "extra_path_m",
    ]
    rows = analysed_rows(frame)
    if rows.empty or "path_length_m" not in rows:
        return pd.DataFrame(columns=[*cols, "censored"])
    equipped = equipped or equipped_name(frame)
    key = "batch_index" if "batch_index" in rows else "encounter_id"
    length = pd.to_numeric(rows["path_length_m"], errors="coerce")
    rows = rows.assign(_m=length, _c=_censored(rows))
    eq = rows.loc[rows["equipage"] == equipped, [key, "encounter_id", "_m", "_c"]]
    base = rows.loc[rows["equipage"] == BASELINE, [key, "_m", "_c"]]
    both = eq.merge(base, on=key, how="inner", suffixes=("", "_base"), sort=True)
    out = pd.DataFrame(
        {
            "encounter_id": both["encounter_id"].astype(str).to_numpy(),
            "batch_index": both[key].to_numpy() if key == "batch_index" else math.nan,
            "equipped_path_m": both["_m"].to_numpy(float),
            "unequipped_path_m": both["_m_base"].to_numpy(float),
        }
    )
    out["path_ratio"] = out["equipped_path_m"] / out["unequipped_path_m"]
    out["extra_path_m"] = out["equipped_path_m"] - out["unequipped_path_m"]
    # either run stopped at the time limit: no path cost (NaN), censored
    out["censored"] = (both["_c"] | both["_c_base"]).to_numpy(bool)
    return out[[*cols, "censored"]].reset_index(drop=True)


def paired_path_percentiles(frame: pd.DataFrame, equipped: str | None = None) -> pd.DataFrame:
    """Percentiles over encounters of the paired avoidance cost (paired_paths), a row per
    quantity and equipped equipage (every one flown, or just `equipped`)."""
    records = []
    for eq in [equipped] if equipped else equipped_names(frame):
        paired = paired_paths(frame, eq)
        for col, label in (
            ("path_ratio", "equipped / unequipped flown path"),
            ("extra_path_m", "equipped - unequipped flown path (m)"),
        ):
            rec = _percentile_record(eq, label, paired[col])
            rec["censored"] = int(paired["censored"].sum())
            records.append(rec)
    return pd.DataFrame.from_records(records, columns=[*PERCENTILE_COLUMNS, "censored"])


def latency_percentiles(frame: pd.DataFrame) -> pd.DataFrame:
    """Distribution over runs of each run's median, p99 and worst planning-cycle time (ms), over
    the runs that planned (a run that never planned has no latency)."""
    rows = analysed_rows(frame)
    rows = rows[pd.to_numeric(rows["latency_max_ms"], errors="coerce").notna()]
    return _percentile_rows(rows, ("latency_p50_ms", "latency_p99_ms", "latency_max_ms"))


def latency_summary(summary: Mapping[str, Any]) -> pd.DataFrame:
    """summary.json's latency figures per equipage that planned: the median of the runs' median
    cycle, the 99th percentile of the runs' p99, and the worst cycle (ms); its planning cycles,
    those whose decision was not conflict-free (the logic flew its fallback) and the runs with
    one (empty for a batch stored before they were counted)."""
    records = []
    for eq, s in (summary.get("equipages") or {}).items():
        lat = s.get("latency_ms") or {}
        if all(lat.get(k) is None for k in ("p50", "p99", "max")):
            continue
        planning = s.get("planning") or {}
        records.append(
            {
                "equipage": eq,
                "p50_ms": _num(lat.get("p50")),
                "p99_ms": _num(lat.get("p99")),
                "max_ms": _num(lat.get("max")),
                "cycles": planning.get("cycles"),
                "not_conflict_free": planning.get("unresolved_cycles"),
                "runs_not_conflict_free": planning.get("runs_unresolved"),
            }
        )
    return pd.DataFrame.from_records(
        records,
        columns=[
            "equipage",
            "p50_ms",
            "p99_ms",
            "max_ms",
            "cycles",
            "not_conflict_free",
            "runs_not_conflict_free",
        ],
    )


def _approach_bin(deg: pd.Series) -> pd.Series:
    """Approach angle (intruder course minus ownship course at CPA, clockwise positive, wrapped
    to [-180, 180)) in 45 deg bins; scripted encounters (NaN) in a bin of their own."""
    wrapped = (pd.to_numeric(deg, errors="coerce") + 180.0) % 360.0 - 180.0
    edges = list(APPROACH_BINS_DEG)
    labels = [f"{a:+.0f} to {b:+.0f} deg" for a, b in zip(edges, edges[1:], strict=False)]
    cut = pd.cut(wrapped, bins=edges, labels=labels, right=False, include_lowest=True)
    cut = cut.cat.add_categories([SCRIPTED])
    return cut.fillna(SCRIPTED)


def risk_by_geometry(frame: pd.DataFrame) -> pd.DataFrame:
    """P(NMAC) per equipage by approach-angle bin, intruder class and vertical geometry.

    Weighted by the encounters' importance weights, with reports.intervals.weighted_interval's
    gamma interval; without weights (all 1) the Wilson interval on the counts.
    """
    rows = analysed_rows(frame).copy()
    cols = ["factor", "level", "equipage", "n", "n_nmac", "p_nmac", "ci95_low", "ci95_high"]
    if rows.empty:
        return pd.DataFrame(columns=cols)
    rows["approach angle"] = _approach_bin(rows["geom_approach_deg"])
    rows["intruder class"] = rows["intruder_class"].astype(str)
    rows["vertical geometry"] = rows["geom_vertical"].astype(str)
    given = rows["weight"] if "weight" in rows else pd.Series(1.0, index=rows.index)
    weight = pd.to_numeric(given, errors="coerce").fillna(1.0)
    rows["_w"] = weight
    weighted = is_weighted(weight)
    rows["_nmac"] = _flag(rows["nmac"])
    records = []
    for factor in ("approach angle", "intruder class", "vertical geometry"):
        for (level, eq), group in rows.groupby([factor, "equipage"], sort=True, observed=True):
            w = group["_w"].to_numpy(float)
            hit = group["_nmac"].to_numpy(bool)
            total = float(w.sum())
            p = float(w[hit].sum() / total) if total > 0 else math.nan
            if total > 0 and weighted:
                low, high = weighted_interval(hit, w)
            else:
                n_eff = total**2 / float((w**2).sum()) if total > 0 else 0.0
                low, high = wilson_interval(p * n_eff, n_eff) if total > 0 else (math.nan, math.nan)
            if not hit.any():
                low = 0.0  # the Wilson bound is 0 exactly; drop float noise
            records.append(
                {
                    "factor": factor,
                    "level": level,
                    "equipage": eq,
                    "n": int(len(group)),
                    "n_nmac": int(hit.sum()),
                    "p_nmac": p,
                    "ci95_low": low,
                    "ci95_high": high,
                }
            )
    return pd.DataFrame.from_records(records, columns=cols)


def risk_by_geometry_wide(
    geometry: pd.DataFrame, order: Sequence[str] | None = None
) -> pd.DataFrame:
    """risk_by_geometry's rows side by side: a row per factor level, per equipage its run count,
    NMAC count and P(NMAC) with its interval as text. The equipages: the baseline first, then
    in `order` (as the batch asked for them), then any other alphabetically."""
    if geometry.empty:
        return pd.DataFrame(columns=["factor", "level"])
    out = geometry[["factor", "level"]].drop_duplicates().reset_index(drop=True)
    asked = [e for e in (order or ()) if e != BASELINE]
    equipages = sorted(
        pd.unique(geometry["equipage"]),
        key=lambda e: (e != BASELINE, asked.index(e) if e in asked else len(asked), e),
    )
    for eq in equipages:
        sub = geometry[geometry["equipage"] == eq].set_index(["factor", "level"])
        keys = list(zip(out["factor"], out["level"], strict=True))
        picked = sub.reindex(keys)
        label = "unequipped" if eq == BASELINE else eq
        out[f"{label} n"] = picked["n"].to_numpy()
        out[f"{label} NMACs"] = picked["n_nmac"].to_numpy()
        out[f"{label} P(NMAC)"] = picked["p_nmac"].to_numpy()
        out[f"{label} 95% interval"] = [
            f"[{lo:.3g}, {hi:.3g}]" if pd.notna(lo) else "\u2013"
            for lo, hi in zip(picked["ci95_low"], picked["ci95_high"], strict=True)
        ]
    return out


def _index(row: Mapping[str, Any]) -> int | None:
    index = row.get("batch_index")
    return None if index is None or pd.isna(index) else int(index)


def rerun_command(manifest: Manifest | None, row: Mapping[str, Any]) -> str:
    """The command that re-runs one encounter of the batch alone, rows identical (the
    manifest's template filled with the row's batch index); "" when there is none."""
    index = _index(row)
    if manifest is None or index is None:
        return ""
    return manifest.rerun_command(index)


def run_file_command(manifest: Manifest | None, row: Mapping[str, Any]) -> str:
    """For a batch of encounter files: `wellclear run FILE` on the file encounter i came from
    (encounter i of the batch is files[i % len(files)]) with the row's run seed; "" for a
    sampled batch."""
    index = _index(row)
    seed = row.get("seed")
    if manifest is None or index is None or seed is None or pd.isna(seed):
        return ""
    return manifest.rerun_file_command(index, int(seed))


EXPORT_FORMATS = ("daa", "acmi")  # DAIDALUS, Tacview


def export_commands(
    manifest: Manifest | None, row: Mapping[str, Any], equipage: str, run_dir: str | None
) -> dict[str, str]:
    """{format: the command that writes the row's encounter flown under equipage from run_dir}
    for the report's formats (the manifest's export template filled in); {} when the manifest
    has no template (written before it had one) or run_dir is not known."""
    index = _index(row)
    if manifest is None or index is None or run_dir is None or not manifest.export:
        return {}
    eid = str(row["encounter_id"])
    return {f: manifest.export_command(run_dir, index, eid, equipage, f) for f in EXPORT_FORMATS}


def _slug(text: str) -> str:
    slug = "".join(c if c.isalnum() or c in "-_" else "-" for c in text).strip("-")
    return slug[:40] or "encounter"


def worst_encounters(
    frame: pd.DataFrame,
    manifest: Manifest | None = None,
    n: int = 10,
    equipped: str | None = None,
    run_dir: str | None = None,
) -> pd.DataFrame:
    """The equipped runs with NMACs first, then the smallest minimum horizontal separation.

    Each row carries the unequipped run's separation beside it and, given the run's manifest
    (`reports.load_run(...).manifest`), the commands that re-run it; given the run directory
    too, the commands that export its equipped flight (export_daa, export_acmi; "" without).
    """
    cols = [
        "encounter_id",
        "batch_index",
        "nmac",
        "min_horizontal_m",
        "vertical_at_min_m",
        "unequipped_nmac",
        "unequipped_min_horizontal_m",
        "intruder_class",
        "geom_approach_deg",
        "geom_vertical",
        "path_ratio",
        "command",
        "run_command",
        *(f"export_{f}" for f in EXPORT_FORMATS),
    ]
    equipped = equipped or equipped_name(frame)
    rows = ok_rows(frame)
    eq = rows[rows["equipage"] == equipped]
    if eq.empty:
        return pd.DataFrame(columns=cols)
    base = rows[rows["equipage"] == BASELINE].set_index("encounter_id")
    eq = eq.assign(_nm=~_flag(eq["nmac"]))
    eq = eq.sort_values(["_nm", "min_horizontal_m", "encounter_id"], kind="stable").head(n)
    records = []
    for _, row in eq.iterrows():
        eid = row["encounter_id"]
        b = base.loc[eid] if eid in base.index else None
        if isinstance(b, pd.DataFrame):
            b = b.iloc[0]
        exports = export_commands(
            manifest, cast("dict[str, Any]", row.to_dict()), equipped, run_dir
        )
        records.append(
            {
                **{f"export_{f}": exports.get(f, "") for f in EXPORT_FORMATS},
                "encounter_id": eid,
                "batch_index": row.get("batch_index"),
                "nmac": bool(_flag(pd.Series([row["nmac"]]))[0]),
                "min_horizontal_m": row["min_horizontal_m"],
                "vertical_at_min_m": row["vertical_at_min_m"],
                "unequipped_nmac": bool(_flag(pd.Series([b["nmac"]]))[0])
                if b is not None
                else None,
                "unequipped_min_horizontal_m": b["min_horizontal_m"] if b is not None else math.nan,
                "intruder_class": row.get("intruder_class"),
                "geom_approach_deg": row.get("geom_approach_deg"),
                "geom_vertical": row.get("geom_vertical"),
                "path_ratio": row.get("path_ratio"),
                "command": rerun_command(manifest, cast("dict[str, Any]", row.to_dict())),
                "run_command": run_file_command(manifest, cast("dict[str, Any]", row.to_dict())),
            }
        )
    return pd.DataFrame.from_records(records, columns=cols)


def failures_table(frame: pd.DataFrame) -> pd.DataFrame:
    """The runs that did not finish: which, how (status) and the error text."""
    cols = ["encounter_id", "batch_index", "equipage", "seed", "status", "error"]
    failed = frame[frame["status"] != "ok"]
    present = [c for c in cols if c in failed.columns]
    return failed[present].sort_values(["encounter_id", "equipage"]).reset_index(drop=True)
