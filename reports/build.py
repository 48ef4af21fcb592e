"""Rebuild a run directory's encounters.csv, summary.json, summary.csv and report.html."""

from __future__ import annotations

import datetime as dt
import math
import shlex
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

import reports.caveats as caveats
import reports.conditions as conditions
import reports.figures as figures
import reports.headline as headline
import reports.html as html
import reports.tables as tables
import reports.trajectory_plots as trajectory_plots
from reports.columns import Rows, rows_of
from reports.rundir.errors import ForeignRunDir
from reports.rundir.files import (
    MANIFEST,
    Location,
    Where,
    json_text,
    store_file,
    store_lines,
)
from reports.rundir.manifest import Manifest, read_manifest
from reports.rundir.parts import last_commit_time, read_parts
from reports.rundir.parts import read_tracks as read_stored_tracks
from reports.rundir.scan import PartScan, system_memory
from reports.rundir.schema import DTYPE_ORDER, ROW_COLUMNS, empty_rows
from reports.stats import LATENCY_COLUMNS, against_baseline, summarize, summary_table

KEY = ["encounter_id", "equipage"]
N_WORST = 10
# The worst encounters' figures (trajectory_plots' sizes): 1250 px wide, legible at 100 % zoom.
WORST_DPI = 100
N_FAILURES_SHOWN = 500  # the rest are in encounters.csv


@dataclass(frozen=True)
class RunData:
    """What a batch's run directory holds: its manifest, its rows and (when asked for) its 1 Hz
    tracks; `read_tracks` reads the tracks of a few encounters without loading them all.
    rows: a DataFrame (`load_run`), or the parts read a few columns at a time (`PartScan`, as
    `build_report` reads them)."""

    run_dir: Any  # a Path; an object store's run directory: its files.Location
    manifest: Manifest
    rows: pd.DataFrame | Rows
    tracks: pd.DataFrame


def read_tracks(
    run_dir: Where, encounter_ids: list[str], indices: Iterable[Any] | None = None
) -> pd.DataFrame:
    """The stored 1 Hz tracks of these encounters (every equipage), long format; given their
    batch indices, only the parts that hold them are read."""
    known = None if indices is None else [int(i) for i in indices if not pd.isna(i)]
    if known is not None and len(known) < len(encounter_ids):
        known = None  # an encounter without its index: look in every part
    return read_stored_tracks(run_dir, encounter_ids, known)


def load_run(run_dir: Where, tracks: bool = True) -> RunData:
    """Read a batch's run directory (with every track, unless tracks=False).

    Raises reports.rundir.errors' RunDirError kinds: NotARunDir (missing, no manifest.json),
    ManifestError, ForeignRunDir (written by `wellclear run`), PartError (a damaged part),
    DuplicateRuns (a run stored twice)."""
    root, manifest = _batch_dir(run_dir)
    rows = read_parts(root)
    track_frame = read_stored_tracks(root) if tracks else read_tracks(root, [])
    return RunData(root, manifest, sort_rows(rows), track_frame)


def _batch_dir(run_dir: Where) -> tuple[Any, Manifest]:
    """The run directory as the readers name it (a Path, or an object store's Location) and
    its manifest; ForeignRunDir when a batch did not write it."""
    where = Location.of(run_dir)
    root: Any = where if where.remote else where.local()
    manifest = read_manifest(where)
    if manifest.kind != "batch":
        raise ForeignRunDir(where.child(MANIFEST), manifest.kind, "batch")
    return root, manifest


def sort_rows(rows: pd.DataFrame) -> pd.DataFrame:
    """Key columns first; rows in batch order (batch_index, then equipage), or by the key
    (encounter_id, equipage) for rows without a batch index."""
    first = [c for c in (*KEY, "batch_index") if c in rows.columns]
    ordered = rows[first + [c for c in rows.columns if c not in first]]
    ordered = ordered.astype({"encounter_id": str, "equipage": str})
    by = ["batch_index", "equipage"] if "batch_index" in ordered else KEY
    return ordered.sort_values(by, kind="stable").reset_index(drop=True)


def _json_clean(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _json_clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_clean(v) for v in value]
    if hasattr(value, "item") and not isinstance(value, str | bytes):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


DEFAULT_BUDGET = (1000.0, "not in the manifest: the default 1 Hz surveillance")


