"""What a batch's numbers are conditional on, in words: the conditions box.

`conditions(manifest, summary)` says what was flown (the encounter model and what one encounter
is, the volumes, surveillance, wind and turbulence, the planner, the counts), read from the run
directory's manifest and summary.json only: nothing is hand-written per batch. The volumes are
reads of reports.volumes, the planner's words reports.equipages'; their names are importable
from here too. The warnings the numbers raise are reports.caveats'.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from reports.equipages import FALLBACK_KEYS as FALLBACK_KEYS
from reports.equipages import PLANNERS as PLANNERS
from reports.equipages import _planner_text
from reports.equipages import default_loop as default_loop
from reports.equipages import equipage_text as equipage_text
from reports.equipages import fallback_text as fallback_text
from reports.equipages import fallback_volumes as fallback_volumes
from reports.equipages import flown_volume as flown_volume
from reports.equipages import loop_config_name as loop_config_name
from reports.equipages import planner_text as planner_text
from reports.equipages import volume_text as volume_text
from reports.rundir.manifest import Manifest
from reports.source_model import _model, _model_config, _model_field, _model_src
from reports.tagging import Src, _at, _mapping, _num, _range, num, parts_of, plain
from reports.volumes import NMAC_VOLUME_M as NMAC_VOLUME_M
from reports.volumes import WELL_CLEAR_VOLUME_M as WELL_CLEAR_VOLUME_M
from reports.volumes import _volumes_text
from reports.volumes import volume_source as volume_source
from reports.volumes import volumes as volumes
from reports.volumes import volumes_text as volumes_text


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
