"""Fly one encounter file, unequipped, equipped with the local-level planner, or both.

Writes into DIR:
  summary.json     status, NMAC / loss of well clear, per-intruder closest approach, path
                   length against the nominal, planner cycles and latency; with
                   --equipage both: {"none": {...}, "local-level": {...}}; a run that
                   failed (status not "ok") has NMAC / LoWC null (not flown to its end),
                   its closest approaches measured over the part it flew
  trajectory.csv   the recorded states (~10 Hz), long format:
                   equipage, t_s, object (ownship | intruder id), north_m, east_m, down_m,
                   and the ownship's JSBSim Euler angles roll_rad, pitch_rad, heading_rad;
                   each planning cycle's avoidance waypoints as object "avoidance waypoint"
                   rows at the cycle's time (what `wellclear export` shows)
  encounter.png    top and side views: tracks, avoidance waypoints, the NMAC and
                   well-clear volumes at each closest approach
  separation.png   horizontal range and relative altitude over time against the volumes
  encounter.html   one self-contained page: the conditions, the outcome per equipage and
                   intruder, and both figures (embedded, each openable full size)
  manifest.json    what made them, in the run directory's one manifest (`reports.rundir`,
                   as `wellclear batch` writes it, kind "run"): the spec (the encounter file,
                   its sha256 and its encounter, the seed, the equipages, the loop config),
                   the command line and the versions
and prints a short table. DIR may be new or empty; one `wellclear run` wrote before is replaced
only with --force; a folder wellclear did not write is refused, naming the file it would
replace, as is a directory another command wrote (a batch's) and one that another process
writes at the time. Exit 0 when every run ended "ok", diverged or timed out (those
are results); 1 when a run failed with an internal error ("error", or "planner_error": the
shipped planner raised); 2 on bad input (encounter file, --seed, --out), before anything
is written.
"""

from __future__ import annotations

import argparse
import hashlib
import io
import math
import shlex
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from harness.cli.common import (
    add_aircraft_flag,
    add_config_flag,
    aircraft_argument,
    check_seed,
    config_argument,
    flown_aircraft,
    loop_config,
    note_takeover,
    prepare_out,
    run_dir_error,
    versions,
)
from harness.cli.outdir import check_out
from harness.equipages import EQUIPAGES
from reports.rundir.errors import RunDirError
from reports.rundir.files import MANIFEST, Location, write_atomic, write_json
from reports.rundir.locks import claim

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

    from encounters.types import Encounter, JsonObject
    from harness.flight.config import LoopConfig
    from harness.flight.results import EncounterResult, Status
    from reports.rundir.manifest import Manifest

HELP = "fly one encounter file (unequipped, equipped or both) and plot it"
CHOICES = (*EQUIPAGES, "both")  # both: none and local-level
# Internal errors of shipped components: exit 1.
FAILED: tuple[Status, ...] = ("error", "planner_error")


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("encounter", type=Path, metavar="ENCOUNTER.toml")
    parser.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    parser.add_argument(
        "--equipage", choices=CHOICES, default="local-level", help="default: local-level"
    )
    parser.add_argument("--seed", type=int, default=0, help="run seed, >= 0 (turbulence, sensors)")
    parser.add_argument(
        "--force", action="store_true", help="replace an earlier `wellclear run`'s output in --out"
    )
    add_config_flag(parser)
    add_aircraft_flag(parser)


def main(args: argparse.Namespace) -> int:
    import encounters

    check_seed(args.seed)
    config = loop_config(args.config)
    override = None if args.aircraft is None else aircraft_argument(args.aircraft)
    encounter = encounters.load(args.encounter, override)
    aircraft = flown_aircraft(override, [encounter], [args.encounter])
    config = config.flying(aircraft)
    args.aircraft = None if override is None else override.source  # re-runs name it so
    out: Path = args.out
    check_out(Location.of(out), "run", args.force)  # before anything is flown
    prepare_out(out)
    equipages = ("none", "local-level") if args.equipage == "both" else (args.equipage,)
    manifest = run_manifest(args, encounter, equipages, config.to_dict())
    try:
        with claim(out, "run", manifest.command) as lock:
            check_out(Location.of(out), "run", args.force)  # again: another run since?
            note_takeover("run", lock.stale)
            return _fly(args, encounter, equipages, config, manifest)
    except RunDirError as exc:
        raise run_dir_error(exc) from None