def planning_budget_ms(manifest: Manifest) -> tuple[float, str]:
    """One planning cycle's time budget: the surveillance period, from the loop config."""
    surveillance = manifest.spec.loop.get("surveillance")
    rate = surveillance.get("rate_hz") if isinstance(surveillance, Mapping) else None
    if isinstance(rate, bool) or not isinstance(rate, int | float):
        return DEFAULT_BUDGET
    if not math.isfinite(rate) or rate <= 0:
        return DEFAULT_BUDGET
    return 1000.0 / rate, f"{rate:g} Hz surveillance, from the manifest's loop config"


def _text(value: Any) -> str:
    if value is None or value == "":
        return "\u2013"
    if isinstance(value, list | tuple) and all(isinstance(v, str | int | float) for v in value):
        return shlex.join(str(v) for v in value)
    if isinstance(value, Mapping):
        return ", ".join(f"{k} = {v}" for k, v in html.flatten(value))
    return html.format_value(value)


def _elapsed_s(run: RunData) -> float | None:
    """The batch's wall time: from the manifest's start time to the last part written."""
    last = last_commit_time(run.run_dir)
    if last is None:
        return None
    try:
        t0 = dt.datetime.fromisoformat(run.manifest.time.replace("Z", "+00:00"))
    except ValueError:
        return None
    if t0.tzinfo is None:
        t0 = t0.replace(tzinfo=dt.UTC)
    return max(0.0, last - t0.timestamp())


def _model_fact(manifest: Manifest) -> str:
    source = manifest.spec.source
    if source.kind == "files":
        return f"encounter files: {_text(source.files)}"
    model = source.model or {}
    fact = ", ".join(f"{k} = {model[k]}" for k in ("name", "model") if k in model)
    if "parameter_file" in model:
        fact += f"; parameter file {model['parameter_file']} (sha256 {model.get('sha256')})"
    return fact + " (parameters below)"


def run_facts(run: RunData) -> list[tuple[str, str]]:
    """The run section's headline facts, from the manifest and the rows."""
    m = run.manifest
    spec = m.spec
    rows = rows_of(run.rows).keys
    elapsed = _elapsed_s(run)
    last = spec.first + spec.n - 1
    facts = [
        ("Command", _text(m.command)),
        ("Encounter model", _model_fact(m)),
        ("Seeds", f"batch seed {spec.seed}; encounters {spec.first} to {last} ({spec.n})"),
        ("Seeding", _text(spec.seeding)),
        ("Versions", _text(m.versions)),
        ("Date", _text(m.time)),
        (
            "Wall time (s)",
            html.format_value(elapsed) + " (start to last part written)"
            if elapsed is not None
            else "\u2013",
        ),
        (
            "Runs stored",
            f"{html.counted(len(rows), 'row')}, "
            f"{html.counted(rows['encounter_id'].nunique(), 'encounter')}, "
            f"equipages: {', '.join(sorted(map(str, pd.unique(rows['equipage']))))}"
            if len(rows)
            else "none",
        ),
    ]
    wall = rows_of(run.rows).frame(["wall_time_s"])
    if len(rows) and "wall_time_s" in wall:
        total = pd.to_numeric(wall["wall_time_s"], errors="coerce").sum()
        facts.append(("Sum of run wall times (s)", html.format_value(float(total))))
    if m.resumes:
        facts.append(("Resumed", f"{len(m.resumes)} time(s)"))
    return facts


def run_sections(manifest: Manifest) -> list[tuple[str, bool, list[tuple[str, str]]]]:
    """(title, open, key/value rows) for the run's configs: the encounter model's parameters and
    the planner config open, the loop config and the whole manifest folded."""
    sections: list[tuple[str, bool, list[tuple[str, str]]]] = []
    spec = manifest.spec
    if spec.source.model is not None:
        sections.append(("Encounter model parameters", True, html.flatten(spec.source.model)))
    planner = spec.loop.get("planner")
    if isinstance(planner, Mapping):
        sections.append(("Planner config", True, html.flatten(planner)))
    rest = {k: v for k, v in spec.loop.items() if k != "planner"}
    sections.append(("Loop config (rates, surveillance, budgets)", False, html.flatten(rest)))
    sections.append(("The whole manifest", False, html.flatten(manifest.to_dict())))
    return sections


def notices(rows: pd.DataFrame) -> list[str]:
    """What the reader must know first: an empty batch, a batch where every run failed (a few
    failures are a caveat of the headline)."""
    if rows.empty:
        return [
            "This batch holds no encounters: parts/ has no rows, so nothing was flown and "
            "there are no statistics."
        ]
    failed = rows[rows["status"] != "ok"]
    if len(failed) < len(rows):
        return []
    statuses = ", ".join(
        f"{s} {n}" for s, n in failed["status"].value_counts().sort_index().items()
    )
    return [
        f"Every one of the {len(rows)} runs failed ({statuses}): there are no "
        "statistics. The failures table below gives each error."
    ]


