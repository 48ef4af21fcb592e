"""A sweep's report: OUT/sweep.csv and OUT/sweep.html from the points' run directories.

    build_sweep_report(out)      # writes both; returns sweep.html
    table = sweep_table(out)     # the rows, as sweep.csv holds them

One row per grid point and equipped equipage, on the encounters flown "ok" under every
equipage of the point (as summary.json's statistics):

* the NMAC and LoWC ratios against the unequipped runs of the same encounters, with their
  paired intervals: `reports.stats.equipage_comparison` (reports.compare with the summary's
  methods), the figures of the point's summary.json ``comparison``;
* the paired extra path: per encounter, the equipped flown path minus the unequipped flown path
  (metres, and % of the nominal path); its median with a distribution-free 95 % interval from
  the order statistics (`median_interval`);
* the Pareto front: a row is on it when no other row has a LoWC ratio, an NMAC ratio and a
  median extra path (%) each at most its own and one of them lower (point estimates; a row
  whose ratio is undefined, no unequipped event, is on no front).

An importance-weighted sweep (the MIT LL model's proposal: weights not all 1) adds the weighted
ratios (`*_ratio_weighted`, the summary's weighted methods) beside the sample's; they estimate
the model's airspace, so they are the front's objectives, the figure's and the page's ratios.
"""

from __future__ import annotations

import datetime as dt
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from scipy import stats as sps  # type: ignore[import-untyped]

from reports import conditions, html
from reports.figures import COLOURS
from reports.rundir.files import MANIFEST, write_atomic
from reports.rundir.manifest import read_manifest
from reports.rundir.scan import PartScan
from reports.rundir.schema import BASELINE
from reports.rundir.sweepdir import read_sweep
from reports.stats import COMPARE_COLUMNS, FLAG_COLUMNS, equipage_comparison, is_weighted
from reports.tables import analysed_rows

OBJECTIVES = ("lowc_ratio", "nmac_ratio", "extra_path_pct_p50")
WEIGHTED_OBJECTIVES = ("lowc_ratio_weighted", "nmac_ratio_weighted", "extra_path_pct_p50")
# What a point's row reads beside the keys: compare_equipages' columns (paired_extra_path's
# among them).
POINT_COLUMNS = (*FLAG_COLUMNS, *COMPARE_COLUMNS)


def median_interval(
    values: Sequence[float] | np.ndarray, alpha: float = 0.05
) -> tuple[float, float]:
    """A distribution-free interval of the median: the order statistics x_(l) and x_(n+1-l),
    l the largest rank with P(B <= l - 1) < alpha / 2, B ~ Binomial(n, 1/2), so that it covers
    the median with probability at least 1 - alpha; (nan, nan) when n is too small for that
    (n < 6 at 95 %). NaN values are left out."""
    x = np.sort(np.asarray(values, dtype=float))
    x = x[np.isfinite(x)]
    n = x.size
    if n == 0:
        return (math.nan, math.nan)
    # ppf: the least k with P(B <= k) >= alpha / 2, so P(B <= k - 1) < alpha / 2: l = k
    l_rank = int(sps.binom.ppf(alpha / 2, n, 0.5))
    if l_rank < 1:
        return (math.nan, math.nan)
    return (float(x[l_rank - 1]), float(x[n - l_rank]))


def pareto_front(objectives: np.ndarray) -> np.ndarray:
    """Which rows of an (k, m) array no other row dominates (every objective lower is better;
    a row with a NaN is on no front and dominates none)."""
    values = np.asarray(objectives, dtype=float)
    finite = np.all(np.isfinite(values), axis=1)
    front: np.ndarray = finite.copy()
    for i in np.flatnonzero(finite):
        others = values[finite]
        beaten = np.all(others <= values[i], axis=1) & np.any(others < values[i], axis=1)
        front[i] = not bool(beaten.any())
    return front


