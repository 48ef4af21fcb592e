"""A flown run in the field's formats: csv, DAIDALUS state files (.daa), Tacview ACMI 2.2.

`load_flight(run_dir, ...)` reads one encounter flown under one equipage from a run directory:
a batch's (its tracks, 1 Hz) or a `wellclear run`'s (trajectory.csv, ~10 Hz). The ownship is
the flown (JSBSim) ownship; its velocity is the central difference of its positions (one-sided
at the ends), so velocities agree with positions. The intruders' states come from the
encounter the manifest records (`states_at`: exact for kinematic and tabulated intruders): a
batch's files, or its model's encounter sampled again from the model's record, of either kind
(`encounters.model_check.model_from_record`); when it cannot be rebuilt (an MIT LL parameter
file moved or changed), from their stored positions as the ownship's.

The ownship's attitude is JSBSim's Euler angles (phi, theta, psi) as the loop recorded them;
a run directory written before the loop recorded them gives the track's instead (see
`attitude_deg`), as do the intruders (point masses). A batch's tracks hold each planning
cycle's avoidance waypoints (object `reports.rundir.schema.WAYPOINT_OBJECT`): `Flight.waypoints`.

`to_csv` is the tidy per-time table the other two are built from; `to_daa` writes DAIDALUS's
local Euclidean columns in SI units (x east, y north, z up, the ownship first in every time
step); `to_acmi` writes Tacview's text format about a reference point: the one given, else the
encounter's `[reference]`, else latitude 0, longitude 0, altitude 0 (the point the JSBSim
ownship itself flies about, see harness.flight.ownship); `acmi_zip` wraps it as Tacview's
`.zip.acmi`.
"""

from __future__ import annotations

import io
import math
import os
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from encounters.errors import InputError
from encounters.geodesy import lat_lon_deg
from encounters.types import Reference
from reports.rundir.manifest import read_manifest
from reports.rundir.parts import read_parts, read_tracks
from reports.rundir.schema import WAYPOINT_OBJECT

if TYPE_CHECKING:
    from encounters.types import Encounter
    from reports.rundir.manifest import Manifest

OWNSHIP = "ownship"
CSV_COLUMNS = (
    "t_s",
    "object",
    "north_m",
    "east_m",
    "down_m",
    "v_north_mps",
    "v_east_mps",
    "v_down_mps",
    "roll_deg",
    "pitch_deg",
    "heading_deg",
)
# The JSBSim ownship's own reference point (harness.flight.ownship flies about latitude 0,
# longitude 0, the ground at sea level).
DEFAULT_REFERENCE = Reference(0.0, 0.0, 0.0)
# The loop's recorded ownship attitude (JSBSim's phi, theta, psi), in the tracks since it has it.
ATTITUDE_COLUMNS = ("roll_rad", "pitch_rad", "heading_rad")
REFERENCE_TIME = "2026-01-01T00:00:00Z"  # ACMI's ReferenceTime: the encounter's t = 0
BATCH_RATE_HZ = 1.0  # a batch stores its tracks at 1 Hz (harness.batch.runner.TRACK_RATE_HZ)
RUN_RATE_HZ = 10.0  # `wellclear run`'s trajectory.csv records at ~10 Hz
G_MPS2 = 9.80665


class ExportError(InputError):
    """A run directory cannot be exported as asked (source: the directory; field: what)."""