def headline_notes(summary: Mapping[str, Any], equipped: str) -> list[str]:
    """How to read the headline: the equipages, the paired counts, the methods, and why a
    figure is missing."""
    if summary.get("equipped") is None:
        return [
            "Every run flew unequipped ('none'): there is no equipped equipage and no "
            "comparison; the headline gives the unequipped probabilities alone."
        ]
    others = [e for e in (summary.get("equipages") or {}) if e not in ("none", equipped)]
    also = (
        f" (and {', '.join(repr(e) for e in others)}, each compared the same way)" if others else ""
    )
    notes = [
        f"Unequipped means 'none'; the equipped equipage is {equipped!r}{also}. Statistics "
        "count only the encounters whose runs all finished under every equipage, so that "
        "every comparison is paired: a ratio is P(event | equipped) / P(event | unequipped) "
        "over the same encounters; induced counts the encounters with the event equipped "
        "only, resolved those with it unequipped only."
    ]
    methods = summary.get("methods") or {}
    notes += [f"{METHOD_LABELS.get(k, k)}: {v}." for k, v in methods.items()]
    for key, name in (("risk_ratio_note", "NMAC ratio"), ("lowc_ratio_note", "LoWC ratio")):
        if summary.get(key):
            notes.append(f"{name}: {summary[key]}.")
    return notes


# summary.json's method keys as the page names them (all intervals 95 %).
METHOD_LABELS = {
    "p_nmac_ci95": "P(NMAC) and P(LoWC), 95 % interval",
    "risk_ratio_ci95": "NMAC and LoWC ratios, 95 % interval",
    "few_discordant": "Few discordant encounters",
    "p_nmac_weighted_ci95": "Importance-weighted P(NMAC) and P(LoWC), 95 % interval",
    "risk_ratio_weighted_ci95": "Importance-weighted ratios, 95 % interval",
}


def worst_figures(
    tracks: pd.DataFrame,
    encounter_id: str,
    title: str,
    volumes: tuple[tuple[float, float], tuple[float, float]],
) -> tuple[str, str] | None:
    """One encounter's top and side view and its separation over time, from its stored tracks
    (with the avoidance waypoints they hold), as PNG data URIs 1250 px wide; None without
    tracks."""
    if tracks.empty or "encounter_id" not in tracks:
        return None
    sel = tracks[tracks["encounter_id"].astype(str) == encounter_id]
    if sel.empty:
        return None
    nmac, well_clear = volumes
    view = trajectory_plots.encounter_figure(
        sel, nmac_volume_m=nmac, well_clear_volume_m=well_clear, title=title, fixed_layout=True
    )
    separation = trajectory_plots.separation_figure(
        sel, nmac_volume_m=nmac, well_clear_volume_m=well_clear, title=title, fixed_layout=True
    )
    return (
        html.figure_data_uri(view, dpi=WORST_DPI),
        html.figure_data_uri(separation, dpi=WORST_DPI),
    )


def _worst_headline(w: pd.Series) -> str:
    def yes(flag: Any) -> str:
        return "\u2013" if flag is None or pd.isna(flag) else ("yes" if flag else "no")

    return (
        f"equipped NMAC {yes(w['nmac'])}, min horizontal "
        f"{html.format_value(w['min_horizontal_m'])} m at vertical "
        f"{html.format_value(w['vertical_at_min_m'])} m; unequipped NMAC "
        f"{yes(w['unequipped_nmac'])}, min horizontal "
        f"{html.format_value(w['unequipped_min_horizontal_m'])} m"
    )


# What opens each export of a worst encounter (tables.EXPORT_FORMATS).
EXPORT_TOOLS = {"daa": "DAIDALUS", "acmi": "Tacview"}
# (column of tables.worst_encounters, header)
WORST_COLUMNS = (
    ("encounter_id", "encounter"),
    ("batch_index", "index"),
    ("nmac", "NMAC equipped"),
    ("min_horizontal_m", "min horizontal m"),
    ("vertical_at_min_m", "vertical at min m"),
    ("unequipped_nmac", "NMAC unequipped"),
    ("unequipped_min_horizontal_m", "unequipped min horizontal m"),
    ("intruder_class", "intruder class"),
    ("geom_approach_deg", "approach deg"),
    ("geom_vertical", "vertical"),
    ("path_ratio", "path ratio"),
)


