"""A flown run in the field's formats: csv, DAIDALUS state files (.daa), Tacview ACMI 2.2.

`load_flight(run_dir, ...)` reads one encounter flown under one equipage from a run directory:
a batch's (its tracks, 1 Hz) or a `wellclear run`'s (trajectory.csv, ~10 Hz). The ownship is
the flown (JSBSim) ownship; its velocity is the central difference of its positions (one-sided
at the ends), so velocities agree with positions. The intruders' states come from the
encounter the manifest records (`states_at`: exact for kinematic and tabulated intruders);
when it cannot be rebuilt, from their stored positions as the ownship's.

`to_csv` is the tidy per-time table the other two are built from; `to_daa` writes DAIDALUS's
local Euclidean columns in SI units (x east, y north, z up, the ownship first in every time
step); `to_acmi` writes Tacview's text format about a reference point (default: latitude 0,
longitude 0, the point the JSBSim ownship itself flies about, see harness.flight.ownship).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from encounters.errors import InputError
from harness.batch import rundir

if TYPE_CHECKING:
    from encounters.types import Encounter
    from harness.batch.rundir import Manifest

OWNSHIP = "ownship"
CSV_COLUMNS = ("t_s", "object", "north_m", "east_m", "down_m",
               "v_north_mps", "v_east_mps", "v_down_mps")  # fmt: skip
DEFAULT_REFERENCE = (0.0, 0.0)  # latitude, longitude (deg): the JSBSim ownship's own reference
REFERENCE_TIME = "2026-01-01T00:00:00Z"  # ACMI's ReferenceTime: the encounter's t = 0
BATCH_RATE_HZ = 1.0  # a batch stores its tracks at 1 Hz (harness.batch.runner.TRACK_RATE_HZ)
RUN_RATE_HZ = 10.0  # `wellclear run`'s trajectory.csv records at ~10 Hz
G_MPS2 = 9.80665
WGS84_A_M = 6378137.0
WGS84_E2 = 6.69437999014e-3


class ExportError(InputError):
    """A run directory cannot be exported as asked (source: the directory; field: what)."""


@dataclass(frozen=True)
class Flight:
    """One encounter flown under one equipage: states is CSV_COLUMNS, sorted by time with the
    ownship first at every time; waypoints: the avoidance waypoints planned (n x 3 NED), when
    the run directory holds them (it does not today: empty)."""

    run_dir: Path
    encounter_id: str
    equipage: str
    kind: str
    rate_hz: float
    states: pd.DataFrame
    encounter: Encounter | None
    intruders_exact: bool
    rerun: str = ""


def load_flight(
    run_dir: str | os.PathLike[str],
    encounter_id: str | None = None,
    equipage: str | None = None,
    rate_hz: float = 1.0,
) -> Flight:
    """The states of one flown encounter, resampled at rate_hz (the stored samples on that
    grid: 1 Hz from a batch, up to 10 Hz from `wellclear run`). encounter_id may be omitted
    when the directory holds one encounter; equipage defaults to local-level when flown, else
    the only one. ExportError naming what is wrong otherwise; RunDirError for a directory
    that is not one."""
    root = Path(run_dir)
    manifest = rundir.read_manifest(root)
    if not (rate_hz > 0 and math.isfinite(rate_hz)):
        raise ExportError(str(root), "rate", f"must be > 0, got {rate_hz}")
    if manifest.kind == "run":
        frame, encounter = _run_frame(root, manifest)
        stored = RUN_RATE_HZ
        rerun = ""
    else:
        frame, encounter = _batch_frame(root, manifest, encounter_id)
        stored = BATCH_RATE_HZ
        index = int(frame["batch_index"].iloc[0])
        seed = _seed_of(root, index)
        rerun = manifest.rerun_file_command(index, seed) if seed is not None else ""
    if rate_hz > stored + 1e-9:
        hint = f"; `{rerun}` flies it again at {RUN_RATE_HZ:g} Hz" if rerun else ""
        raise ExportError(str(root), "rate", f"{rate_hz:g} Hz asked, the {manifest.kind} "
                          f"directory stores {stored:g} Hz states{hint}")  # fmt: skip
    ids = sorted(frame["encounter_id"].astype(str).unique())
    if encounter_id is None and len(ids) > 1:
        raise ExportError(str(root), "encounter", f"holds {len(ids)} encounters: name one "
                          f"({', '.join(ids[:3])}{', ...' if len(ids) > 3 else ''})")  # fmt: skip
    eid = encounter_id if encounter_id is not None else ids[0]
    if eid not in ids:
        raise ExportError(str(root), "encounter", f"no encounter {eid!r} is stored here")
    frame = frame[frame["encounter_id"] == eid]
    flown = sorted(frame["equipage"].astype(str).unique())
    if equipage is None:
        equipage = "local-level" if "local-level" in flown else flown[0]
    if equipage not in flown:
        raise ExportError(str(root), "equipage", f"{equipage!r} was not flown here "
                          f"(flown: {', '.join(flown)})")  # fmt: skip
    frame = frame[frame["equipage"] == equipage]
    states, exact = _states(frame, encounter, rate_hz)
    return Flight(root, eid, equipage, manifest.kind, rate_hz, states, encounter, exact, rerun)


def _run_frame(root: Path, manifest: Manifest) -> tuple[pd.DataFrame, Encounter | None]:
    from encounters import encounter_from_dict

    path = root / "trajectory.csv"
    if not path.is_file():
        raise ExportError(str(path), "trajectory.csv", "missing: the run wrote no states")
    try:
        frame = pd.read_csv(path)
    except (OSError, ValueError) as exc:
        raise ExportError(str(path), "trajectory.csv", f"unreadable: {exc}") from None
    encounter = None
    if manifest.spec.source.encounters:
        encounter = encounter_from_dict(manifest.spec.source.encounters[0], str(path))
    eid = encounter.id if encounter is not None else Path(manifest.spec.source.files[0]).stem
    return frame.assign(encounter_id=eid), encounter


def _batch_frame(
    root: Path, manifest: Manifest, encounter_id: str | None
) -> tuple[pd.DataFrame, Encounter | None]:
    tracks = rundir.read_tracks(root, [encounter_id] if encounter_id is not None else None)
    if tracks.empty:
        what = f"no track of {encounter_id!r}" if encounter_id else "no tracks"
        raise ExportError(str(root), "encounter", f"{what} stored (failed runs store none)")
    ids = tracks["encounter_id"].astype(str).unique()
    if len(ids) > 1:
        return tracks, None  # load_flight refuses it, naming some
    index = int(tracks["batch_index"].iloc[0])
    return tracks, _batch_encounter(manifest, index, str(ids[0]))


def _batch_encounter(manifest: Manifest, index: int, eid: str) -> Encounter | None:
    """Encounter `index` as the batch flew it, or None when it cannot be rebuilt."""
    import dataclasses

    from encounters import encounter_from_dict

    source = manifest.spec.source
    encounter: Encounter | None = None
    try:
        if source.kind == "files" and source.encounters:
            base = encounter_from_dict(source.encounters[index % len(source.encounters)])
            encounter = dataclasses.replace(base, id=eid)
        elif source.kind == "model" and source.model is not None:
            encounter = _sampled(manifest, source.model, index)
    except (InputError, KeyError, TypeError, ValueError):
        return None
    return encounter if encounter is not None and encounter.id == eid else None


def _sampled(manifest: Manifest, model: dict[str, Any], index: int) -> Encounter | None:
    from encounters.model_config import config_from_dict
    from encounters.random_model import RandomEncounterModel, sample

    if model.get("model") != "random" or not isinstance(model.get("config"), dict):
        return None
    model_ = RandomEncounterModel(config_from_dict(model["config"]))
    return sample(manifest.spec.seed, index, model_)


def _seed_of(root: Path, index: int) -> int | None:
    rows = rundir.read_parts(root)
    if "seed" not in rows or "batch_index" not in rows:
        return None
    hit = rows.loc[rows["batch_index"] == index, "seed"].dropna().to_list()
    return int(hit[0]) if hit else None


def _states(
    frame: pd.DataFrame, encounter: Encounter | None, rate_hz: float
) -> tuple[pd.DataFrame, bool]:
    step = 1.0 / rate_hz
    out = []
    specs = {str(i.id): i for i in encounter.intruders} if encounter is not None else {}
    objects = [OWNSHIP, *sorted(o for o in frame["object"].astype(str).unique() if o != OWNSHIP)]
    exact = bool(specs)
    for obj in objects:
        rows = frame[frame["object"].astype(str) == obj].sort_values("t_s")
        t = rows["t_s"].to_numpy(dtype=float)
        grid = np.round(t / step)
        on = np.abs(t / step - grid) < 1e-3
        on[on] = ~pd.Series(grid[on]).duplicated().to_numpy()
        t_grid = grid[on] * step
        pos = rows[["north_m", "east_m", "down_m"]].to_numpy(dtype=float)[on]
        if obj in specs:
            pos, vel = specs[obj].states_at(t_grid)
        else:
            exact = exact and obj == OWNSHIP
            vel = _derivative(t_grid, pos)
        out.append(pd.DataFrame({
            "t_s": t_grid, "object": obj, "north_m": pos[:, 0], "east_m": pos[:, 1],
            "down_m": pos[:, 2], "v_north_mps": vel[:, 0], "v_east_mps": vel[:, 1],
            "v_down_mps": vel[:, 2],
        }))  # fmt: skip
    states = pd.concat(out, ignore_index=True)
    states["_own"] = states["object"] != OWNSHIP
    states = states.sort_values(["t_s", "_own"], kind="stable").drop(columns="_own")
    return states.reset_index(drop=True), exact


def _derivative(t: np.ndarray, pos: np.ndarray) -> np.ndarray:
    if len(t) < 2:
        return np.zeros_like(pos)
    out: np.ndarray = np.gradient(pos, t, axis=0, edge_order=1)
    return out


# ---- writers -------------------------------------------------------------------------------


def to_csv(flight: Flight) -> str:
    """The tidy table: one row per object and time, the ownship first at every time."""
    return flight.states.to_csv(index=False, float_format="%.4f")


def to_daa(flight: Flight) -> str:
    """DAIDALUS's state file: local Euclidean columns in SI (x east, y north, z up)."""
    lines = [
        f"# wellclear export: encounter {flight.encounter_id}, equipage {flight.equipage}, "
        f"{flight.rate_hz:g} Hz, from {flight.run_dir}",
        "# x east, y north, z up (m) about the encounter's origin; time from the encounter's start",
        "NAME, sx, sy, sz, vx, vy, vz, time",
        "[none], [m], [m], [m], [m/s], [m/s], [m/s], [s]",
    ]
    s = flight.states
    cols = [s[c].to_numpy(dtype=float) for c in
            ("east_m", "north_m", "down_m", "v_east_mps", "v_north_mps", "v_down_mps", "t_s")]
    names = s["object"].astype(str).map(_daa_name).to_numpy()
    for k in range(len(s)):
        x, y, d, vx, vy, vd, t = (c[k] for c in cols)
        lines.append(f"{names[k]}, {x:.4f}, {y:.4f}, {-d:.4f}, {vx:.4f}, {vy:.4f}, {-vd:.4f}, "
                     f"{t:.4f}")  # fmt: skip
    return "\n".join(lines) + "\n"