def _fly(
    args: argparse.Namespace,
    encounter: Encounter,
    equipages: Sequence[str],
    config: LoopConfig,
    manifest: Manifest,
) -> int:
    # pandas, matplotlib and jinja2 load after the flight: it starts without them
    from harness.flight.loop import run_encounter
    from reports.rundir.cleanup import clean

    out: Path = args.out
    clean(out)
    write_json(out / MANIFEST, manifest.to_dict())
    results = [run_encounter(encounter, eq, config, seed=args.seed) for eq in equipages]
    from reports.encounter_page import encounter_page
    from reports.trajectory_plots import encounter_figure, separation_figure

    summaries = {r.equipage: r.summary() for r in results}
    summary = summaries if len(results) > 1 else summaries[results[0].equipage]
    write_json(out / "summary.json", summary)
    trajectory = trajectory_frame(results)
    write_atomic(out / "trajectory.csv", trajectory.to_csv(index=False, float_format="%.3f"))

    volume = (encounter.nmac.horizontal_m, encounter.nmac.vertical_m)
    well_clear = (encounter.well_clear.horizontal_m, encounter.well_clear.vertical_m)
    waypoints = {r.equipage: r.avoidance_waypoints_ned for r in results if r.plans}
    title = f"{encounter.id} (seed {args.seed})"
    pngs = {
        "encounter.png": _png(
            encounter_figure(
                trajectory, waypoints or None, volume, title=title, well_clear_volume_m=well_clear
            )
        ),
        "separation.png": _png(
            separation_figure(trajectory, volume, title=title, well_clear_volume_m=well_clear)
        ),
    }
    for name, data in pngs.items():
        write_atomic(out / name, data)
    page = encounter_page(manifest, summaries, pngs, f"wellclear run: {title}")
    write_atomic(out / "encounter.html", page)
    print(table(results))
    print(
        f"wrote {out}/manifest.json, summary.json, trajectory.csv, encounter.png, "
        "separation.png, encounter.html"
    )
    return exit_code(results)


def _png(fig: Figure) -> bytes:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=120)
    return buffer.getvalue()


def run_manifest(
    args: argparse.Namespace, encounter: Encounter, equipages: Sequence[str], loop: JsonObject
) -> Manifest:
    """manifest.json: what made the results, as a batch's manifest says it (one file, n = 1,
    seed: the run seed)."""
    import encounters
    from harness.flight.config_record import config_record
    from reports.rundir.manifest import Manifest, Source, Spec, utc_now

    path = args.encounter.resolve()
    source = Source(
        "files",
        files=(str(path),),
        sha256=(hashlib.sha256(path.read_bytes()).hexdigest(),),
        encounters=(encounters.encounter_to_dict(encounter),),
    )
    spec = Spec(
        seed=int(args.seed),
        n=1,
        first=0,
        equipages=tuple(equipages),
        source=source,
        loop=loop,
        seeding="run seed: the seed given (turbulence, sensor noise)",
    )
    return Manifest(
        kind="run",
        command=_command(args),
        time=utc_now(),
        spec=spec,
        versions=versions(),
        config=config_record(loop),
    )


def exit_code(results: Sequence[EncounterResult]) -> int:
    """1 when a run failed inside a shipped component (FAILED), else 0 (outcomes are results)."""
    return 1 if any(r.status in FAILED for r in results) else 0


def _command(args: argparse.Namespace) -> str:
    return shlex.join(
        [
            "wellclear",
            "run",
            str(args.encounter),
            "--out",
            str(args.out),
            "--equipage",
            args.equipage,
            "--seed",
            str(args.seed),
            *(["--config", config_argument(args.config)] if args.config else []),
            *(["--aircraft", args.aircraft] if args.aircraft else []),
        ]
    )


def trajectory_frame(results: Sequence[EncounterResult]) -> pd.DataFrame:
    import pandas as pd

    from reports.rundir.schema import WAYPOINT_OBJECT

    frames = [r.trajectory.assign(equipage=r.equipage) for r in results]
    for r in results:  # each planning cycle's waypoints, as a batch's tracks hold them
        planned = [(p.time_s, *w) for p in r.plans for w in p.waypoints_ned]
        if planned:
            frames.append(
                pd.DataFrame(planned, columns=["t_s", "north_m", "east_m", "down_m"]).assign(
                    object=WAYPOINT_OBJECT, equipage=r.equipage
                )
            )
    frame = pd.concat(frames, ignore_index=True)
    return frame[
        [
            "equipage",
            "t_s",
            "object",
            "north_m",
            "east_m",
            "down_m",
            "roll_rad",
            "pitch_rad",
            "heading_rad",
        ]
    ]


def _f(value: float, fmt: str = ".1f") -> str:
    return "-" if value is None or math.isnan(value) else format(value, fmt)


def _yes(flag: bool | None) -> str:
    """yes / no, or "-" when the run failed and the outcome is unknown."""
    return "-" if flag is None else ("yes" if flag else "no")


def table(results: Sequence[EncounterResult]) -> str:
    """A few lines per run: outcome, path, planner; then a line per intruder."""
    lines = []
    for r in results:
        lines.append(
            f"{r.equipage:<12} {r.status:<13} NMAC {_yes(r.nmac):<4}"
            f"LoWC {_yes(r.lowc):<4}path {_f(r.path_length_m, '.0f')} m"
            f" / nominal {_f(r.nominal_path_length_m, '.0f')} m   planner {r.planner_cycles}"
            f" cycles, p50 {_f(r.latency_p50_ms, '.2f')} p99 {_f(r.latency_p99_ms, '.2f')}"
            f" max {_f(r.latency_max_ms, '.2f')} ms   wall {_f(r.wall_time_s, '.1f')} s"
        )
        if r.error:
            lines.append(f"    error: {r.error}")
        for m in r.intruders:
            lines.append(
                f"    intruder {m.id:<10} min horizontal {_f(m.min_horizontal_m):>7} m"
                f"  vertical {_f(m.vertical_at_min_m):>6} m  at t {_f(m.t_min_s):>6} s"
                f"  {'NMAC' if m.nmac and r.ok else ''}"
            )
    return "\n".join(lines)
