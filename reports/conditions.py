"""What a batch's numbers are conditional on, and what its own data warns about.

`conditions(manifest, summary, rows)` says in words what was flown (the encounter model and what
one encounter is, surveillance, wind and turbulence, the planner, the counts); `caveats(...)`
derives the warnings the numbers themselves raise (a loss of well clear in most encounters, a
ratio whose point estimate is zero, importance weights, failures). Both read the run directory's
manifest and summary.json only (and the rows, for the geometry flown): nothing is hand-written
per batch.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from encounters.types import NMAC_VOLUME, WELL_CLEAR_VOLUME
from planner.volumes import fallback_cylinders, settings_cylinder
from reports.rundir.manifest import Manifest
from reports.rundir.schema import BASELINE
from reports.tagging import Src, _at, _mapping, _num, _range, num, parts_of, plain

# The default volumes (encounters.types) as (horizontal, vertical) half-sizes, metres: what the
# report and the figures draw an encounter without its own against.
NMAC_VOLUME_M = (NMAC_VOLUME.horizontal_m, NMAC_VOLUME.vertical_m)
WELL_CLEAR_VOLUME_M = (WELL_CLEAR_VOLUME.horizontal_m, WELL_CLEAR_VOLUME.vertical_m)


def _model(manifest: Manifest) -> dict[str, Any]:
    return manifest.spec.source.model or {}


def _model_config(manifest: Manifest) -> dict[str, Any]:
    config = _model(manifest).get("config")
    return config if isinstance(config, dict) else {}


def _model_field(manifest: Manifest, key: str) -> Any:
    """A field of the model's to_dict(), at its top or in its config."""
    model = _model(manifest)
    return model[key] if key in model else _model_config(manifest).get(key)


def _volume(entry: Any, default: tuple[float, float]) -> tuple[float, float]:
    if isinstance(entry, Mapping):
        h, v = _num(entry.get("horizontal_m")), _num(entry.get("vertical_m"))
        if h is not None and v is not None:
            return (h, v)
    return default


def volumes(manifest: Manifest) -> tuple[tuple[float, float], tuple[float, float]]:
    """(NMAC, well-clear) volumes (horizontal, vertical metres) the batch was measured with: its
    encounter files' (the first file's, when they differ), or a model's, else the defaults."""
    encounters = manifest.spec.source.encounters
    if encounters:
        first = encounters[0]
        return (
            _volume(first.get("nmac"), NMAC_VOLUME_M),
            _volume(first.get("well_clear"), WELL_CLEAR_VOLUME_M),
        )
    return (
        _volume(_model_field(manifest, "nmac"), NMAC_VOLUME_M),
        _volume(_model_field(manifest, "well_clear"), WELL_CLEAR_VOLUME_M),
    )


def _distinct_volumes(manifest: Manifest) -> int:
    encounters = manifest.spec.source.encounters
    return len({(str(e.get("nmac")), str(e.get("well_clear"))) for e in encounters})


def volume_source(manifest: Manifest, name: str) -> Src:
    """Where the batch's "nmac" or "well_clear" volume is held, as `volumes` reads it: the
    first encounter file's, the model's (its top or config), or encounters.types' default
    (source "constant": NMAC_VOLUME, WELL_CLEAR_VOLUME)."""
    encounters = manifest.spec.source.encounters
    if encounters:
        if isinstance(encounters[0].get(name), Mapping):
            return ("manifest", f"spec/source/encounters/0/{name}")
    elif isinstance(_model(manifest).get(name), Mapping):
        return ("manifest", f"spec/source/model/{name}")
    elif isinstance(_model_config(manifest).get(name), Mapping):
        return ("manifest", f"spec/source/model/config/{name}")
    return ("constant", "NMAC_VOLUME" if name == "nmac" else "WELL_CLEAR_VOLUME")


def volumes_text(manifest: Manifest) -> str:
    return plain(_volumes_text(manifest))


