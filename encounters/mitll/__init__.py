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

from encounters.mitll.files import (
    DATA_DIR,
    LOW_ALTITUDE_MODEL,
    STANDARD_MODEL,
    vendored,
    vendored_descriptions,
    vendored_models,
    vendored_path,
)
from encounters.mitll.reader import MitllFormatError, Network, ParameterFile, read
from encounters.mitll.sampler import BayesNetModel, load
from encounters.mitll.tracks import NedTracks, TrackLimits, TrackSet, track_from_rates
from encounters.mitll.units import UNITS, Unit, to_si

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
    "vendored_descriptions",
    "vendored_models",
    "vendored_path",
]