@dataclass(frozen=True)
class Flight:
    """One encounter flown under one equipage: states is CSV_COLUMNS, sorted by time with the
    ownship first at every time; attitude_flown: the ownship's attitude is JSBSim's (else its
    track's); waypoints (t_s, north_m, east_m, down_m): each planning cycle's avoidance
    waypoints at the cycle's time, in order, when the directory stores them (a batch's tracks;
    none for a `wellclear run` directory)."""

    run_dir: Path
    encounter_id: str
    equipage: str
    kind: str
    rate_hz: float
    states: pd.DataFrame
    encounter: Encounter | None
    intruders_exact: bool
    rerun: str = ""
    attitude_flown: bool = False
    waypoints: pd.DataFrame | None = None

    @property
    def reference(self) -> Reference | None:
        """The encounter's own reference point, if it states one."""
        return self.encounter.reference if self.encounter is not None else None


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
    manifest = read_manifest(root)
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
        raise ExportError(
            str(root),
            "rate",
            f"{rate_hz:g} Hz asked, the {manifest.kind} "
            f"directory stores {stored:g} Hz states{hint}",
        )
    ids = sorted(frame["encounter_id"].astype(str).unique())
    if encounter_id is None and len(ids) > 1:
        raise ExportError(
            str(root),
            "encounter",
            f"holds {len(ids)} encounters: name one "
            f"({', '.join(ids[:3])}{', ...' if len(ids) > 3 else ''})",
        )
    eid = encounter_id if encounter_id is not None else ids[0]
    if eid not in ids:
        raise ExportError(str(root), "encounter", f"no encounter {eid!r} is stored here")
    frame = frame[frame["encounter_id"] == eid]
    flown = sorted(frame["equipage"].astype(str).unique())
    if equipage is None:
        equipage = "local-level" if "local-level" in flown else flown[0]
    if equipage not in flown:
        raise ExportError(
            str(root), "equipage", f"{equipage!r} was not flown here (flown: {', '.join(flown)})"
        )
    frame = frame[frame["equipage"] == equipage]
    is_waypoint = frame["object"].astype(str) == WAYPOINT_OBJECT
    waypoints = frame.loc[is_waypoint, ["t_s", "north_m", "east_m", "down_m"]]
    states, exact, euler = _states(frame[~is_waypoint], encounter, rate_hz)
    return Flight(
        root,
        eid,
        equipage,
        manifest.kind,
        rate_hz,
        states,
        encounter,
        exact,
        rerun,
        euler,
        waypoints.reset_index(drop=True),
    )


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
    tracks = read_tracks(root, [encounter_id] if encounter_id is not None else None)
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
    """Encounter `index` sampled again from the model the manifest records (either kind:
    encounters.model_check.model_from_record; an MIT LL model's parameter file must have the
    recorded sha256, else InputError)."""
    from encounters.model_check import model_from_record
    from encounters.random_model import sample

    return sample(manifest.spec.seed, index, model_from_record(model, "manifest.json"))


def _seed_of(root: Path, index: int) -> int | None:
    rows = read_parts(root, columns=["seed"])  # the keys and the seeds, not every column
    if "seed" not in rows or "batch_index" not in rows:
        return None
    hit = rows.loc[rows["batch_index"] == index, "seed"].dropna().to_list()
    return int(hit[0]) if hit else None


def _states(
    frame: pd.DataFrame, encounter: Encounter | None, rate_hz: float
) -> tuple[pd.DataFrame, bool, bool]:
    """(states on the rate_hz grid, intruders exact, the ownship's attitude JSBSim's)."""
    step = 1.0 / rate_hz
    out = []
    specs = {str(i.id): i for i in encounter.intruders} if encounter is not None else {}
    objects = [OWNSHIP, *sorted(o for o in frame["object"].astype(str).unique() if o != OWNSHIP)]
    exact = bool(specs)
    flown = False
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
        table = pd.DataFrame(
            {
                "t_s": t_grid,
                "object": obj,
                "north_m": pos[:, 0],
                "east_m": pos[:, 1],
                "down_m": pos[:, 2],
                "v_north_mps": vel[:, 0],
                "v_east_mps": vel[:, 1],
                "v_down_mps": vel[:, 2],
            }
        )
        roll, pitch, heading = attitude_deg(table)
        if obj == OWNSHIP and set(ATTITUDE_COLUMNS) <= set(rows.columns):
            euler = rows[list(ATTITUDE_COLUMNS)].to_numpy(dtype=float)[on]
            if len(euler) and np.isfinite(euler).all():
                flown = True
                roll, pitch = np.degrees(euler[:, 0]), np.degrees(euler[:, 1])
                heading = np.mod(np.degrees(euler[:, 2]), 360.0)
        out.append(table.assign(roll_deg=roll, pitch_deg=pitch, heading_deg=heading))
    states = pd.concat(out, ignore_index=True)
    states["_own"] = states["object"] != OWNSHIP
    states = states.sort_values(["t_s", "_own"], kind="stable").drop(columns="_own")
    return states.reset_index(drop=True), exact, flown


