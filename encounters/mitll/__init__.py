"""MIT Lincoln Laboratory encounter models: read the parameter files and sample them.

    from encounters import mitll
    model = mitll.vendored("uncor_1200code_v2p1")     # or mitll.load(path)
    initial = model.sample_initial(1000, rng)         # DataFrame, the file's labels and units
    track = model.sample_track(180, rng)              # 1 Hz, t_s and the same columns
    tracks = model.sample_tracks(10_000, 180, rng)    # TrackSet: (n, T+1) arrays
    ned = tracks.to_ned(heading_rad)                  # SI: NED metres, m/s, rad

The parameter files shipped (data/, with their BSD 2-Clause LICENSE and distribution
statement) are listed by vendored_models(). reader.py describes the format, sampler.py the
sampling, tracks.py the kinematics, units.py the SI conversion (the only one in this package).
"""

from __future__ import annotations

import functools
from pathlib import Path

from encounters.errors import InputError
from encounters.mitll.reader import MitllFormatError, Network, ParameterFile, read
from encounters.mitll.sampler import BayesNetModel, load
from encounters.mitll.tracks import NedTracks, TrackLimits, TrackSet, track_from_rates
from encounters.mitll.units import UNITS, Unit, to_si

DATA_DIR = Path(__file__).resolve().parent / "data"
# The standard intruder model of DAA studies, and the one whose altitude layers reach down
# to 50 ft AGL, where small UAS fly.
STANDARD_MODEL = "uncor_1200code_v2p1"
LOW_ALTITUDE_MODEL = "uncor_1200only_fwse_v1p2"


def vendored_models() -> tuple[str, ...]:
    """Names of the parameter files shipped with the package (without .txt)."""
    return tuple(sorted(p.stem for p in DATA_DIR.glob("*.txt")))


def vendored_path(name: str) -> Path:
    """The shipped parameter file of a name (with or without .txt)."""
    stem = name[:-4] if name.endswith(".txt") else name
    if stem not in vendored_models():
        raise InputError(name, "model", "not a shipped MIT LL model (shipped: "
                         + ", ".join(vendored_models()) + ")")
    return DATA_DIR / f"{stem}.txt"


@functools.cache
def vendored(name: str = STANDARD_MODEL) -> BayesNetModel:
    """A shipped model, read once per process (models are not changed by sampling)."""
    return load(vendored_path(name))


__all__ = [
    "DATA_DIR",
    "LOW_ALTITUDE_MODEL",
    "STANDARD_MODEL",
    "UNITS",
    "BayesNetModel",
    "MitllFormatError",
    "NedTracks",
    "Network",
    "ParameterFile",
    "TrackLimits",
    "TrackSet",
    "Unit",
    "load",
    "read",
    "to_si",
    "track_from_rates",
    "vendored",
    "vendored_models",
    "vendored_path",
]