def _volumes_text(manifest: Manifest) -> str:
    (nh, nv), (wh, wv) = volumes(manifest)
    n, w = volume_source(manifest, "nmac"), volume_source(manifest, "well_clear")
    text = (
        f"NMAC: horizontal < {num(nh, _at(n, 'horizontal_m'))} m and vertical < "
        f"{num(nv, _at(n, 'vertical_m'))} m at once; well clear lost: horizontal < "
        f"{num(wh, _at(w, 'horizontal_m'))} m and vertical < {num(wv, _at(w, 'vertical_m'))} "
        "m at once"
    )
    if _distinct_volumes(manifest) > 1:
        text += " (the first encounter file's; the files differ: see the manifest)"
    return text


def _short_sha(sha: Any) -> str:
    return f"sha256 {sha}" if isinstance(sha, str) and sha else ""


def aircraft_text(manifest: Manifest) -> str:
    """The aircraft flown, as the manifest's loop config records it (harness.flight.config)."""
    flown = _mapping(manifest.spec.loop.get("aircraft"))
    if not flown:
        return "not recorded (a manifest written before aircraft were data)"
    return (
        f"{flown.get('name')} ({flown.get('reference')}); model {flown.get('source')}, "
        f"files {_short_sha(flown.get('sha256'))}"
    )


def model_text(manifest: Manifest) -> str:
    """The encounter model: its name and kind, its parameter file and sha256 where it has one;
    or the encounter files flown."""
    source = manifest.spec.source
    if source.kind == "files":
        names = [
            f"{p.rsplit('/', 1)[-1]} ({_short_sha(s)})" if s else p.rsplit("/", 1)[-1]
            for p, s in zip(source.files, source.sha256 or ("",) * len(source.files), strict=False)
        ]
        if len(names) == 1:
            return f"the encounter file {names[0]}"
        shown = "; ".join(names[:3]) + (
            "; and the rest (every one under The run)" if len(names) > 3 else ""
        )
        count = num(len(names), ("manifest", "spec/source/files"), "count")
        return f"{count} encounter files, flown in turn: {shown}"
    name = _model_field(manifest, "name")
    kind = _model(manifest).get("model")
    text = f"{name!r}" if name else "unnamed"
    text += f" ({kind} encounter model)" if kind else " (encounter model)"
    parameter_file = _model_field(manifest, "parameter_file")
    if parameter_file:
        text += f"; parameter file {parameter_file}"
    sha = _model_field(manifest, "sha256")
    if sha:
        text += f", {_short_sha(sha)}"
    if kind == "random" and not parameter_file:
        text += "; its parameters are listed under The run"
    return text


def _probabilities(values: Any, src: Src | None = None) -> str:
    if isinstance(values, Sequence) and not isinstance(values, str):
        return " / ".join(num(v, _at(src, i)) for i, v in enumerate(values))
    return "\u2013"


def _observed_geometry(summary: Mapping[str, Any]) -> str:
    """The nominal miss distances the batch drew (summary.json's drawn_geometry), to 0.1 m."""
    drawn = _mapping(summary.get("drawn_geometry"))
    if "hmd_m" not in drawn:
        return ""
    text = (
        "in this batch the nominal horizontal miss ran "
        f"{_range(drawn['hmd_m'], 'm', ('summary', 'drawn_geometry/hmd_m'), 'round1')}"
    )
    if "vmd_m" in drawn:
        text += (
            ", the vertical miss "
            f"{_range(drawn['vmd_m'], 'm', ('summary', 'drawn_geometry/vmd_m'), 'round1')}"
        )
    return text


def encounter_text(manifest: Manifest, summary: Mapping[str, Any]) -> str:
    """What one "encounter" is, so that P(NMAC) reads as a probability per such encounter."""
    return plain(_encounter_text(manifest, summary))