def _derivative(t: np.ndarray, pos: np.ndarray) -> np.ndarray:
    if len(t) < 2:
        return np.zeros_like(pos)
    out: np.ndarray = np.gradient(pos, t, axis=0, edge_order=1)
    return out


# ---- writers -------------------------------------------------------------------------------


def to_csv(flight: Flight) -> str:
    """The tidy table: one row per object and time, the ownship first at every time."""
    return flight.states[list(CSV_COLUMNS)].to_csv(index=False, float_format="%.4f")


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
    cols = [
        s[c].to_numpy(dtype=float)
        for c in ("east_m", "north_m", "down_m", "v_east_mps", "v_north_mps", "v_down_mps", "t_s")
    ]
    names = s["object"].astype(str).map(_daa_name).to_numpy()
    for k in range(len(s)):
        x, y, d, vx, vy, vd, t = (c[k] for c in cols)
        lines.append(
            f"{names[k]}, {x:.4f}, {y:.4f}, {-d:.4f}, {vx:.4f}, {vy:.4f}, {-vd:.4f}, {t:.4f}"
        )
    return "\n".join(lines) + "\n"


def _daa_name(name: str) -> str:
    """DAIDALUS splits fields on commas and blanks: a name holds neither."""
    return "".join("_" if c in ", \t" else c for c in name)


