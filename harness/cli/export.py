"""Write one flown encounter of a run directory in the field's formats.

RUN_DIR is a batch's directory (its tracks: 1 Hz states) or a `wellclear run` directory (its
trajectory.csv: ~10 Hz). --format:
  daa    DAIDALUS's state file (NAME, sx, sy, sz, vx, vy, vz, time; x east, y north, z up,
         m, m/s, s), the ownship first in every time step: DAIDALUS and DAA-Displays open it
  acmi   Tacview ACMI 2.2 text: the ownship (blue; roll, pitch and yaw JSBSim's; the
         well-clear and the NMAC volume as its two engagement ranges), the intruders (red),
         each planning cycle's avoidance waypoints (green markers, each cycle's replacing
         the last's), a message event where an intruder enters the well-clear and the NMAC
         volume; NED metres mapped onto latitude/longitude about the reference point:
         --reference LAT,LON[,ALT] (deg, deg, m: the ground's altitude), else the encounter
         file's [reference], else 0,0,0 (the point the JSBSim ownship flies about); a
         southern latitude takes the = form, --reference=-33.9,151.2. An --out ending in
         .zip.acmi is written zipped (Tacview opens both)
  csv    the tidy per-time table the other two are built from (t_s, object, NED position and
         velocity, roll, pitch and heading in degrees)
The ownship's velocity is the central difference of its flown positions; the intruders' states
are the encounter's own (from the manifest). --rate 10 needs 10 Hz states: a batch stores 1 Hz,
so fly the encounter again with `wellclear run` (the report's re-run command) and export that.
--out must not exist: export never replaces a file. Exit 0, or 2 with one line on bad input.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from encounters.errors import InputError
from harness.cli.common import argument_error, run_dir_error
from reports.rundir.errors import RunDirError

if TYPE_CHECKING:
    from encounters.types import Reference

HELP = "write a flown encounter as a DAIDALUS .daa, a Tacview .acmi or a csv file"
FORMATS = ("daa", "acmi", "csv")
ZIPPED_ACMI = ".zip.acmi"  # Tacview's name for a zip archive holding one text .acmi


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run_dir", type=Path, metavar="RUN_DIR")
    parser.add_argument("--encounter", metavar="ID", help="the encounter (needed when several)")
    parser.add_argument("--equipage", metavar="E", help="default: local-level when flown")
    parser.add_argument("--format", choices=FORMATS, required=True)
    parser.add_argument("--out", type=Path, required=True, metavar="FILE")
    parser.add_argument("--rate", type=float, default=1.0, metavar="HZ", help="default: 1")
    parser.add_argument(
        "--reference",
        metavar="LAT,LON[,ALT]",
        help="acmi's reference point (deg, deg, m); default: the encounter's",
    )


def main(args: argparse.Namespace) -> int:
    from reports.export import acmi_zip, export_text, load_flight

    reference = _reference(args.reference) if args.reference else None
    out: Path = args.out
    if out.exists():
        raise argument_error("--out", f"{out} exists: export never replaces a file")
    zipped = out.name.lower().endswith(ZIPPED_ACMI)
    if zipped and args.format != "acmi":
        raise argument_error("--out", f"{out}: a {ZIPPED_ACMI} file holds --format acmi")
    try:
        flight = load_flight(args.run_dir, args.encounter, args.equipage, args.rate)
    except RunDirError as exc:
        raise run_dir_error(exc, None) from None
    except InputError as exc:
        flag = {"encounter": "--encounter", "equipage": "--equipage", "rate": "--rate"}
        raise InputError(exc.source, flag.get(exc.field, exc.field), exc.problem) from None
    text = export_text(flight, args.format, reference)
    member = out.name[: -len(ZIPPED_ACMI)] + ".acmi"
    _write_new(out, acmi_zip(text, member) if zipped else text.encode("utf-8"))
    n = flight.states["t_s"].nunique()
    print(
        f"wrote {out}: {flight.encounter_id} ({flight.equipage}), {n} time steps at "
        f"{flight.rate_hz:g} Hz, {flight.states['object'].nunique()} aircraft"
    )
    return 0


def _reference(text: str) -> Reference:
    """The encounters.Reference of LAT,LON[,ALT], checked as an encounter file's is."""
    from encounters.types import Reference
    from encounters.validation import check_reference

    try:
        values = [float(x) for x in text.split(",")]
    except ValueError:
        values = []
    if len(values) not in (2, 3):
        raise argument_error(
            "--reference", f"expected LAT,LON or LAT,LON,ALT (deg, deg, m), got {text!r}"
        )
    reference = Reference(*values)
    try:
        check_reference(reference, "--reference")
    except InputError as exc:
        key = exc.field.rsplit(".", 1)[-1]
        raise argument_error("--reference", f"{text!r}: {key}: {exc.problem}") from None
    return reference


def _write_new(path: Path, data: bytes) -> None:
    """Create path with data through the one atomic writer, never replacing a file (one made
    meanwhile included); nothing left behind on failure."""
    from reports.rundir.files import write_atomic

    try:
        write_atomic(path, data, replace=False)
    except FileExistsError:
        raise argument_error("--out", f"{path} exists: export never replaces a file") from None
    except OSError as exc:
        raise argument_error("--out", f"cannot create {path}: {exc.strerror or exc}") from None