def _encounter_text(manifest: Manifest, summary: Mapping[str, Any]) -> str:
    source = manifest.spec.source
    tail = (
        " P(NMAC) and P(LoWC) are probabilities per such encounter (conditional on the "
        "encounter happening), not rates per flight hour."
    )
    if source.kind == "files":
        return "One flight of a scripted encounter file (the files flown in turn)." + tail
    described = _model_field(manifest, "encounter") or _model_field(manifest, "description")
    cfg = _model_config(manifest)
    if isinstance(described, str) and described:
        text = described.rstrip(".")
    elif "hmd_m" in cfg:
        c: Src = ("manifest", "spec/source/model/config")
        n_p = cfg.get("n_intruders_p")
        n = len(n_p) if isinstance(n_p, Sequence) else 1
        intruders = (
            f"one to {num(n, _at(c, 'n_intruders_p'), 'count')} intruders (P "
            f"{_probabilities(n_p, _at(c, 'n_intruders_p'))})"
            if n > 1
            else "one intruder"
        )
        text = (
            f"A sampled close encounter: {intruders}, each passing the ownship's nominal "
            f"mission at a horizontal miss of {_range(cfg.get('hmd_m'), 'm', _at(c, 'hmd_m'))}"
            f" and a vertical miss of {_range(cfg.get('vmd_m'), 'm', _at(c, 'vmd_m'))} "
            f"(intruder above positive), {_range(cfg.get('t_cpa_s'), 's', _at(c, 't_cpa_s'))}"
            " after the start"
        )
        core = _num(cfg.get("importance_core_fraction"))
        if core:
            share = num(core, _at(c, "importance_core_fraction"))
            core_h = num(cfg.get("importance_core_hmd_m"), _at(c, "importance_core_hmd_m"))
            core_v = num(cfg.get("importance_core_vmd_m"), _at(c, "importance_core_vmd_m"))
            text += (
                f"; importance-sampled: {share} of the intruders draw their miss "
                f"from the core (horizontal up to {core_h} m, \u00b1{core_v} m), weights "
                "undo it"
            )
    else:
        name = _model_field(manifest, "name") or "the model"
        text = f"An encounter sampled from {name}"
    observed = _observed_geometry(summary)
    if observed:
        text += f" ({observed})"
    return text + "." + tail


def surveillance_text(loop: Mapping[str, Any]) -> str:
    """Truth, or the noise, latency, dropout and range of the tracks the planner saw."""
    return plain(_surveillance_text(loop))


def _surveillance_text(loop: Mapping[str, Any]) -> str:
    s = loop.get("surveillance")
    sv: Src = ("manifest", "spec/loop/surveillance")
    if not isinstance(s, Mapping):
        return "not in the manifest's loop config"
    rate = _num(s.get("rate_hz"))
    planner = _mapping(loop.get("planner"))
    range_m = _num(s.get("range_m"))
    if range_m is None:
        m, r = _num(planner.get("m")), _num(planner.get("r"))
        pl: Src = ("manifest", "spec/loop/planner")
        reach = (
            f"{num(m * r, pl, 'product')} m (m \u00d7 r = {num(m, _at(pl, 'm'))} \u00d7 "
            f"{num(r, _at(pl, 'r'))} m), "
            if m is not None and r is not None
            else ""
        )
        where = f"detection range {reach}the planner graph's outer ring"
    else:
        where = f"detection range {num(range_m, _at(sv, 'range_m'))} m"
    at = f"at {num(rate, _at(sv, 'rate_hz'))} Hz" if rate is not None else "at an unknown rate"
    pos, vel = _num(s.get("position_sigma_m")) or 0.0, _num(s.get("velocity_sigma_mps")) or 0.0
    latency, dropout = _num(s.get("latency_s")) or 0.0, _num(s.get("dropout_probability")) or 0.0
    if pos == vel == latency == dropout == 0.0:
        return (
            f"truth: exact intruder positions and velocities {at}, no noise, no latency, "
            f"no dropout; {where}"
        )
    return (
        f"noisy tracks {at}: position \u03c3 {num(pos, _at(sv, 'position_sigma_m'))} m and "
        f"velocity \u03c3 {num(vel, _at(sv, 'velocity_sigma_mps'))} m/s per axis, latency "
        f"{num(latency, _at(sv, 'latency_s'))} s, dropout "
        f"{num(100.0 * dropout, _at(sv, 'dropout_probability'), 'percent')} %; {where}"
    )