def paired_extra_path(
    analysed: pd.DataFrame, equipage: str, key: str = "batch_index"
) -> tuple[np.ndarray, np.ndarray]:
    """Per analysed encounter, equipped flown path minus the unequipped flown path: in metres
    and in % of the nominal path (as reports.compare's paired_extra_path)."""

    def by_key(eq: str) -> pd.DataFrame:
        rows = analysed[analysed["equipage"].astype(str) == eq]
        return rows.set_index(key).sort_index()

    rows, base = by_key(equipage), by_key(BASELINE)
    base = base.loc[rows.index]
    length = pd.to_numeric(rows["path_length_m"], errors="coerce").to_numpy(dtype=float)
    base_length = pd.to_numeric(base["path_length_m"], errors="coerce").to_numpy(dtype=float)
    nominal = pd.to_numeric(rows["nominal_path_length_m"], errors="coerce").to_numpy(dtype=float)
    extra = length - base_length
    pct = 100.0 * extra / np.where(nominal > 0, nominal, np.nan)
    return extra, pct


def _pair(value: Any) -> tuple[Any, Any]:
    return (
        (value[0], value[1])
        if isinstance(value, list | tuple) and len(value) == 2
        else (None, None)
    )


def point_rows(run_dir: Path, name: str, settings: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The table's rows of one point: one per equipped equipage. Only the keys and
    POINT_COLUMNS of its parts are read (`PartScan`)."""
    analysed = analysed_rows(PartScan(run_dir).frame(POINT_COLUMNS))
    out: list[dict[str, Any]] = []
    if analysed.empty:
        return out
    weighted = is_weighted(pd.to_numeric(analysed["weight"], errors="coerce"))
    against = equipage_comparison(analysed, "batch_index", weighted)["against_none"]
    for eq, c in against.items():
        extra, pct = paired_extra_path(analysed, eq)
        row: dict[str, Any] = {"point": name, **settings, "equipage": eq, "n_analysed": c["n"]}
        for metric in ("nmac", "lowc"):
            lo, hi = _pair(c.get(f"{metric}_ratio_ci95"))
            row.update(
                {
                    f"n_{metric}": c[f"n_{metric}"],
                    f"{metric}_ratio": c.get(f"{metric}_ratio"),
                    f"{metric}_ratio_lo95": lo,
                    f"{metric}_ratio_hi95": hi,
                    f"induced_{metric}": c.get(f"induced_{metric}"),
                }
            )
            if weighted:
                lo, hi = _pair(c.get(f"{metric}_ratio_weighted_ci95"))
                row.update(
                    {
                        f"{metric}_ratio_weighted": c.get(f"{metric}_ratio_weighted"),
                        f"{metric}_ratio_weighted_lo95": lo,
                        f"{metric}_ratio_weighted_hi95": hi,
                    }
                )
        for name_, values in (("extra_path_m", extra), ("extra_path_pct", pct)):
            finite = values[np.isfinite(values)]
            lo, hi = median_interval(finite)
            row[f"{name_}_p50"] = float(np.median(finite)) if finite.size else math.nan
            row[f"{name_}_p50_lo95"], row[f"{name_}_p50_hi95"] = lo, hi
        row["n_path_censored"] = c.get("n_path_censored")  # left out of the extra path
        row["latency_p50_ms"] = c["latency_ms"]["p50"]
        row["latency_p99_ms"] = c["latency_ms"]["p99"]
        row["run_dir"] = name
        out.append(row)
    return out


def sweep_table(out: str | Path) -> pd.DataFrame:
    """sweep.csv: a row per point and equipped equipage, the Pareto front marked (`pareto`);
    points whose run directory holds no rows yet are left out."""
    root = Path(out)
    sweep = read_sweep(root)
    rows: list[dict[str, Any]] = []
    for point in sweep.get("points", []):
        run_dir = root / str(point["run_dir"])
        if (run_dir / MANIFEST).is_file():
            rows += point_rows(run_dir, str(point["name"]), point.get("settings", {}))
    table = pd.DataFrame(rows)
    if table.empty:
        return table
    for col in objectives(table):
        table[col] = pd.to_numeric(table[col], errors="coerce")
    front = pareto_front(table[list(objectives(table))].to_numpy(dtype=float))
    table.insert(list(table.columns).index("run_dir"), "pareto", front)
    return table


def objectives(table: pd.DataFrame) -> tuple[str, str, str]:
    """The front's objectives: the weighted ratios when the sweep is weighted."""
    return WEIGHTED_OBJECTIVES if "lowc_ratio_weighted" in table else OBJECTIVES


def _errors(table: pd.DataFrame, col: str) -> np.ndarray:
    """Error bar lengths (below, above) of a column from its _lo95 and _hi95 columns."""
    lo_col, hi_col = (f"{col}_lo95", f"{col}_hi95")
    mid = table[col].to_numpy(dtype=float)
    lo = pd.to_numeric(table[lo_col], errors="coerce").to_numpy(dtype=float)
    hi = pd.to_numeric(table[hi_col], errors="coerce").to_numpy(dtype=float)
    below = np.where(np.isfinite(lo), mid - lo, 0.0)
    above = np.where(np.isfinite(hi), hi - mid, 0.0)
    return np.vstack([np.maximum(below, 0.0), np.maximum(above, 0.0)])


def trade_off_figure(table: pd.DataFrame) -> Figure:
    """LoWC ratio and NMAC ratio against the median paired extra path (%), each point with its
    intervals; the Pareto front filled and joined, the other points open."""
    fig = Figure(figsize=(12.0, 4.6), layout="constrained")
    axes = fig.subplots(1, 2)
    lowc, nmac, _ = objectives(table)
    weighted = ", importance-weighted" if lowc.endswith("_weighted") else ""
    for ax, metric, label in (
        (axes[0], lowc, f"LoWC ratio (equipped / unequipped){weighted}"),
        (axes[1], nmac, f"NMAC ratio (equipped / unequipped){weighted}"),
    ):
        ax.set_xlabel("paired extra path, median (% of the nominal path)")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        if table.empty:
            ax.text(
                0.5, 0.5, "no point flown yet", ha="center", va="center", transform=ax.transAxes
            )
            continue
        for eq, rows in table.groupby(table["equipage"].astype(str)):
            shown = rows[np.isfinite(rows[metric].to_numpy(dtype=float))]
            if shown.empty:
                continue
            colour = COLOURS.get(str(eq), "#2ca02c")
            x = shown["extra_path_pct_p50"].to_numpy(dtype=float)
            y = shown[metric].to_numpy(dtype=float)
            front = shown["pareto"].to_numpy(dtype=bool)
            ax.errorbar(
                x,
                y,
                xerr=_errors(shown, "extra_path_pct_p50"),
                yerr=_errors(shown, metric),
                fmt="none",
                ecolor=colour,
                alpha=0.45,
                elinewidth=1.0,
                capsize=2,
            )
            ax.scatter(
                x[~front],
                y[~front],
                s=42,
                facecolors="white",
                edgecolors=colour,
                linewidths=1.5,
                zorder=3,
                label=f"{eq}, dominated",
            )
            ax.scatter(
                x[front],
                y[front],
                s=70,
                marker="D",
                color=colour,
                edgecolors="black",
                linewidths=0.8,
                zorder=4,
                label=f"{eq}, Pareto front",
            )
            order = np.argsort(x[front])
            ax.plot(
                x[front][order], y[front][order], color=colour, linewidth=1.0, alpha=0.7, zorder=2
            )
            for xi, yi, name in zip(x, y, shown["point"].astype(str), strict=True):
                ax.annotate(
                    name, (xi, yi), xytext=(4, 4), textcoords="offset points", fontsize="x-small"
                )
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best", fontsize="x-small", framealpha=0.9)
        else:  # every ratio undefined: the unequipped runs had no such event
            ax.text(
                0.5,
                0.5,
                "no ratio defined: no event unequipped",
                ha="center",
                va="center",
                transform=ax.transAxes,
            )
    return fig


DISPLAY = (
    ("point", "point"),
    ("equipage", "equipage"),
    ("n_analysed", "encounters"),
    ("nmac_ratio", "NMAC ratio [95 %]"),
    ("lowc_ratio", "LoWC ratio [95 %]"),
    ("extra_path_m_p50", "extra path, median (m) [95 %]"),
    ("extra_path_pct_p50", "extra path, median (%) [95 %]"),
    ("induced_nmac", "induced NMAC"),
    ("latency_p99_ms", "latency p99 (ms)"),
)


WEIGHTED_DISPLAY = (
    ("nmac_ratio_weighted", "NMAC ratio, importance-weighted [95 %]"),
    ("lowc_ratio_weighted", "LoWC ratio, importance-weighted [95 %]"),
)


def display(table: pd.DataFrame) -> tuple[tuple[str, str], ...]:
    """The page table's columns: DISPLAY, and the weighted ratios first when weighted."""
    if "lowc_ratio_weighted" not in table:
        return DISPLAY
    return (*DISPLAY[:3], *WEIGHTED_DISPLAY, *DISPLAY[3:])


def _cells(
    row: Mapping[str, Any], keys: Sequence[str], columns: Sequence[tuple[str, str]] = DISPLAY
) -> list[str]:
    cells = []
    for col, _ in columns:
        if col == "point":
            cells.append(str(row["point"]))
            cells += [html.format_value(row.get(k)) for k in keys]
            continue
        text = html.format_value(row.get(col))
        if f"{col}_lo95" in row:
            text += " " + html.format_interval(row.get(f"{col}_lo95"), row.get(f"{col}_hi95"))
        cells.append(text)
    return cells


def sweep_context(out: Path, table: pd.DataFrame) -> dict[str, Any]:
    """Everything sweep.html shows, as strings and a data URI."""
    sweep = read_sweep(out)
    manifest = read_manifest(out)
    keys = list(sweep.get("grid", {}))
    points = sweep.get("points", [])
    first = next(
        (
            out / str(p["run_dir"])
            for p in points
            if (out / str(p["run_dir"]) / "summary.json").is_file()
        ),
        None,
    )
    boxes: list[tuple[str, str]] = []
    if first is not None:
        summary = json.loads((first / "summary.json").read_text(encoding="utf-8"))
        boxes = [
            (label, text)
            for label, text in conditions.conditions(manifest, summary)
            if label != "Encounters"
        ]
        boxes.append(
            (
                "Encounters",
                conditions.counts_text(manifest, summary)
                + "; the same encounters and run seeds at every point",
            )
        )
    grid_text = "; ".join(
        f"{k} = {', '.join(html.format_value(v) for v in values)}"
        for k, values in sweep.get("grid", {}).items()
    )
    baseline = (
        "flown once (baseline/) and paired with every point: every key is an "
        "equipped equipage's setting"
        if sweep.get("shared_baseline")
        else "flown again at every point"
    )
    n_points = html.counted(len(points), "point")
    boxes.insert(0, ("Grid", f"{grid_text} ({n_points}); the unequipped runs {baseline}"))
    boxes.insert(1, ("Aircraft", conditions.aircraft_text(manifest)))
    columns = display(table)
    header = ["point", *keys, *[h for c, h in columns if c != "point"], "Pareto front"]
    records = [{str(k): v for k, v in r.items()} for r in table.to_dict("records")]
    rows = [
        {
            "cells": [*_cells(r, keys, columns), "yes" if r["pareto"] else "no"],
            "front": bool(r["pareto"]),
            "link": f"{r['run_dir']}/report.html",
        }
        for r in records
    ]
    front = [r for r in records if r["pareto"]]
    return {
        "title": f"wellclear sweep: {out.resolve().name}",
        "generated_utc": dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M:%S UTC"),
        "run_dir": str(out),
        "command": manifest.command,
        "conditions": boxes,
        "header": header,
        "rows": rows,
        "n_front": len(front),
        "front_text": ", ".join(f"{r['point']} ({r['equipage']})" for r in front) or "none",
        "weighted": "lowc_ratio_weighted" in table,
        "figure": html.figure_data_uri(trade_off_figure(table), dpi=90),
        "points": [
            {
                "name": str(p["name"]),
                "link": f"{p['run_dir']}/report.html",
                "config": str(p.get("config", "")),
                "settings": ", ".join(
                    f"{k} = {html.format_value(v)}" for k, v in p.get("settings", {}).items()
                ),
            }
            for p in points
        ],
        "missing": [
            str(p["name"]) for p in points if not (out / str(p["run_dir"]) / MANIFEST).is_file()
        ],
    }


def build_sweep_report(out: str | Path) -> Path:
    """Write OUT/sweep.csv and OUT/sweep.html; returns sweep.html. The caller holds the sweep
    directory's lock (`wellclear sweep` does)."""
    root = Path(out)
    table = sweep_table(root)
    write_atomic(root / "sweep.csv", table.to_csv(index=False, lineterminator="\n"))
    template = html.environment().get_template("sweep.html.j2")
    page = template.render(**sweep_context(root, table))
    path = root / "sweep.html"
    write_atomic(path, page)
    return path
