"""The MIT LL encounter model's settings: a TOML file like encounters/models/mitll.toml.

Every key is checked on reading; a bad or unknown key is an InputError naming the file and
the key (`file: intruder.altitude_layer: problem`). Distances the settings give in feet keep
it in their key names (`_ft`), as aviation states them; the model converts them to metres.

    kind = "mitll"                      # selects this model (encounters.model_from_name)
    name, description                   # what the manifest and `wellclear models` show
    parameter_file                      # a shipped model's name, or a path (relative to the
                                        # settings file)
    pseudo_count_initial, pseudo_count_transition    # Dirichlet pseudo-counts (default 0)
    [fixed]                             # initial variables fixed to a bin (1-based), e.g. A = 4
    [intruder]   altitude_layer (the L bin), class, min_altitude_ft,
                 min_initial_horizontal_ft, min_initial_vertical_ft
    [geometry]   n_intruders_p, t_cpa_s, duration_after_cpa_s, hmd_max_ft, vmd_max_ft
    [ownship]    altitude_ft, airspeed_mps, p_dogleg
    [proposal]   core_fraction, core_hmd_ft, core_vmd_ft
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from encounters.errors import InputError
from encounters.mitll.files import vendored_models, vendored_path
from encounters.mitll.units import FT_M
from encounters.tomlfile import read_toml
from encounters.types import INTRUDER_CLASSES
from encounters.validation import MAX_DURATION_S, default_aircraft

KIND = "mitll"
Range = tuple[float, float]
# The random model's mission ends 10 s before the encounter and needs 10 s past the last CPA.
MIN_AFTER_CPA_S = 20.0


@dataclass(frozen=True)
class MitllSettings:
    """What MitllEncounterModel samples (defaults: encounters/models/mitll.toml's values)."""

    name: str = "mitll"
    description: str = (
        "MIT LL uncorrelated model: VFR fixed-wing single-engine intruders "
        "(uncor_1200only_fwse_v1p2, layer 50-500 ft AGL) against the small-UAS mission at "
        "100-400 ft AGL, importance-sampled near the NMAC volume"
    )
    parameter_file: str = "uncor_1200only_fwse_v1p2"
    pseudo_count_initial: float = 0.0
    pseudo_count_transition: float = 0.0
    fixed: tuple[tuple[str, int], ...] = ()
    # [intruder]
    altitude_layer: int | None = 1
    intruder_class: str = "general-aviation"
    min_altitude_ft: float = 50.0
    min_initial_horizontal_ft: float = 1000.0
    min_initial_vertical_ft: float = 250.0
    # [geometry]
    n_intruders_p: tuple[float, ...] = (1.0,)
    t_cpa_s: Range = (30.0, 60.0)
    duration_after_cpa_s: float = 40.0
    hmd_max_ft: float = 4000.0
    vmd_max_ft: float = 500.0
    # [ownship]
    ownship_altitude_ft: Range = (100.0, 400.0)
    ownship_airspeed_mps: float = 22.0
    p_dogleg: float = 0.5
    # [proposal]
    core_fraction: float = 0.2
    core_hmd_ft: float = 500.0
    core_vmd_ft: float = 100.0

    def to_dict(self) -> dict[str, Any]:
        """The settings as the TOML file holds them (JSON-ready)."""
        out: dict[str, Any] = {"kind": KIND}
        for section, keys in SCHEMA.items():
            table = out if section == "" else out.setdefault(section, {})
            for key, (attr, _) in keys.items():
                value = getattr(self, attr)
                if value is not None:
                    table[key] = list(value) if isinstance(value, tuple) else value
        out["fixed"] = dict(self.fixed)
        return out


# section -> TOML key -> (attribute, kind). Kinds: str, float, int, range, probs, prob.
SCHEMA: dict[str, dict[str, tuple[str, str]]] = {
    "": {
        "name": ("name", "str"),
        "description": ("description", "str"),
        "parameter_file": ("parameter_file", "str"),
        "pseudo_count_initial": ("pseudo_count_initial", "float"),
        "pseudo_count_transition": ("pseudo_count_transition", "float"),
    },
    "intruder": {
        "altitude_layer": ("altitude_layer", "int"),
        "class": ("intruder_class", "str"),
        "min_altitude_ft": ("min_altitude_ft", "float"),
        "min_initial_horizontal_ft": ("min_initial_horizontal_ft", "float"),
        "min_initial_vertical_ft": ("min_initial_vertical_ft", "float"),
    },
    "geometry": {
        "n_intruders_p": ("n_intruders_p", "probs"),
        "t_cpa_s": ("t_cpa_s", "range"),
        "duration_after_cpa_s": ("duration_after_cpa_s", "float"),
        "hmd_max_ft": ("hmd_max_ft", "float"),
        "vmd_max_ft": ("vmd_max_ft", "float"),
    },
    "ownship": {
        "altitude_ft": ("ownship_altitude_ft", "range"),
        "airspeed_mps": ("ownship_airspeed_mps", "float"),
        "p_dogleg": ("p_dogleg", "prob"),
    },
    "proposal": {
        "core_fraction": ("core_fraction", "prob"),
        "core_hmd_ft": ("core_hmd_ft", "float"),
        "core_vmd_ft": ("core_vmd_ft", "float"),
    },
}
TOP_LEVEL = {"kind", "fixed", *SCHEMA[""], *(s for s in SCHEMA if s)}


def _finite(x: object) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def _value(source: str, key: str, kind: str, value: object) -> Any:
    """A TOML value of a kind, or an InputError naming the key."""
    if kind == "str":
        if not isinstance(value, str):
            raise InputError(source, key, f"expected a string, got {type(value).__name__}")
        return value
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise InputError(source, key, f"expected a whole number, got {value!r}")
        return value
    if kind in ("float", "prob"):
        if not _finite(value):
            raise InputError(source, key, f"expected a finite number, got {value!r}")
        x = float(value)  # type: ignore[arg-type]
        if kind == "prob" and not 0.0 <= x <= 1.0:
            raise InputError(source, key, f"must be a probability in [0, 1], got {x}")
        return x
    if not isinstance(value, list):
        raise InputError(source, key, f"expected an array, got {type(value).__name__}")
    for i, v in enumerate(value):
        if not _finite(v):
            raise InputError(source, f"{key}[{i}]", f"expected a finite number, got {v!r}")
    xs = tuple(float(v) for v in value)
    if kind == "range":
        if len(xs) != 2 or xs[0] > xs[1]:
            raise InputError(source, key, f"expected [lo, hi] with lo <= hi, got {list(xs)}")
        return xs
    if not xs or any(p < 0 for p in xs) or abs(sum(xs) - 1.0) > 1e-9:
        raise InputError(source, key, f"expected probabilities >= 0 summing to 1, got {list(xs)}")
    return xs


def settings_from_dict(data: dict[str, Any], source: str = "<settings>") -> MitllSettings:
    """Settings from a parsed TOML table: every key known and checked (the module docstring);
    missing keys take MitllSettings' defaults. The parameter file itself is not read here."""
    kind = data.get("kind", KIND)
    if kind != KIND:
        raise InputError(source, "kind", f"expected {KIND!r}, got {kind!r}")
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        if key not in TOP_LEVEL:
            raise InputError(
                source, key, "unknown key (allowed: " + ", ".join(sorted(TOP_LEVEL)) + ")"
            )
        if key in SCHEMA[""]:
            attr, kind_ = SCHEMA[""][key]
            kwargs[attr] = _value(source, key, kind_, value)
        elif key == "fixed":
            kwargs["fixed"] = _fixed(source, value)
        elif key in SCHEMA:
            if not isinstance(value, dict):
                raise InputError(source, key, f"expected a table [{key}]")
            for sub, v in value.items():
                if sub not in SCHEMA[key]:
                    raise InputError(
                        source,
                        f"{key}.{sub}",
                        "unknown key (allowed: " + ", ".join(sorted(SCHEMA[key])) + ")",
                    )
                attr, kind_ = SCHEMA[key][sub]
                kwargs[attr] = _value(source, f"{key}.{sub}", kind_, v)
    settings = MitllSettings(**kwargs)
    check_settings(settings, source)
    return settings


def _fixed(source: str, value: object) -> tuple[tuple[str, int], ...]:
    if not isinstance(value, dict):
        raise InputError(source, "fixed", "expected a table [fixed] of variable = bin")
    out = []
    for label, b in value.items():
        if isinstance(b, bool) or not isinstance(b, int) or b < 1:
            raise InputError(source, f"fixed.{label}", f"expected a bin >= 1, got {b!r}")
        out.append((str(label), b))
    return tuple(out)


def check_settings(s: MitllSettings, source: str = "<settings>") -> None:
    """Raise InputError naming the key of an impossible setting (what needs the parameter file,
    variables and bins, is checked when the model reads it)."""

    def fail(key: str, problem: str) -> InputError:
        return InputError(source, key, problem)

    if not s.name:
        raise fail("name", "must be a non-empty string")
    if not s.parameter_file:
        raise fail("parameter_file", "must name a shipped model or a file")
    for key in ("pseudo_count_initial", "pseudo_count_transition"):
        if not getattr(s, key) >= 0:
            raise fail(key, f"must be >= 0, got {getattr(s, key)}")
    if s.intruder_class not in INTRUDER_CLASSES:
        raise fail(
            "intruder.class",
            f"unknown class {s.intruder_class!r} (one of " + ", ".join(INTRUDER_CLASSES) + ")",
        )
    if s.altitude_layer is not None and s.altitude_layer < 1:
        raise fail("intruder.altitude_layer", f"a bin is >= 1, got {s.altitude_layer}")
    if s.altitude_layer is not None and any(label == "L" for label, _ in s.fixed):
        raise fail("fixed.L", "the altitude layer is intruder.altitude_layer; give it once")
    for key in ("min_altitude_ft", "min_initial_horizontal_ft", "min_initial_vertical_ft"):
        if getattr(s, key) < 0:
            raise fail(f"intruder.{key}", f"must be >= 0, got {getattr(s, key)}")
    lo, hi = s.t_cpa_s
    if lo <= 0:
        raise fail("geometry.t_cpa_s", f"must be > 0, got {list(s.t_cpa_s)}")
    if s.duration_after_cpa_s < MIN_AFTER_CPA_S:
        raise fail(
            "geometry.duration_after_cpa_s",
            f"must be >= {MIN_AFTER_CPA_S:g} s (the mission ends 10 s before the end, "
            f">= 10 s after the last CPA), got {s.duration_after_cpa_s}",
        )
    if hi + s.duration_after_cpa_s > MAX_DURATION_S:
        raise fail(
            "geometry.duration_after_cpa_s",
            f"t_cpa_s hi + this exceeds the {MAX_DURATION_S:g} s duration limit",
        )
    for key in ("hmd_max_ft", "vmd_max_ft"):
        if not getattr(s, key) > 0:
            raise fail(f"geometry.{key}", f"must be > 0, got {getattr(s, key)}")
    own_lo, own_hi = s.ownship_altitude_ft
    envelope = default_aircraft().envelope
    if own_lo * FT_M < envelope.min_altitude_m:
        raise fail(
            "ownship.altitude_ft",
            f"lo must be >= {envelope.min_altitude_m / FT_M:.4g} ft (the ownship's floor)",
        )
    a_lo, a_hi = envelope.airspeed_mps
    if not a_lo <= s.ownship_airspeed_mps <= a_hi:
        raise fail(
            "ownship.airspeed_mps",
            f"must lie in [{a_lo}, {a_hi}] m/s (the ownship's range), got {s.ownship_airspeed_mps}",
        )
    if s.min_altitude_ft >= own_hi + s.vmd_max_ft:
        raise fail(
            "intruder.min_altitude_ft",
            "no intruder fits between it and the ownship's "
            "highest altitude plus geometry.vmd_max_ft",
        )
    if s.core_fraction >= 1.0:
        raise fail("proposal.core_fraction", "must be < 1 (the weights divide by 1 - f)")
    for key, limit in (("core_hmd_ft", "hmd_max_ft"), ("core_vmd_ft", "vmd_max_ft")):
        value = getattr(s, key)
        if not 0 < value <= getattr(s, limit):
            raise fail(f"proposal.{key}", f"must lie in (0, geometry.{limit}], got {value}")


def load_settings(path: str | os.PathLike[str]) -> MitllSettings:
    """Read a settings TOML file (the module docstring)."""
    return settings_from_dict(read_toml(path), str(path))


def resolve_parameter_file(s: MitllSettings, base_dir: Path | None, source: str) -> Path:
    """The parameter file the settings name: a shipped model's name, or a path (relative to
    base_dir, the settings file's folder)."""
    name = s.parameter_file
    stem = name[:-4] if name.endswith(".txt") else name
    if "/" not in name and stem in vendored_models():
        return vendored_path(stem)
    path = Path(name).expanduser()
    if not path.is_absolute() and base_dir is not None:
        path = base_dir / path
    if not path.is_file():
        raise InputError(
            source,
            "parameter_file",
            f"no such file {str(path)!r} and not a "
            "shipped model (shipped: " + ", ".join(vendored_models()) + ")",
        )
    return path.resolve()