def is_truth(loop: Mapping[str, Any]) -> bool:
    s = loop.get("surveillance")
    if not isinstance(s, Mapping):
        return False
    return all(
        (_num(s.get(k)) or 0.0) == 0.0
        for k in ("position_sigma_m", "velocity_sigma_mps", "latency_s", "dropout_probability")
    )


def _turbulence(levels: Any, src: Src | None = None) -> str:
    if isinstance(levels, Mapping):
        shares = {str(k): _num(v) for k, v in levels.items() if _num(v)}
        if set(shares) <= {"none"}:
            return "no turbulence"
        return "turbulence " + ", ".join(
            f"{k} {num(100.0 * (v or 0.0), _at(src, k), 'percent')} %" for k, v in shares.items()
        )
    return "turbulence \u2013"


def _air_of_files(manifest: Manifest) -> tuple[str, bool]:
    winds, turbulence = set(), set()
    for e in manifest.spec.source.encounters:
        env = e.get("environment") or {}
        wind = env.get("wind_ned_mps") or [0.0, 0.0, 0.0]
        winds.add(math.hypot(*(float(w) for w in wind)))
        turbulence.add(str(env.get("turbulence") or "none"))
    if not winds:
        return "not in the manifest", False
    calm = winds == {0.0} and turbulence == {"none"}
    files: Src = ("manifest", "spec/source/encounters")
    wind_text = (
        "no wind"
        if winds == {0.0}
        else f"wind {num(min(winds), files, 'wind_min')} to "
        f"{num(max(winds), files, 'wind_max')} m/s"
    )
    turb_text = (
        "no turbulence" if turbulence == {"none"} else "turbulence " + ", ".join(sorted(turbulence))
    )
    return f"{wind_text}; {turb_text} (from the encounter files)", calm


def air(manifest: Manifest) -> tuple[str, bool | None]:
    """(wind and turbulence in words, whether the air was calm; None when unknown)."""
    text, calm = _air(manifest)
    return plain(text), calm


def _model_src(manifest: Manifest, key: str) -> Src:
    """Where `_model_field` finds key: the model's top or its config."""
    top = key in _model(manifest)
    return ("manifest", f"spec/source/model/{'' if top else 'config/'}{key}")


def _air(manifest: Manifest) -> tuple[str, bool | None]:
    if manifest.spec.source.kind == "files":
        text, calm = _air_of_files(manifest)
        return text, calm if text != "not in the manifest" else None
    wind = _model_field(manifest, "wind_speed_mps")
    turbulence = _model_field(manifest, "turbulence_p")
    if wind is None and turbulence is None:
        return "as the encounter model draws them (its parameters are under The run)", None
    speed = _range(wind, "m/s", _model_src(manifest, "wind_speed_mps"))
    calm_wind = plain(speed) in ("0 m/s", "\u2013")
    wind_text = "no wind" if calm_wind else f"wind speed {speed}, direction uniform"
    turb = _turbulence(turbulence, _model_src(manifest, "turbulence_p"))
    return f"{wind_text}; {turb}", calm_wind and turb == "no turbulence"


def default_loop(manifest: Manifest) -> dict[str, Any] | None:
    """The loop's default config when the directory was written, as its writer recorded it
    (None: a manifest written before it recorded one)."""
    defaults = manifest.config.get("defaults")
    return defaults if isinstance(defaults, dict) else None