def _daa_name(name: str) -> str:
    """DAIDALUS splits fields on commas and blanks: a name holds neither."""
    return "".join("_" if c in ", \t" else c for c in name)


def lat_lon_deg(
    north_m: np.ndarray, east_m: np.ndarray, reference: tuple[float, float]
) -> tuple[np.ndarray, np.ndarray]:
    """Flat-earth north/east (m) about reference (lat, lon deg) -> latitude, longitude (deg):
    WGS84 meridian and prime vertical radii at the reference latitude."""
    lat0 = math.radians(reference[0])
    w = 1.0 - WGS84_E2 * math.sin(lat0) ** 2
    m = WGS84_A_M * (1.0 - WGS84_E2) / w**1.5
    n = WGS84_A_M / math.sqrt(w)
    lat = reference[0] + np.degrees(north_m / m)
    lon = reference[1] + np.degrees(east_m / (n * math.cos(lat0)))
    return lat, lon


def attitude_deg(states: pd.DataFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(roll, pitch, yaw) in degrees from an object's track: yaw the course, pitch the flight
    path angle, roll the coordinated-turn bank atan(V chi_dot / g). The run directory stores
    no JSBSim Euler angles, so these are the track's, not the airframe's."""
    t = states["t_s"].to_numpy(dtype=float)
    vn, ve, vd = (states[c].to_numpy(dtype=float) for c in
                  ("v_north_mps", "v_east_mps", "v_down_mps"))  # fmt: skip
    ground = np.hypot(vn, ve)
    chi = np.unwrap(np.arctan2(ve, vn))
    chi_dot = np.gradient(chi, t) if len(t) > 1 else np.zeros_like(t)
    roll = np.degrees(np.arctan(ground * chi_dot / G_MPS2))
    pitch = np.degrees(np.arctan2(-vd, ground))
    yaw = np.degrees(np.mod(chi, 2 * math.pi))
    return roll, pitch, yaw


def to_acmi(flight: Flight, reference: tuple[float, float] = DEFAULT_REFERENCE) -> str:
    """Tacview ACMI 2.2 text: the ownship (blue, with roll/pitch/yaw from its track and the
    well-clear volume as its engagement range), each intruder (red), the avoidance waypoints
    as waypoint markers, and an NMAC message event at each NMAC."""
    s = flight.states
    lines = [
        "FileType=text/acmi/tacview",
        "FileVersion=2.2",
        f"0,ReferenceTime={REFERENCE_TIME}",
        f"0,ReferenceLatitude={reference[0]:.6f},ReferenceLongitude={reference[1]:.6f}",
        f"0,Title=wellclear {flight.encounter_id} ({flight.equipage})",
        "0,DataSource=wellclear,DataRecorder=wellclear export",
        f"0,Comments=NED metres about latitude {reference[0]:g}\\, longitude {reference[1]:g}"
        f"; states at {flight.rate_hz:g} Hz",
    ]
    objects = list(dict.fromkeys(s["object"].astype(str)))
    ids = {obj: format(0x100 + i, "x") for i, obj in enumerate(objects)}
    per: dict[str, pd.DataFrame] = {o: s[s["object"].astype(str) == o] for o in objects}
    text: dict[str, dict[float, str]] = {}
    for obj, rows in per.items():
        lat, lon = lat_lon_deg(rows["north_m"].to_numpy(float), rows["east_m"].to_numpy(float),
                               reference)  # fmt: skip
        lat, lon = lat - reference[0], lon - reference[1]  # T= is relative to the reference
        alt = -rows["down_m"].to_numpy(dtype=float)
        roll, pitch, yaw = attitude_deg(rows)
        t = rows["t_s"].to_numpy(dtype=float)
        text[obj] = {
            float(t[k]): f"T={lon[k]:.7f}|{lat[k]:.7f}|{alt[k]:.2f}|{roll[k]:.1f}|"
            f"{pitch[k]:.1f}|{yaw[k]:.1f}"
            for k in range(len(t))
        }
    volume = flight.encounter.well_clear if flight.encounter is not None else None
    nmac = flight.encounter.nmac if flight.encounter is not None else None
    events = _nmac_events(per, nmac) if nmac is not None else {}
    first: set[str] = set()
    for now in sorted({float(x) for x in s["t_s"]}):
        lines.append(f"#{now:g}")
        for obj in objects:
            if now not in text[obj]:
                continue
            line = f"{ids[obj]},{text[obj][now]}"
            if obj not in first:
                first.add(obj)
                line += "," + _acmi_props(obj, flight.equipage, volume)
            lines.append(line)
        for intruder in events.get(now, []):
            lines.append(f"0,Event=Message|{ids[OWNSHIP]}|{ids[intruder]}|NMAC with "
                         f"{_acmi_text(intruder)}")  # fmt: skip
    return "\n".join(lines) + "\n"


def _acmi_text(value: str) -> str:
    return value.replace("\\", "\\\\").replace(",", "\\,")


def _acmi_props(obj: str, equipage: str, well_clear: Any) -> str:
    if obj == OWNSHIP:
        props = [f"Name=Aerosonde ({_acmi_text(equipage)})", "Type=Air+FixedWing",
                 "Color=Blue", "CallSign=ownship"]  # fmt: skip
        if well_clear is not None:
            props += [f"EngagementRange={well_clear.horizontal_m:g}",
                      f"VerticalEngagementRange={well_clear.vertical_m:g}"]  # fmt: skip
        return ",".join(props)
    return f"Name={_acmi_text(obj)},Type=Air+FixedWing,Color=Red,CallSign={_acmi_text(obj)}"


def _nmac_events(per: dict[str, pd.DataFrame], nmac: Any) -> dict[float, list[str]]:
    """time -> the intruders entering the NMAC volume at that time."""
    own = per[OWNSHIP][["t_s", "north_m", "east_m", "down_m"]]
    out: dict[float, list[str]] = {}
    for obj, rows in per.items():
        if obj == OWNSHIP:
            continue
        joined = rows.merge(own, on="t_s", suffixes=("", "_own")).set_index("t_s")
        h = np.hypot((joined["north_m"] - joined["north_m_own"]).to_numpy(dtype=float),
                     (joined["east_m"] - joined["east_m_own"]).to_numpy(dtype=float))  # fmt: skip
        v = (joined["down_m"] - joined["down_m_own"]).to_numpy()
        inside = (np.abs(h) < nmac.horizontal_m) & (np.abs(v) < nmac.vertical_m)
        entering = inside & ~np.concatenate([[False], inside[:-1]])
        for t in joined.index.to_numpy(dtype=float)[entering]:
            out.setdefault(float(t), []).append(obj)
    return out


FORMATS = {"csv": to_csv, "daa": to_daa}


def export_text(
    flight: Flight, fmt: str, reference: tuple[float, float] = DEFAULT_REFERENCE
) -> str:
    """The flight in format fmt (csv, daa or acmi)."""
    if fmt == "acmi":
        return to_acmi(flight, reference)
    if fmt not in FORMATS:
        raise ExportError("<export>", "format", f"expected csv, daa or acmi, got {fmt!r}")
    return FORMATS[fmt](flight)
