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
from dataclasses import dataclass
from typing import Any

import pandas as pd

from encounters.types import NMAC_VOLUME, WELL_CLEAR_VOLUME
from planner.volumes import settings_cylinder
from reports.html import format_value
from reports.rundir.manifest import Manifest

BASELINE = "none"
NMAC_VOLUME_M = (NMAC_VOLUME.horizontal_m, NMAC_VOLUME.vertical_m)
WELL_CLEAR_VOLUME_M = (WELL_CLEAR_VOLUME.horizontal_m, WELL_CLEAR_VOLUME.vertical_m)
# A caveat on the loss of well clear from this fraction of equipped encounters on.
LOWC_MOST = 0.5


@dataclass(frozen=True)
class Caveat:
    """One warning: a stable key (the page's data-caveat attribute) and its sentence."""

    key: str
    text: str


def _num(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return float(value) if math.isfinite(value) else None


def _g(value: Any) -> str:
    return format_value(value)


def _range(pair: Any, unit: str) -> str:
    """[lo, hi] as "lo-hi unit" (one value when lo == hi)."""
    if isinstance(pair, Sequence) and not isinstance(pair, str) and len(pair) == 2:
        lo, hi = _num(pair[0]), _num(pair[1])
        if lo is not None and hi is not None:
            if lo == hi:
                return f"{_g(lo)} {unit}"
            sep = " to " if lo < 0 else "\u2013"
            return f"{_g(lo)}{sep}{_g(hi)} {unit}"
    return "\u2013"


def _mapping(value: Any) -> Mapping[str, Any]:
    return value if isinstance(value, Mapping) else {}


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
        return (_volume(first.get("nmac"), NMAC_VOLUME_M),
                _volume(first.get("well_clear"), WELL_CLEAR_VOLUME_M))  # fmt: skip
    return (_volume(_model_field(manifest, "nmac"), NMAC_VOLUME_M),
            _volume(_model_field(manifest, "well_clear"), WELL_CLEAR_VOLUME_M))  # fmt: skip


def _distinct_volumes(manifest: Manifest) -> int:
    encounters = manifest.spec.source.encounters
    return len({(str(e.get("nmac")), str(e.get("well_clear"))) for e in encounters})


def volumes_text(manifest: Manifest) -> str:
    (nh, nv), (wh, wv) = volumes(manifest)
    text = (f"NMAC: horizontal < {_g(nh)} m and vertical < {_g(nv)} m at once; well clear "
            f"lost: horizontal < {_g(wh)} m and vertical < {_g(wv)} m at once")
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
    return (f"{flown.get('name')} ({flown.get('reference')}); model {flown.get('source')}, "
            f"files {_short_sha(flown.get('sha256'))}")


def model_text(manifest: Manifest) -> str:
    """The encounter model: its name and kind, its parameter file and sha256 where it has one;
    or the encounter files flown."""
    source = manifest.spec.source
    if source.kind == "files":
        names = [f"{p.rsplit('/', 1)[-1]} ({_short_sha(s)})" if s else p.rsplit("/", 1)[-1]
                 for p, s in zip(source.files, source.sha256 or ("",) * len(source.files),
                                 strict=False)]
        if len(names) == 1:
            return f"the encounter file {names[0]}"
        shown = "; ".join(names[:3]) + (f"; and {len(names) - 3} more" if len(names) > 3 else "")
        return f"{len(names)} encounter files, flown in turn: {shown}"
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


def _probabilities(values: Any) -> str:
    if isinstance(values, Sequence) and not isinstance(values, str):
        return " / ".join(_g(v) for v in values)
    return "\u2013"


def _observed_geometry(rows: pd.DataFrame) -> str:
    """The nominal miss distances the batch actually drew (geometry columns of the rows)."""
    if rows.empty or "geom_hmd_m" not in rows:
        return ""
    hmd = pd.to_numeric(rows["geom_hmd_m"], errors="coerce").dropna()
    vmd = pd.to_numeric(rows.get("geom_vmd_m", pd.Series(dtype=float)), errors="coerce").dropna()
    if hmd.empty:
        return ""
    text = f"in this batch the nominal horizontal miss ran {_range([hmd.min(), hmd.max()], 'm')}"
    if not vmd.empty:
        text += f", the vertical miss {_range([vmd.min(), vmd.max()], 'm')}"
    return text


def encounter_text(manifest: Manifest, rows: pd.DataFrame) -> str:
    """What one "encounter" is, so that P(NMAC) reads as a probability per such encounter."""
    source = manifest.spec.source
    tail = (" P(NMAC) and P(LoWC) are probabilities per such encounter (conditional on the "
            "encounter happening), not rates per flight hour.")
    if source.kind == "files":
        return ("One flight of a scripted encounter file (the files flown in turn)." + tail)
    described = _model_field(manifest, "encounter") or _model_field(manifest, "description")
    cfg = _model_config(manifest)
    if isinstance(described, str) and described:
        text = described.rstrip(".")
    elif "hmd_m" in cfg:
        n_p = cfg.get("n_intruders_p")
        n = len(n_p) if isinstance(n_p, Sequence) else 1
        intruders = (f"1 to {n} intruders (P {_probabilities(n_p)})" if n > 1
                     else "one intruder")
        text = (f"A sampled close encounter: {intruders}, each passing the ownship's nominal "
                f"mission at a horizontal miss of {_range(cfg.get('hmd_m'), 'm')} and a "
                f"vertical miss of {_range(cfg.get('vmd_m'), 'm')} (intruder above positive), "
                f"{_range(cfg.get('t_cpa_s'), 's')} after the start")
        core = _num(cfg.get("importance_core_fraction"))
        if core:
            text += (f"; importance-sampled: {_g(core)} of the intruders draw their miss from "
                     f"the core [0, {_g(cfg.get('importance_core_hmd_m'))}] m x "
                     f"\u00b1{_g(cfg.get('importance_core_vmd_m'))} m, weights undo it")
    else:
        name = _model_field(manifest, "name") or "the model"
        text = f"An encounter sampled from {name}"
    observed = _observed_geometry(rows)
    if observed:
        text += f" ({observed})"
    return text + "." + tail


def surveillance_text(loop: Mapping[str, Any]) -> str:
    """Truth, or the noise, latency, dropout and range of the tracks the planner saw."""
    s = loop.get("surveillance")
    if not isinstance(s, Mapping):
        return "not in the manifest's loop config"
    rate = _num(s.get("rate_hz"))
    planner = _mapping(loop.get("planner"))
    range_m = _num(s.get("range_m"))
    if range_m is None:
        m, r = _num(planner.get("m")), _num(planner.get("r"))
        reach = f"{_g(m * r)} m, " if m is not None and r is not None else ""
        where = f"detection range {reach}the planner graph's outer ring"
    else:
        where = f"detection range {_g(range_m)} m"
    at = f"at {_g(rate)} Hz" if rate is not None else "at an unknown rate"
    pos, vel = _num(s.get("position_sigma_m")) or 0.0, _num(s.get("velocity_sigma_mps")) or 0.0
    latency, dropout = _num(s.get("latency_s")) or 0.0, _num(s.get("dropout_probability")) or 0.0
    if pos == vel == latency == dropout == 0.0:
        return (f"truth: exact intruder positions and velocities {at}, no noise, no latency, "
                f"no dropout; {where}")
    return (f"noisy tracks {at}: position \u03c3 {_g(pos)} m and velocity \u03c3 {_g(vel)} m/s "
            f"per axis, latency {_g(latency)} s, dropout {_g(100.0 * dropout)} %; {where}")


def is_truth(loop: Mapping[str, Any]) -> bool:
    s = loop.get("surveillance")
    if not isinstance(s, Mapping):
        return False
    return all((_num(s.get(k)) or 0.0) == 0.0 for k in (
        "position_sigma_m", "velocity_sigma_mps", "latency_s", "dropout_probability"))


def _turbulence(levels: Any) -> str:
    if isinstance(levels, Mapping):
        shares = {str(k): _num(v) for k, v in levels.items() if _num(v)}
        if set(shares) <= {"none"}:
            return "no turbulence"
        return "turbulence " + ", ".join(f"{k} {_g(100.0 * (v or 0.0))} %"
                                         for k, v in shares.items())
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
    wind_text = ("no wind" if winds == {0.0}
                 else f"wind {_range([min(winds), max(winds)], 'm/s')}")
    turb_text = ("no turbulence" if turbulence == {"none"}
                 else "turbulence " + ", ".join(sorted(turbulence)))
    return f"{wind_text}; {turb_text} (from the encounter files)", calm


def air(manifest: Manifest) -> tuple[str, bool | None]:
    """(wind and turbulence in words, whether the air was calm; None when unknown)."""
    if manifest.spec.source.kind == "files":
        text, calm = _air_of_files(manifest)
        return text, calm if text != "not in the manifest" else None
    wind = _model_field(manifest, "wind_speed_mps")
    turbulence = _model_field(manifest, "turbulence_p")
    if wind is None and turbulence is None:
        return "as the encounter model draws them (its parameters are under The run)", None
    speed = _range(wind, "m/s")
    calm_wind = speed in ("0 m/s", "\u2013")
    wind_text = "no wind" if calm_wind else f"wind speed {speed}, direction uniform"
    turb = _turbulence(turbulence)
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
    return ("not named in the manifest (written before its writer named it; every value under "
            "The run)")


# equipage -> (what it is, the loop config's key of its settings)
PLANNERS: dict[str, tuple[str, str]] = {
    "local-level": ("the local-level path planner of Sahawneh & Beard (2017)", "planner"),
    "local-level-wc": ("the local-level planner sized from the well-clear volume",
                       "planner_wc"),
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
        return (str(recorded["volume"]), float(recorded["radius_m"]),
                float(recorded["half_height_m"]))
    key = PLANNERS.get(equipage, ("", equipage))[1]
    got = settings_cylinder(_mapping(manifest.spec.loop.get(key)))
    return None if got is None else (got[0], got[1].radius_m, got[1].half_height_m)


def volume_text(volume: tuple[str, float, float]) -> str:
    kind, radius, half = volume
    return f"{kind} volume radius {_g(radius)} m, \u00b1{_g(half)} m vertically"


def _key_settings(settings: Mapping[str, Any]) -> list[str]:
    keys = []
    if "r" in settings:
        keys.append(f"graph r {_g(settings.get('r'))} m, m {_g(settings.get('m'))}, "
                    f"k {_g(settings.get('k'))}")
    if "collision_check" in settings:
        keys.append(f"collision check {settings['collision_check']}")
    if "look_ahead_s" in settings:
        keys.append(f"look-ahead {_g(settings.get('look_ahead_s'))} s")
    return keys


def equipage_text(loop: Mapping[str, Any], equipage: str,
                  defaults: Mapping[str, Any] | None,
                  volume: tuple[str, float, float] | None = None) -> str:
    """One equipped equipage: what flies it, the volume it protected (`flown_volume`), its key
    settings, how they differ from the loop's defaults (or its configuration's name)."""
    what, key = PLANNERS.get(equipage, ("a planner of the harness", equipage))
    settings = _mapping(loop.get(key))
    parts = ([volume_text(volume)] if volume is not None else []) + _key_settings(settings)
    if settings.get("name"):
        parts.append(f"configuration {settings['name']!r}")
    elif defaults is not None and settings:
        default = _mapping(defaults.get(key))
        changed = [k for k, v in settings.items() if k in default and default[k] != v]
        if changed:
            parts.append("the loop's defaults changed in " + ", ".join(
                f"{k} = {_g(settings[k])}" for k in changed))
    return f"{equipage!r}: {what}" + (f" ({'; '.join(parts)})" if parts else "")


def planner_text(manifest: Manifest) -> str:
    """The loop's configuration (its name, or that it is its own), then each equipped
    equipage: what flies it, its key settings and how they differ from the defaults."""
    spec = manifest.spec
    equipped = [e for e in spec.equipages if e != BASELINE]
    if not equipped:
        return "none: every run flew unequipped"
    defaults = default_loop(manifest)
    each = "; ".join(equipage_text(spec.loop, eq, defaults, flown_volume(manifest, eq))
                     for eq in equipped)
    return (f"configuration: {loop_config_name(manifest)}. {each}; unequipped {BASELINE!r} "
            "flies the mission")


def counts_text(manifest: Manifest, summary: Mapping[str, Any]) -> str:
    spec = manifest.spec
    n = summary.get("n_encounters") or 0
    analysed = summary.get("n_analysed") or 0
    failed = summary.get("failed") or 0
    by_status = summary.get("failed_by_status") or {}
    text = (f"{n} of the {spec.n} asked for (batch seed {spec.seed}, indices {spec.first} to "
            f"{spec.first + spec.n - 1}), each flown once per equipage; {analysed} analysed")
    if failed:
        statuses = ", ".join(f"{k} {v}" for k, v in sorted(by_status.items()))
        text += (f"; {failed} run(s) failed ({statuses}) in {summary.get('failed_encounters')} "
                 "encounter(s), excluded")
    else:
        text += "; no run failed"
    return text


# The columns conditions() reads of the rows (beside the keys).
READS = ("geom_hmd_m", "geom_vmd_m")


def conditions(manifest: Manifest, summary: Mapping[str, Any],
               rows: pd.DataFrame) -> list[tuple[str, str]]:
    """(label, text) of the conditions box: what the numbers are conditional on."""
    return [
        ("Encounter model", model_text(manifest)),
        ("One encounter", encounter_text(manifest, rows)),
        ("Volumes", volumes_text(manifest)),
        ("Surveillance", surveillance_text(manifest.spec.loop)),
        ("Wind and turbulence", air(manifest)[0]),
        ("Planner", planner_text(manifest)),
        ("Encounters", counts_text(manifest, summary)),
    ]


# ---- caveats ---------------------------------------------------------------------------------


def _eq(summary: Mapping[str, Any], name: str) -> Mapping[str, Any]:
    value = (summary.get("equipages") or {}).get(name)
    return value if isinstance(value, Mapping) else {}


def _ci(value: Any) -> tuple[float | None, float | None]:
    if isinstance(value, Sequence) and not isinstance(value, str) and len(value) == 2:
        return _num(value[0]), _num(value[1])
    return None, None


def against_none(summary: Mapping[str, Any], equipage: str) -> dict[str, Any]:
    """An equipped equipage's paired figures against the baseline, named as summary.json names
    the batch's equipped one (risk_ratio, lowc_ratio, their _ci95, induced_nmac, ...): from the
    top of summary.json for it, from comparison/against_none for the others."""
    if equipage == summary.get("equipped"):
        return dict(summary)
    c = _mapping(_mapping(_mapping(summary.get("comparison")).get("against_none")).get(equipage))
    out = {k: c.get(k) for k in ("induced_nmac", "induced_lowc", "resolved_nmac",
                                 "resolved_lowc", "lowc_ratio", "lowc_ratio_ci95")}
    out.update(risk_ratio=c.get("nmac_ratio"), risk_ratio_ci95=c.get("nmac_ratio_ci95"))
    return out


def _equipped(summary: Mapping[str, Any], equipped: str) -> list[tuple[str, str, str]]:
    """(equipage, caveat key suffix, how the text names it) of every equipped equipage flown,
    the batch's equipped one first; with one equipped equipage the text just says equipped."""
    flown = [str(e) for e in (summary.get("equipages") or {}) if e != BASELINE]
    order = ([equipped] if equipped in flown else []) + [e for e in flown if e != equipped]
    if len(order) == 1:
        return [(order[0], "", "")]
    return [(eq, "" if eq == equipped else f"/{eq}", f" ({eq})") for eq in order]


def _lowc_caveats(summary: Mapping[str, Any], equipped: str,
                  manifest: Manifest) -> list[Caveat]:
    out: list[Caveat] = []
    for eq, suffix, named in _equipped(summary, equipped):
        s, paired = _eq(summary, eq), against_none(summary, eq)
        n, k = int(s.get("n_analysed") or 0), int(s.get("n_lowc") or 0)
        if not (n and k / n >= LOWC_MOST):
            continue
        every = "every one" if k == n else f"{k}"
        text = (f"The equipped ownship{named} lost well clear in {every} of {n} encounters "
                f"(P(LoWC) {_g(s.get('p_lowc'))}): it keeps out of the NMAC volume far more "
                "often than out of the well-clear volume")
        ratio, (_, high) = _num(paired.get("lowc_ratio")), _ci(paired.get("lowc_ratio_ci95"))
        if ratio is not None:
            text += f"; the loss-of-well-clear ratio is {_g(ratio)}"
            if high is not None and high >= 1.0:
                text += f" and its interval reaches {_g(high)}: no measurable reduction"
        out.append(Caveat(f"equipped_lowc{suffix}", text + "."))
    base = _eq(summary, BASELINE)
    nb, kb = int(base.get("n_analysed") or 0), int(base.get("n_lowc") or 0)
    if nb and kb == nb:
        (_, _), (wc_h, _) = volumes(manifest)
        hmd = _model_config(manifest).get("hmd_m")
        why = ""
        if isinstance(hmd, Sequence) and len(hmd) == 2 and (_num(hmd[1]) or 0) < wc_h:
            why = (f": the model's horizontal miss ({_range(hmd, 'm')}) lies inside the "
                   f"well-clear distance ({_g(wc_h)} m), so the encounters are losses of well "
                   "clear by construction")
        out.append(Caveat("unequipped_lowc",
                          f"Every one of the {nb} unequipped runs lost well clear{why}."))
    return out


def _no_nmac_text(n: int, named: str, paired: Mapping[str, Any], p_high: float | None) -> str:
    _, high = _ci(paired.get("risk_ratio_ci95"))
    text = f"No equipped NMAC{named} in {n} encounters: "
    if high is not None and high < 1.0:
        text += (f"the risk ratio's upper bound {_g(high)} is the statement, not its 0 "
                 f"(the equipage leaves at most {_g(100.0 * high)} % of the unequipped "
                 "NMAC risk, at 95 % confidence)")
    elif high is not None:
        text += (f"the risk ratio's upper bound {_g(high)} is the statement, not its 0: "
                 "too few encounters to tell whether the equipage reduces the NMAC risk "
                 "at all")
    elif paired.get("risk_ratio") is None:
        text += "the risk ratio is undefined (no unequipped NMAC either)"
    else:
        text += "the risk ratio is 0 and its upper bound is unbounded: too few encounters"
    if p_high is not None:
        text += f"; equipped P(NMAC) up to {_g(p_high)} is not excluded"
    return text + "."


def _nmac_caveats(summary: Mapping[str, Any], equipped: str) -> list[Caveat]:
    out: list[Caveat] = []
    base = _eq(summary, BASELINE)
    if not base:
        return out
    for eq, suffix, named in _equipped(summary, equipped):
        s, paired = _eq(summary, eq), against_none(summary, eq)
        n = int(s.get("n_analysed") or 0)
        if n and int(s.get("n_nmac") or 0) == 0:
            _, p_high = _ci(s.get("p_nmac_ci95"))
            out.append(Caveat(f"no_equipped_nmac{suffix}", _no_nmac_text(n, named, paired,
                                                                         p_high)))
        for metric, name in (("nmac", "NMAC"), ("lowc", "loss of well clear")):
            induced = int(paired.get(f"induced_{metric}") or 0)
            if induced:
                plural = "s" if induced > 1 and metric == "nmac" else ""
                out.append(Caveat(f"induced_{metric}{suffix}",
                                  f"The equipage{named} induced {induced} {name}{plural} in "
                                  "encounters that had none unequipped."))
    if int(base.get("n_nmac") or 0) == 0 and int(base.get("n_analysed") or 0):
        out.append(Caveat("no_unequipped_nmac",
                          "No unequipped NMAC: the encounters are too benign to measure the "
                          "risk ratio (undefined)."))
    return out


def _weight_caveat(summary: Mapping[str, Any]) -> list[Caveat]:
    if not summary.get("weighted"):
        return []
    n_eff = _num(summary.get("n_effective"))
    if n_eff is None:
        sizes = [_num(e.get("n_effective")) for e in (summary.get("equipages") or {}).values()
                 if isinstance(e, Mapping)]
        n_eff = min((x for x in sizes if x is not None), default=None)
    n = summary.get("n_analysed")
    size = f"{_g(n_eff)} (of {n} encounters analysed)" if n_eff is not None else "unknown"
    return [Caveat("weighted",
                   f"Importance-weighted batch: the effective sample size is {size}; the "
                   "weighted rows estimate the model's distribution, the counts describe the "
                   "sample drawn.")]


def _failure_caveat(summary: Mapping[str, Any]) -> list[Caveat]:
    failed = int(summary.get("failed") or 0)
    if not failed:
        return []
    statuses = ", ".join(f"{k} {v}" for k, v in sorted((summary.get("failed_by_status")
                                                          or {}).items()))
    return [Caveat("failed",
                   f"{failed} run(s) failed ({statuses}) and are excluded with their "
                   f"{summary.get('failed_encounters')} encounter(s) from every statistic "
                   "(paired analysis); the failures table lists them.")]


def _volume_caveats(manifest: Manifest) -> list[Caveat]:
    """An equipage whose protected volume is smaller than well clear's does not try to keep
    well clear: say so, naming both volumes and where the one is smaller."""
    _, (wc_h, wc_v) = volumes(manifest)
    out = []
    for eq in manifest.spec.equipages:
        volume = flown_volume(manifest, eq) if eq != BASELINE else None
        if volume is None:
            continue
        kind, radius, half = volume
        smaller = [w for w, flown, wc in (("radius", radius, wc_h), ("height", half, wc_v))
                   if flown < wc]
        if smaller:
            out.append(Caveat(f"volume/{eq}",
                              f"{eq!r} protects a {volume_text(volume)}, smaller than the "
                              f"well-clear volume (radius {_g(wc_h)} m, \u00b1{_g(wc_v)} m) in "
                              f"{' and '.join(smaller)}: it does not try to keep well clear."))
    return out


def _ideal_caveat(manifest: Manifest) -> list[Caveat]:
    truth = is_truth(manifest.spec.loop)
    calm = air(manifest)[1]
    if truth and calm:
        return [Caveat("ideal", "Flown with perfect surveillance (truth) in calm air: sensor "
                                "noise, latency, dropouts, wind and turbulence would all "
                                "make the figures worse.")]
    return []


def _latency_caveat(summary: Mapping[str, Any], equipped: str, budget_ms: float) -> list[Caveat]:
    worst = _num((_eq(summary, equipped).get("latency_ms") or {}).get("max"))
    if worst is not None and worst > budget_ms:
        return [Caveat("latency", f"The worst planning cycle took {_g(worst)} ms, over the "
                                  f"{_g(budget_ms)} ms budget of one surveillance period.")]
    return []


def caveats(manifest: Manifest, summary: Mapping[str, Any], equipped: str,
            budget_ms: float) -> list[Caveat]:
    """The warnings the batch's own numbers raise, most important first."""
    if not summary.get("n_analysed"):
        return _failure_caveat(summary)
    return [
        *_lowc_caveats(summary, equipped, manifest),
        *_volume_caveats(manifest),
        *_nmac_caveats(summary, equipped),
        *_weight_caveat(summary),
        *_failure_caveat(summary),
        *_ideal_caveat(manifest),
        *_latency_caveat(summary, equipped, budget_ms),
    ]