def attitude_deg(states: pd.DataFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(roll, pitch, yaw) in degrees from an object's track: yaw the course, pitch the flight
    path angle, roll the coordinated-turn bank atan(V chi_dot / g): the track's, not an
    airframe's (the intruders', and the ownship's when its Euler angles are not stored)."""
    t = states["t_s"].to_numpy(dtype=float)
    vn, ve, vd = (
        states[c].to_numpy(dtype=float) for c in ("v_north_mps", "v_east_mps", "v_down_mps")
    )
    ground = np.hypot(vn, ve)
    chi = np.unwrap(np.arctan2(ve, vn))
    chi_dot = np.gradient(chi, t) if len(t) > 1 else np.zeros_like(t)
    roll = np.degrees(np.arctan(ground * chi_dot / G_MPS2))
    pitch = np.degrees(np.arctan2(-vd, ground))
    yaw = np.degrees(np.mod(chi, 2 * math.pi))
    return roll, pitch, yaw


def to_acmi(flight: Flight, reference: Reference | None = None) -> str:
    """Tacview ACMI 2.2 text about reference (else the encounter's, else DEFAULT_REFERENCE):
    the ownship (blue; roll, pitch and yaw JSBSim's, or its track's; the well-clear volume as
    its engagement range and the NMAC volume as its second one), each intruder (red), each
    planning cycle's avoidance waypoints as linked waypoint markers (green, replaced by the
    next cycle's), and a message event where an intruder enters the well-clear and the NMAC
    volume."""
    ref = reference or flight.reference or DEFAULT_REFERENCE
    origin = (ref.latitude_deg, ref.longitude_deg)
    s = flight.states
    attitude = "JSBSim's Euler angles" if flight.attitude_flown else "its track's"
    lines = [
        "FileType=text/acmi/tacview",
        "FileVersion=2.2",
        f"0,ReferenceTime={REFERENCE_TIME}",
        f"0,ReferenceLatitude={origin[0]:.6f},ReferenceLongitude={origin[1]:.6f}",
        f"0,Title=wellclear {_acmi_text(flight.encounter_id)} ({_acmi_text(flight.equipage)})",
        "0,DataSource=wellclear,DataRecorder=wellclear export",
        f"0,Comments=NED metres about latitude {origin[0]:g}\\, longitude {origin[1]:g}\\, "
        f"ground altitude {ref.altitude_m:g} m; states at {flight.rate_hz:g} Hz; the ownship's "
        f"attitude {attitude}; the volumes (cylinders) drawn as Tacview's engagement ovoids",
    ]
    objects = list(dict.fromkeys(s["object"].astype(str)))
    ids = {obj: format(0x100 + i, "x") for i, obj in enumerate(objects)}
    per: dict[str, pd.DataFrame] = {o: s[s["object"].astype(str) == o] for o in objects}
    text: dict[str, dict[float, str]] = {}
    for obj, rows in per.items():
        lon, lat, alt = _acmi_position(rows, ref)
        if {"roll_deg", "pitch_deg", "heading_deg"} <= set(rows.columns):
            roll, pitch, yaw = (
                rows[c].to_numpy(dtype=float) for c in ("roll_deg", "pitch_deg", "heading_deg")
            )
        else:  # states built without them
            roll, pitch, yaw = attitude_deg(rows)
        t = rows["t_s"].to_numpy(dtype=float)
        text[obj] = {
            float(t[k]): f"T={lon[k]:.7f}|{lat[k]:.7f}|{alt[k]:.2f}|{roll[k]:.1f}|"
            f"{pitch[k]:.1f}|{yaw[k]:.1f}"
            for k in range(len(t))
        }
    enc = flight.encounter
    volumes = (enc.well_clear, enc.nmac) if enc is not None else None
    events: dict[float, list[str]] = {}
    if enc is not None:
        for label, volume in (("loss of well clear", enc.well_clear), ("NMAC", enc.nmac)):
            for t_event, intruders in _entry_events(per, volume).items():
                events.setdefault(t_event, []).extend(
                    f"0,Event=Message|{ids[OWNSHIP]}|{ids[i]}|{label} with {_acmi_text(i)}"
                    for i in intruders
                )
    markers = _waypoint_markers(flight.waypoints, ref)
    first: set[str] = set()
    times = {float(x) for x in s["t_s"]} | set(markers)
    for now in sorted(times):
        lines.append(f"#{now:g}")
        for obj in objects:
            if now not in text[obj]:
                continue
            line = f"{ids[obj]},{text[obj][now]}"
            if obj not in first:
                first.add(obj)
                line += "," + _acmi_props(obj, flight.equipage, volumes)
            lines.append(line)
        lines += markers.get(now, [])
        lines += events.get(now, [])
    return "\n".join(lines) + "\n"


def _acmi_position(rows: pd.DataFrame, ref: Reference) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """T='s longitude, latitude (relative to the reference, as ACMI adds it back) and altitude
    (m above mean sea level) of NED rows."""
    origin = (ref.latitude_deg, ref.longitude_deg)
    lat, lon = lat_lon_deg(
        rows["north_m"].to_numpy(dtype=float), rows["east_m"].to_numpy(dtype=float), origin
    )
    alt = ref.altitude_m - rows["down_m"].to_numpy(dtype=float)
    return lon - origin[1], lat - origin[0], alt


WAYPOINT_ID0 = 0x10000  # the markers' object ids, one a marker, never reused


def _waypoint_markers(waypoints: pd.DataFrame | None, ref: Reference) -> dict[float, list[str]]:
    """time -> the lines that replace the last planning cycle's markers by this cycle's (a
    cycle that plans the same waypoints again leaves them)."""
    if waypoints is None or waypoints.empty:
        return {}
    out: dict[float, list[str]] = {}
    shown: list[str] = []
    last: np.ndarray | None = None
    next_id = WAYPOINT_ID0
    for t_cycle, cycle in waypoints.groupby("t_s", sort=True):
        ned = cycle[["north_m", "east_m", "down_m"]].to_numpy(dtype=float)
        if last is not None and last.shape == ned.shape and np.allclose(last, ned, atol=0.01):
            continue
        last = ned
        lines = [f"-{old}" for old in shown]
        lon, lat, alt = _acmi_position(cycle, ref)
        shown = [format(next_id + k, "x") for k in range(len(cycle))]
        next_id += len(cycle)
        for k, oid in enumerate(shown):
            link = f",Next={shown[k + 1]}" if k + 1 < len(shown) else ""
            lines.append(
                f"{oid},T={lon[k]:.7f}|{lat[k]:.7f}|{alt[k]:.2f},"
                f"Type=Navaid+Static+Waypoint,Name=avoidance waypoint {k + 1},"
                f"Color=Green{link}"
            )
        out[float(t_cycle)] = lines  # type: ignore[arg-type]
    return out


def _acmi_text(value: str) -> str:
    return value.replace("\\", "\\\\").replace(",", "\\,")


def _acmi_props(obj: str, equipage: str, volumes: tuple[Any, Any] | None) -> str:
    if obj == OWNSHIP:
        props = [
            f"Name=Aerosonde ({_acmi_text(equipage)})",
            "Type=Air+FixedWing",
            "Color=Blue",
            "CallSign=ownship",
        ]
        if volumes is not None:
            well_clear, nmac = volumes
            props += [
                "EngagementMode=1",
                f"EngagementRange={well_clear.horizontal_m:g}",
                f"VerticalEngagementRange={well_clear.vertical_m:g}",
                "EngagementMode2=1",
                f"EngagementRange2={nmac.horizontal_m:g}",
                f"VerticalEngagementRange2={nmac.vertical_m:g}",
            ]
        return ",".join(props)
    return f"Name={_acmi_text(obj)},Type=Air+FixedWing,Color=Red,CallSign={_acmi_text(obj)}"


def _entry_events(per: dict[str, pd.DataFrame], volume: Any) -> dict[float, list[str]]:
    """time -> the intruders entering the volume (about the ownship) at that time."""
    own = per[OWNSHIP][["t_s", "north_m", "east_m", "down_m"]]
    out: dict[float, list[str]] = {}
    for obj, rows in per.items():
        if obj == OWNSHIP:
            continue
        joined = rows.merge(own, on="t_s", suffixes=("", "_own")).set_index("t_s")
        h = np.hypot(
            (joined["north_m"] - joined["north_m_own"]).to_numpy(dtype=float),
            (joined["east_m"] - joined["east_m_own"]).to_numpy(dtype=float),
        )
        v = (joined["down_m"] - joined["down_m_own"]).to_numpy()
        inside = (np.abs(h) < volume.horizontal_m) & (np.abs(v) < volume.vertical_m)
        entering = inside & ~np.concatenate([[False], inside[:-1]])
        for t in joined.index.to_numpy(dtype=float)[entering]:
            out.setdefault(float(t), []).append(obj)
    return out


def acmi_zip(text: str, member: str) -> bytes:
    """Tacview's zipped ACMI (`.zip.acmi`): a zip archive holding the text as one file named
    member (deflated; dated the ACMI's reference time, so the same flight gives the same
    bytes)."""
    info = zipfile.ZipInfo(member, date_time=(2026, 1, 1, 0, 0, 0))
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = 0o644 << 16
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        archive.writestr(info, text.encode("utf-8"))
    return buffer.getvalue()


FORMATS = {"csv": to_csv, "daa": to_daa}


def export_text(flight: Flight, fmt: str, reference: Reference | None = None) -> str:
    """The flight in format fmt (csv, daa or acmi)."""
    if fmt == "acmi":
        return to_acmi(flight, reference)
    if fmt not in FORMATS:
        raise ExportError("<export>", "format", f"expected csv, daa or acmi, got {fmt!r}")
    return FORMATS[fmt](flight)
