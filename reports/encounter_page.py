"""encounter.html: one flown encounter (`wellclear run`) as one self-contained page.

The conditions it was flown under, a table per equipage and intruder, and the top and side view
and the separation plot (the PNGs `wellclear run` writes beside it, embedded), each openable
full size. Like report.html: inline CSS, no script, no network, every input string escaped.
"""

from __future__ import annotations

import base64
from collections.abc import Mapping
from typing import Any

import reports.conditions as conditions
from reports.html import environment, format_value
from reports.rundir.manifest import Manifest
from reports.trajectory_plots import ownship_label

# The figures, in page order: (file name, alt text, caption).
FIGURES = (
    (
        "encounter.png",
        "top and side view",
        "Top view and side view: the ownship (unequipped and equipped), each intruder, the "
        "avoidance waypoints of every planning cycle, and the NMAC and well-clear volumes at each "
        "closest approach.",
    ),
    (
        "separation.png",
        "separation over time",
        "Horizontal range and relative altitude over time, against the NMAC and well-clear "
        "limits (a volume is entered when both are broken at once).",
    ),
)


def _yes(flag: Any) -> str:
    return "\u2013 (not flown to its end)" if flag is None else ("yes" if flag else "no")


def run_rows(summaries: Mapping[str, Mapping[str, Any]]) -> list[list[str]]:
    """A row per equipage: outcome, path, planner."""
    rows = []
    for eq, s in summaries.items():
        lat = (s.get("planner") or {}).get("latency_ms") or {}
        rows.append(
            [
                ownship_label(eq),
                str(s.get("status")),
                _yes(s.get("nmac")),
                _yes(s.get("lowc")),
                format_value(s.get("path_length_m")),
                format_value(s.get("nominal_path_length_m")),
                format_value((s.get("planner") or {}).get("cycles")),
                format_value(lat.get("p50")),
                format_value(lat.get("max")),
                str(s.get("error") or ""),
            ]
        )
    return rows


RUN_COLUMNS = (
    "ownship",
    "status",
    "NMAC",
    "lost well clear",
    "path flown m",
    "mission m",
    "planner cycles",
    "cycle p50 ms",
    "cycle max ms",
    "error",
)
INTRUDER_COLUMNS = (
    "ownship",
    "intruder",
    "min horizontal m",
    "vertical at min m",
    "at t s",
    "NMAC",
    "lost well clear",
)


def intruder_rows(summaries: Mapping[str, Mapping[str, Any]]) -> list[list[str]]:
    """A row per equipage and intruder: its closest approach."""
    rows = []
    for eq, s in summaries.items():
        for m in s.get("intruders") or []:
            rows.append(
                [
                    ownship_label(eq),
                    str(m.get("id")),
                    format_value(m.get("min_horizontal_m")),
                    format_value(m.get("vertical_at_min_m")),
                    format_value(m.get("t_min_s")),
                    _yes(m.get("nmac")),
                    _yes(m.get("lowc")),
                ]
            )
    return rows


def run_conditions(manifest: Manifest) -> list[tuple[str, str]]:
    """The conditions box of one run: its file, aircraft, volumes, surveillance, air, planner,
    seed."""
    spec = manifest.spec
    return [
        ("Encounter file", conditions.model_text(manifest)),
        ("Aircraft", conditions.aircraft_text(manifest)),
        ("Volumes", conditions.volumes_text(manifest)),
        ("Surveillance", conditions.surveillance_text(spec.loop)),
        ("Wind and turbulence", conditions.air(manifest)[0]),
        ("Planner", conditions.planner_text(manifest)),
        ("Seed", f"run seed {spec.seed} (turbulence, sensor noise)"),
    ]


def encounter_page(
    manifest: Manifest,
    summaries: Mapping[str, Mapping[str, Any]],
    pngs: Mapping[str, bytes],
    title: str,
) -> str:
    """encounter.html's text. summaries: {equipage: the run's summary()}; pngs: {file name:
    PNG bytes} of FIGURES (a missing one is left out)."""
    figures = [
        {
            "id": name.removesuffix(".png"),
            "file": name,
            "alt": alt,
            "caption": caption,
            "src": "data:image/png;base64," + base64.b64encode(pngs[name]).decode("ascii"),
        }
        for name, alt, caption in FIGURES
        if name in pngs
    ]
    template = environment().get_template("encounter.html.j2")
    return template.render(
        title=title,
        command=manifest.command,
        time=manifest.time,
        conditions=run_conditions(manifest),
        run_columns=RUN_COLUMNS,
        run_rows=run_rows(summaries),
        intruder_columns=INTRUDER_COLUMNS,
        intruder_rows=intruder_rows(summaries),
        figures=figures,
        versions=", ".join(f"{k} {v}" for k, v in manifest.versions.items()),
    )
