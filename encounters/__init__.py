"""Encounters as data: types, the TOML format, the library, the random encounter model and the
registry of models (`model_from_name`; the MIT LL model is `encounters.mitll.model`)."""

from encounters.errors import InputError
from encounters.geometry import NominalPass, geometry_columns, nominal_pass
from encounters.library import LIBRARY_DIR, library_file, library_files
from encounters.model_config import IntruderClassConfig, RandomModelConfig
from encounters.random_model import (
    EncounterModel,
    RandomEncounterModel,
    model_from_name,
    model_source,
    sample,
    sample_seed_sequence,
    write_samples,
)
from encounters.tomlfile import dump, dumps, encounter_from_dict, encounter_to_dict, load
from encounters.types import (
    INTRUDER_CLASSES,
    NMAC_VOLUME,
    WELL_CLEAR_VOLUME,
    Encounter,
    Environment,
    Geometry,
    IntruderSpec,
    Maneuver,
    OwnshipSpec,
    Reference,
    StateTable,
    Volume,
)
from encounters.validation import turn_radius_m, validate

__all__ = [
    "INTRUDER_CLASSES",
    "LIBRARY_DIR",
    "NMAC_VOLUME",
    "WELL_CLEAR_VOLUME",
    "Encounter",
    "EncounterModel",
    "Environment",
    "Geometry",
    "InputError",
    "IntruderClassConfig",
    "IntruderSpec",
    "Maneuver",
    "NominalPass",
    "OwnshipSpec",
    "Reference",
    "RandomEncounterModel",
    "RandomModelConfig",
    "StateTable",
    "Volume",
    "dump",
    "dumps",
    "encounter_from_dict",
    "encounter_to_dict",
    "geometry_columns",
    "library_file",
    "library_files",
    "load",
    "model_from_name",
    "model_source",
    "nominal_pass",
    "sample",
    "sample_seed_sequence",
    "turn_radius_m",
    "validate",
    "write_samples",
]