def loop_config_name(manifest: Manifest) -> str:
    """The loop's configuration in words, as the writer named it (`Manifest.config`): the
    defaults, a shipped config by name, or its own."""
    kind, name = manifest.config.get("kind"), manifest.config.get("name")
    if kind == "defaults":
        text = "the closed loop's flight-tuned defaults (harness.flight.config.LoopConfig)"
        flown = _mapping(manifest.spec.loop.get("aircraft")).get("name")
        return text + (f", flying the {flown} within its own limits" if flown else "")
    if kind == "shipped":
        return f"the shipped configuration {name!r} (harness/flight/configs/{name}.toml)"
    if kind == "own":
        return "a configuration of its own (the command's config file; every value under The run)"
    return (
        "not named in the manifest (written before its writer named it; every value under The run)"
    )


# equipage -> (what it is, the loop config's key of its settings)
PLANNERS: dict[str, tuple[str, str]] = {
    "local-level": ("the local-level path planner of Sahawneh & Beard (2017)", "planner"),
    "local-level-wc": ("the local-level planner sized from the well-clear volume", "planner_wc"),
    "mvp": ("Modified Voltage Potential (Eby 1994)", "mvp"),
    "bands": ("DAIDALUS/DO-365-style heading and vertical-rate bands", "bands"),
}


def flown_volume(manifest: Manifest, equipage: str) -> tuple[str, float, float] | None:
    """("planning" | "protected", radius, half-height) of the volume the equipage protected:
    as the writer recorded it (manifest.volumes, from planner.volumes' function the flight
    uses), or, for a manifest written before it recorded them, that function on the recorded
    settings; None for an equipage with no volume."""
    recorded = manifest.volumes.get(equipage)
    if isinstance(recorded, Mapping):
        return (
            str(recorded["volume"]),
            float(recorded["radius_m"]),
            float(recorded["half_height_m"]),
        )
    key = PLANNERS.get(equipage, ("", equipage))[1]
    got = settings_cylinder(_mapping(manifest.spec.loop.get(key)))
    return None if got is None else (got[0], got[1].radius_m, got[1].half_height_m)


# A local-level equipage -> the loop config's key of its fallback (d_s, h_s) pairs.
FALLBACK_KEYS = {"local-level": "fallback_volumes_m", "local-level-wc": "fallback_volumes_wc_m"}


def fallback_volumes(manifest: Manifest, equipage: str) -> list[tuple[str, float, float]] | None:
    """The planning volumes ("planning", radius, half-height) a local-level equipage plans
    again with, in turn, when a plan does not clear its own: as the writer recorded them
    (manifest.volumes' "fallbacks", from planner.volumes' fallback_configs, which the flight
    builds its fallback planners with), or that module's fallback_cylinders on the recorded
    pairs; None for an equipage with no fallback volumes."""
    if equipage not in FALLBACK_KEYS:
        return None
    recorded = _mapping(manifest.volumes.get(equipage)).get("fallbacks")
    if isinstance(recorded, Sequence):
        return [("planning", float(c["radius_m"]), float(c["half_height_m"])) for c in recorded]
    pairs = manifest.spec.loop.get(FALLBACK_KEYS[equipage])
    if not isinstance(pairs, Sequence):
        return None
    return [
        ("planning", c.radius_m, c.half_height_m)
        for c in fallback_cylinders([(float(d), float(h)) for d, h in pairs])
    ]


def fallback_text(manifest: Manifest, equipage: str) -> str:
    """The fallback volumes in words, each number tagged with where the manifest holds it;
    "" for an equipage with none to state."""
    found = fallback_volumes(manifest, equipage)
    if found is None:
        return ""
    if not found:
        return "no fallback volume: a plan that does not clear it is flown as it is"
    if "fallbacks" in _mapping(manifest.volumes.get(equipage)):
        srcs = [
            (
                ("manifest", f"volumes/{equipage}/fallbacks/{i}/radius_m"),
                ("manifest", f"volumes/{equipage}/fallbacks/{i}/half_height_m"),
                "",
            )
            for i in range(len(found))
        ]
    else:
        key = f"spec/loop/{FALLBACK_KEYS[equipage]}"
        srcs = [
            (("manifest", f"{key}/{i}/0"), ("manifest", f"{key}/{i}/1"), "half")
            for i in range(len(found))
        ]
    each = [
        f"radius {num(radius, r_src)} m, \u00b1{num(half, h_src, of)} m vertically"
        for (_, radius, half), (r_src, h_src, of) in zip(found, srcs, strict=True)
    ]
    return "when no plan clears it, the fallback planning volumes in turn: " + ", then ".join(each)