# The columns (beside the keys: encounter_id, equipage, batch_index, status) that each part of
# report.html reads: one projection of the rows each, never the whole table.
READS: dict[str, tuple[str, ...]] = {
    "worst": (
        "nmac",
        "min_horizontal_m",
        "vertical_at_min_m",
        "intruder_class",
        "geom_approach_deg",
        "geom_vertical",
        "path_ratio",
        "seed",
    ),
    "failures": ("seed", "error"),
    "paths": ("path_ratio", "extra_path_m", "path_length_m", "mission_complete"),
    "latency": LATENCY_COLUMNS,
    "misses": ("min_horizontal_m", "vertical_at_min_m", "nmac", "lowc"),
    "geometry": ("geom_approach_deg", "intruder_class", "geom_vertical", "weight", "nmac"),
    "geometry_drawn": conditions.READS,
}


def report_context(run: RunData, summary: Mapping[str, Any]) -> dict[str, Any]:
    """Everything report.html shows, as strings and data URIs. Each table and figure gets
    the keys and the few columns it reads (`READS`), a projection of the rows at a time."""
    rows = rows_of(run.rows)
    keys = rows.keys
    equipped = tables.equipped_name(keys, summary)
    budget_ms, budget_source = planning_budget_ms(run.manifest)
    volumes = conditions.volumes(run.manifest)
    nmac, well_clear = volumes
    worst = tables.worst_encounters(
        rows.frame(READS["worst"]), run.manifest, N_WORST, equipped, str(run.run_dir)
    )
    failures = tables.failures_table(rows.frame(READS["failures"]))
    ids = [str(i) for i in worst["encounter_id"]]
    worst_tracks = (
        run.tracks
        if not run.tracks.empty
        else read_tracks(run.run_dir, ids, worst["batch_index"] if "batch_index" in worst else None)
    )
    worst_ctx = []
    for k, (_, w) in enumerate(worst.iterrows(), start=1):
        eid = str(w["encounter_id"])
        drawn = worst_figures(worst_tracks, eid, f"{k}. {eid}", volumes)
        worst_ctx.append(
            {
                "encounter_id": eid,
                "anchor": f"worst-{k}",
                "headline": _worst_headline(w),
                "cells": [html.format_value(w[c]) for c, _ in WORST_COLUMNS],
                "command": str(w["command"]),
                "run_command": str(w["run_command"]),
                "exports": [
                    (EXPORT_TOOLS[f], str(w[f"export_{f}"]))
                    for f in tables.EXPORT_FORMATS
                    if w[f"export_{f}"]
                ],
                "view": drawn[0] if drawn else None,
                "separation": drawn[1] if drawn else None,
            }
        )
    paths = rows.frame(READS["paths"])
    latency = rows.frame(READS["latency"])
    misses = rows.frame(READS["misses"])
    return {
        "title": f"wellclear safety report: {Location.of(run.run_dir).name}",
        "generated_utc": dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M:%S UTC"),
        "run_dir": str(run.run_dir),
        # the aircraft the manifest's loop config records (harness.flight.config.LoopConfig)
        "aircraft": flown
        if isinstance(flown := run.manifest.spec.loop.get("aircraft"), Mapping)
        else None,
        "notices": notices(keys),
        "conditions": conditions.conditions_parts(run.manifest, summary),
        "caveats": caveats.caveats(run.manifest, summary, equipped, budget_ms),
        "run": run_facts(run),
        "run_sections": run_sections(run.manifest),
        "headline": headline.headline(summary, equipped),
        "headline_notes": headline_notes(summary, equipped),
        "pairwise": headline.pairwise(summary),
        "path_figure": html.figure_data_uri(figures.path_length_histogram(paths)),
        "paired_path_table": html.table_context(tables.paired_path_percentiles(paths, equipped)),
        "path_table": html.table_context(tables.path_length_percentiles(paths)),
        "paper_ratio": f"{figures.PAPER_PATH_RATIO:.2f}",
        "latency_figure": html.figure_data_uri(figures.latency_histogram(latency, budget_ms)),
        "latency_summary": html.table_context(tables.latency_summary(summary)),
        "latency_table": html.table_context(tables.latency_percentiles(latency)),
        "budget_ms": html.format_value(budget_ms),
        "budget_source": budget_source,
        "scatter_figure": html.figure_data_uri(figures.miss_scatter(misses, nmac, well_clear)),
        "cdf_figure": html.figure_data_uri(figures.separation_cdf(misses, nmac, well_clear)),
        "nmac_volume": f"{nmac[0]:g} m, {nmac[1]:g} m",
        "well_clear_volume": f"{well_clear[0]:g} m, {well_clear[1]:g} m",
        "geometry_table": html.table_context(
            tables.risk_by_geometry_wide(
                tables.risk_by_geometry(rows.frame(READS["geometry"])),
                list(summary.get("equipages") or {}),
            )
        ),
        "worst_columns": [h for _, h in WORST_COLUMNS],
        "worst": worst_ctx,
        "failures": html.table_context(failures.head(N_FAILURES_SHOWN)),
        "n_failures": len(failures),
        "n_failures_shown": min(len(failures), N_FAILURES_SHOWN),
    }


