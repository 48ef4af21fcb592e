"""Turn a DAIDALUS state file (.daa) into an encounter file.

Reads what DAIDALUS's StateReader reads (docs/overwrite-and-import.md): blanks, tabs or commas
between the columns; a units line with or without brackets (`unitless`, `[none]` or `[]` for
the name); the columns by any of StateReader's headings, in any order: sx sy sz or lat lon alt,
vx vy vz or trk gs vs, time or clock (H:M:S), in every unit it names; extra columns (heading,
airspeed, alerter, the uncertainties s_EW_std ...) read past; a `## Wind (TO direction): (DIR
[deg], SPEED [kn], VS [fpm])` comment (or FROM) kept as the encounter's wind. Without a units
line the DAIDALUS defaults hold (nmi, ft, knot, fpm, deg, s).

The ownship starts at its first state (heading and airspeed from its first velocity through
the air: the file's wind, else still air) and flies a mission along its flown track
(waypoints within 25 m of it, at least two turn radii apart); each intruder flies its rows as
a tabulated track, times shifted to start at 0. A file that ends before the ownship's track is
two turn radii long or before an intruder's closest approach (a two-state file, say) runs on,
every aircraft along its last velocity, to 10 s after the last closest approach. A lat/lon
file is mapped about the ownship's first position, which the encounter file keeps as its
[reference] (`wellclear export` maps back about it).

A file without an ownship, with time going back, an unknown unit, a number column given no
unit, a malformed value or wind comment is refused with one line naming its line (and the
column), exit 2. An encounter file is data: one whose ownship the flown aircraft cannot fly
(a 200 kt ownship for the Aerosonde) is written, and `wellclear validate` and `run` refuse it
naming the envelope. --out must not exist: import never replaces a file.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from harness.cli.common import argument_error

HELP = "turn a DAIDALUS .daa state file into an encounter file"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("daa", type=Path, metavar="FILE.daa")
    parser.add_argument("--out", type=Path, required=True, metavar="ENCOUNTER.toml")
    parser.add_argument("--id", help="the encounter's id (default: the file's stem)")


def main(args: argparse.Namespace) -> int:
    import encounters
    from encounters.daa import encounter_from_daa
    from encounters.tomlfile import dumps

    out: Path = args.out
    if out.exists():
        raise argument_error("--out", f"{out} exists: import never replaces a file")
    encounter, states = encounter_from_daa(args.daa, args.id)
    encounters.validate(encounter, str(args.daa), envelope=False)  # data: run checks the rest
    origin = (
        "lat/lon mapped flat-earth about the ownship's first position (the [reference])"
        if states.origin_lat_lon_deg is not None
        else "x east, y north, z up as the file gives them"
    )
    header = (
        f"{encounter.id}: imported from the DAIDALUS state file {args.daa.name}\n"
        f"time 0 = the file's {states.start_time_s:g} s; {origin}\n"
        f"aircraft: {', '.join(states.names)} (the first is the ownship)\n"
        "NED metres (down = -altitude), headings clockwise from north, turn > 0 right."
    )
    text = dumps(encounter, header)
    try:
        with out.open("x", encoding="utf-8") as fh:
            fh.write(text)
    except FileExistsError:
        raise argument_error("--out", f"{out} exists: import never replaces a file") from None
    except OSError as exc:
        raise argument_error("--out", f"cannot create {out}: {exc.strerror or exc}") from None
    print(
        f"wrote {out}: {len(encounter.intruders)} intruders, {encounter.duration_s:g} s, "
        f"{len(encounter.ownship.waypoints_ned)} mission waypoints"
    )
    return 0