def volume_text(
    volume: tuple[str, float, float], manifest: Manifest | None = None, equipage: str = ""
) -> str:
    """A volume in words; given its manifest and equipage, its numbers tagged with where the
    manifest holds them (recorded, or the settings planner.volumes reads: h_s halved)."""
    kind, radius, half = volume
    r_src: Src | None = None
    h_src: Src | None = None
    of = ""
    if manifest is not None and equipage in manifest.volumes:
        r_src = ("manifest", f"volumes/{equipage}/radius_m")
        h_src = ("manifest", f"volumes/{equipage}/half_height_m")
    elif manifest is not None:
        key = f"spec/loop/{PLANNERS.get(equipage, ('', equipage))[1]}"
        if kind == "planning":
            r_src, h_src, of = ("manifest", f"{key}/d_s"), ("manifest", f"{key}/h_s"), "half"
        else:
            r_src = ("manifest", f"{key}/protected_horizontal_m")
            h_src = ("manifest", f"{key}/protected_vertical_m")
    return f"{kind} volume radius {num(radius, r_src)} m, \u00b1{num(half, h_src, of)} m vertically"


def _key_settings(settings: Mapping[str, Any], src: Src | None = None) -> list[str]:
    keys = []
    if "r" in settings:
        keys.append(
            f"graph r {num(settings.get('r'), _at(src, 'r'))} m, m "
            f"{num(settings.get('m'), _at(src, 'm'))}, k "
            f"{num(settings.get('k'), _at(src, 'k'))}"
        )
    if "collision_check" in settings:
        keys.append(f"collision check {settings['collision_check']}")
    if "look_ahead_s" in settings:
        keys.append(f"look-ahead {num(settings.get('look_ahead_s'), _at(src, 'look_ahead_s'))} s")
    return keys


def equipage_text(
    loop: Mapping[str, Any],
    equipage: str,
    defaults: Mapping[str, Any] | None,
    volume: tuple[str, float, float] | None = None,
    manifest: Manifest | None = None,
) -> str:
    """One equipped equipage: what flies it, the volume it protected (`flown_volume`), its key
    settings, how they differ from the loop's defaults (or its configuration's name)."""
    # An equipage the loop config has no key of (daidalus, a plugin, an external process):
    # what the writer recorded of it (harness.equipages.equipage_record), its label and source.
    recorded = _mapping(_mapping(loop.get("equipages")).get(equipage))
    if equipage in PLANNERS:
        what, key = PLANNERS[equipage]
        settings = _mapping(loop.get(key))
        src: Src = ("manifest", f"spec/loop/{key}")
    else:
        key = ""  # its settings are the record's; the loop's defaults hold none of them
        what = str(recorded.get("label") or "an equipage the manifest does not describe")
        source = recorded.get("source")
        if source in ("plugin", "module", "config"):
            origin = " ".join(
                str(recorded[k]) for k in ("distribution", "version", "where") if recorded.get(k)
            )
            what += f", {source} {origin}".rstrip()
        settings = _mapping(recorded.get("settings"))
        src = ("manifest", f"spec/loop/equipages/{equipage}/settings")
    parts = [volume_text(volume, manifest, equipage)] if volume is not None else []
    fallback = fallback_text(manifest, equipage) if manifest is not None else ""
    parts += [fallback] if fallback else []
    parts += _key_settings(settings, src)
    if settings.get("name"):
        parts.append(f"configuration {settings['name']!r}")
    elif isinstance(settings.get("configuration"), str):
        parts.append(f"configuration {settings['configuration']!r}")
    elif defaults is not None and settings and equipage in PLANNERS:
        default = _mapping(defaults.get(key))
        changed = [k for k, v in settings.items() if k in default and default[k] != v]
        if changed:
            parts.append(
                "the loop's defaults changed in "
                + ", ".join(f"{k} = {num(settings[k], _at(src, k))}" for k in changed)
            )
    return f"{equipage!r}: {what}" + (f" ({'; '.join(parts)})" if parts else "")


