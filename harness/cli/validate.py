"""Check encounter files.

Each FILE is read and validated like `wellclear run` and `wellclear batch --encounters` would:
unknown, missing or mistyped keys, NaN and infinity, non-positive speeds and durations, an
empty mission, waypoints closer than a turn can fly (two turn radii at the airspeed plus the
wind speed and a 30 deg bank), intruders starting inside the collision volume, and what the
harness cannot fly: an ownship airspeed outside its envelope or an ownship below 5 m, positions
more than 100 km from the origin, durations over an hour, intruder speeds over 300 m/s; and
what measures nothing: a run shorter than its mission, or ending while an intruder (one without
a declared geometry) is still closing on the ownship, an intruder below the ground, a heading
outside [-360, 360] deg.

A model's settings file (one with a `kind` key, such as encounters/models/mitll.toml, or a copy
of the default model's) is read as a model: every key checked, and one encounter drawn from it;
an MIT LL model whose intruder.altitude_layer's band (the parameter file's) does not cover the
ownship's altitudes gets one warning line naming both bands (the file is still ok: a study may
move higher tracks down on purpose).

Prints one line per bad file (file: field: problem) on stderr and exits 2 if any file is bad;
prints "ok FILE" per good file (unless --quiet) and exits 0 if all are good.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import fields
from typing import Any

from encounters import InputError, RandomModelConfig, load
from encounters.random_model import model_from_toml, sample
from encounters.tomlfile import read_toml

HELP = "check encounter files (exit 0 if all good, 2 if any is bad)"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("files", nargs="+", metavar="FILE", help="encounter TOML files")
    parser.add_argument("-q", "--quiet", action="store_true", help="print only the bad files")


def _is_model(data: dict[str, Any]) -> bool:
    """A model's settings file: it names its kind, or holds the random model's keys and none
    of an encounter's."""
    if "kind" in data:
        return True
    model_keys = {f.name for f in fields(RandomModelConfig)}
    return not {"ownship", "intruders", "duration_s"} & set(data) and bool(model_keys & set(data))


def main(args: argparse.Namespace) -> int:
    from encounters.mitll.model import MitllEncounterModel  # scipy: only here

    bad = 0
    for path in args.files:
        try:
            data = read_toml(path)
            if _is_model(data):
                # a model file: read it and draw one encounter from it (a valid one, or the
                # reason there is none)
                model = model_from_toml(path)
                sample(0, 0, model)
                what = f" (encounter model {model.name!r})"
                mismatch = (
                    model.layer_mismatch() if isinstance(model, MitllEncounterModel) else None
                )
                if mismatch:
                    print(
                        f"wellclear: warning: {path}: intruder.altitude_layer: {mismatch}",
                        file=sys.stderr,
                    )
            else:
                load(path)
                what = ""
        except InputError as exc:
            bad += 1
            print(f"wellclear: error: {exc}", file=sys.stderr)
            continue
        if not args.quiet:
            print(f"ok {path}{what}")
    return 2 if bad else 0