def summary_csv(summary: Mapping[str, Any]) -> pd.DataFrame:
    """summary.csv: reports.stats.summary_table (a row per equipage) plus the LoWC ratio and the
    encounter counts; ratios sit on the equipped row."""
    table = (
        summary_table(summary)
        if summary.get("equipages")
        else pd.DataFrame({"equipage": pd.Series(dtype=str)})
    )
    lowc: dict[str, list[Any]] = {"lowc_ratio": [], "lowc_ratio_lo95": [], "lowc_ratio_hi95": []}
    for eq in table["equipage"]:
        paired = against_baseline(summary, str(eq))
        low, high = (paired.get("lowc_ratio_ci95") or [None, None])[:2]
        for col, value in zip(lowc, (paired.get("lowc_ratio"), low, high), strict=True):
            lowc[col].append(value)
    for col, values in lowc.items():
        if col not in table:
            table[col] = values
    table.insert(1, "n_encounters", summary.get("n_encounters"))
    return table


def csv_columns(scan: PartScan) -> list[str]:
    """encounters.csv's columns: those of `sort_rows(read_parts(...))`, in its order
    (the parts' columns as they first appear, then the row columns no part holds)."""
    held = scan.columns
    missing = [
        c for dtype in DTYPE_ORDER for c, d in ROW_COLUMNS.items() if d == dtype and c not in held
    ]
    order = [*held, *missing]
    first = [c for c in (*KEY, "batch_index") if c in order]
    return first + [c for c in order if c not in first]


def encounters_csv(scan: PartScan) -> Iterator[str]:
    """encounters.csv, a part (or a few parts whose index ranges overlap) at a time: every row
    of every column, sorted by (batch_index, equipage), as `sort_rows` orders the whole table."""
    columns = csv_columns(scan)
    header = True
    for rows in scan.batches(columns):
        rows = rows[columns].astype({"encounter_id": str, "equipage": str})
        yield rows.to_csv(index=False, header=header, lineterminator="\n")
        header = False
    if header:  # no rows: the header alone
        yield empty_rows()[columns].to_csv(index=False, lineterminator="\n")


def build_report(run_dir: Where) -> Path | str:
    """Rebuild encounters.csv, summary.json, summary.csv and report.html in the run directory
    (an object store's too); returns report.html's Path (its URL, for an object store).
    The caller holds the directory's lock (`wellclear batch` and `wellclear report` do)."""
    return build_report_with_summary(run_dir)[0]


def build_report_with_summary(run_dir: Where) -> tuple[Path | str, dict[str, Any]]:
    """`build_report`, and the summary it wrote to summary.json (JSON values), so that a
    caller needs not read the file back.

    The rows are never read whole: `PartScan` reads the keys once, then each statistic, table
    and figure reads only its columns; encounters.csv is written a part at a time. Arrow
    allocates from the C allocator meanwhile (`system_memory`)."""
    root, manifest = _batch_dir(run_dir)
    with system_memory():
        scan = PartScan(root)
        run = RunData(root, manifest, scan, read_tracks(root, []))
        # a batch of chosen files is no random sample: its figures are counts, no intervals
        summary = _json_clean(
            summarize(
                scan, order=manifest.spec.equipages, sampled=manifest.spec.source.kind != "files"
            )
        )
        store_file(root, "summary.json", json_text(summary))
        store_lines(root, "encounters.csv", encounters_csv(scan))
        store_file(
            root, "summary.csv", summary_csv(summary).to_csv(index=False, lineterminator="\n")
        )
        out = store_file(root, "report.html", html.render(report_context(run, summary)))
    return (Path(out) if isinstance(root, Path) else out), summary