def planner_text(manifest: Manifest) -> str:
    """The loop's configuration (its name, or that it is its own), then each equipped
    equipage: what flies it, its key settings and how they differ from the defaults."""
    return plain(_planner_text(manifest))


def _planner_text(manifest: Manifest) -> str:
    spec = manifest.spec
    equipped = [e for e in spec.equipages if e != BASELINE]
    if not equipped:
        return "none: every run flew unequipped"
    defaults = default_loop(manifest)
    each = "; ".join(
        equipage_text(spec.loop, eq, defaults, flown_volume(manifest, eq), manifest)
        for eq in equipped
    )
    return (
        f"configuration: {loop_config_name(manifest)}. {each}; unequipped {BASELINE!r} "
        "flies the mission"
    )


def counts_text(manifest: Manifest, summary: Mapping[str, Any]) -> str:
    return plain(_counts_text(manifest, summary))


def _counts_text(manifest: Manifest, summary: Mapping[str, Any]) -> str:
    spec = manifest.spec
    s: Src = ("summary", "")

    def sm(key: str) -> str:
        return num(lookup_path(summary, key, 0), ("summary", key))

    del s
    text = (
        f"{sm('n_encounters')} of the {num(spec.n, ('manifest', 'spec/n'))} asked for "
        f"(batch seed {num(spec.seed, ('manifest', 'spec/seed'))}, indices "
        f"{num(spec.first, ('manifest', 'spec/first'))} to "
        f"{num(spec.first + spec.n - 1, ('manifest', 'spec'), 'last')}), each flown once per "
        f"equipage; {sm('n_analysed')} analysed"
    )
    if summary.get("failed"):
        statuses = ", ".join(
            f"{k} {sm(f'failed_by_status/{k}')}"
            for k in sorted(summary.get("failed_by_status") or {})
        )
        text += (
            f"; {sm('failed')} run(s) failed ({statuses}) in {sm('failed_encounters')} "
            "encounter(s), excluded"
        )
    else:
        text += "; no run failed"
    return text


def lookup_path(document: Any, path: str, default: Any = None) -> Any:
    """The value at a "/"-separated path (list items by index); default when absent."""
    value = document
    for key in path.split("/"):
        try:
            value = value[int(key)] if isinstance(value, list) else value[key]
        except (KeyError, IndexError, TypeError, ValueError):
            return default
    return value


# The columns conditions() reads of the rows (beside the keys).
READS = ("geom_hmd_m", "geom_vmd_m")


def conditions(manifest: Manifest, summary: Mapping[str, Any]) -> list[tuple[str, str]]:
    """(label, text) of the conditions box: what the numbers are conditional on."""
    return [(label, plain(text)) for label, text in _tagged(manifest, summary)]


def conditions_parts(
    manifest: Manifest, summary: Mapping[str, Any]
) -> list[tuple[str, list[dict[str, str]]]]:
    """(label, parts) of the conditions box: each number tagged with the summary.json or
    manifest.json value it states (`parts_of`)."""
    return [(label, parts_of(text)) for label, text in _tagged(manifest, summary)]


def _tagged(manifest: Manifest, summary: Mapping[str, Any]) -> list[tuple[str, str]]:
    return [
        ("Encounter model", model_text(manifest)),
        ("One encounter", _encounter_text(manifest, summary)),
        ("Volumes", _volumes_text(manifest)),
        ("Surveillance", _surveillance_text(manifest.spec.loop)),
        ("Wind and turbulence", _air(manifest)[0]),
        ("Planner", _planner_text(manifest)),
        ("Encounters", _counts_text(manifest, summary)),
    ]
