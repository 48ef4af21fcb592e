"""The peer, side by side: sampled encounters flown in TU Delft's BlueSky and by `wellclear batch`.

    python benchmarks/peer_bluesky.py                      # 50 encounters of seed 5, 2 rounds
    python benchmarks/peer_bluesky.py --n 10 --rounds 2    # smaller
    python benchmarks/peer_bluesky.py --markdown           # the table for docs/performance.md
    python benchmarks/peer_bluesky.py --install            # make BlueSky's own venv first

BlueSky runs in a virtual environment of its own (never wellclear's): by default
$XDG_CACHE_HOME/wellclear/bluesky-venv (~/.cache/...), which --install creates with
`pip install bluesky-simulator`; or --bluesky-python PATH names another interpreter. Without it
the script prints one line saying how to install it and exits 0.

`wellclear sample --n N --seed S` writes the encounters; each is rebuilt as BlueSky stack
commands (`rebuild`): the ownship a point mass at its start state and speed, its mission as
waypoints (LNAV), each intruder at its start state with its vertical rate. Positions go from the
encounter's NED metres to latitude and longitude on BlueSky's sphere (radius 6371 km) about a
reference point, speeds from true to calibrated airspeed (ISA, as BlueSky's CRE wants), and
back again for the verdicts. Encounters with scripted maneuvers or tabulated tracks are not
rebuilt (listed as skipped): `wellclear sample`'s default model writes neither.

Flown, in one run and in alternating order per round (forward, then backward):
  BlueSky, one sim per encounter   one process; the sim reset and the pair created for each
  BlueSky, all pairs in one sim    one process; pair i placed 0.5 deg from pair i+1
  each with CD&R off and with MVP (statebased detection, MVP resolution, our mvp's protected
  volume and look-ahead; intruders RESOOFF), and `wellclear batch --encounters ...
  --equipage none,mvp --workers W` (default 1 worker: one core, as BlueSky's one process).

Reported: the verdicts per encounter (NMAC 500 ft / 100 ft, loss of well clear 2000 ft /
250 ft, from each sim's own 20 Hz states) against wellclear's, unequipped (CD&R off / none)
and equipped (MVP / mvp); wall seconds per encounter with start-up (the process's wall time /
N; for wellclear the batch's wall time less the other equipage's flights) and flight only
(BlueSky: the stepping, timed in the process; wellclear: the rows' wall_time_s), medians over
the rounds, and the ratios wellclear / BlueSky. The worker half of this file (`worker`) runs
under BlueSky's interpreter and needs only the standard library, numpy and bluesky.
"""

from __future__ import annotations

import argparse
import csv
import datetime
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from encounters.types import Encounter

ROOT = Path(__file__).resolve().parents[1]
FT = 0.3048
KT = 1852.0 / 3600.0
NM = 1852.0
FPM = FT / 60.0
R_EARTH_M = 6371000.0  # BlueSky's sphere (tools.geo.Rearth)
# ISA sea level and troposphere
P0, RHO0, T0, LAPSE, R_AIR = 101325.0, 1.225, 288.15, 0.0065, 287.05287
NMAC_M = (152.4, 30.48)  # 500 ft, 100 ft
WELL_CLEAR_M = (609.6, 76.2)  # 2000 ft, 250 ft
# our mvp's resolver (planner.resolution.ResolutionConfig's defaults): protected volume, m, s
MVP_PROTECTED_M = (609.6 + 50.0, 76.2 + 15.0)
MVP_LOOK_AHEAD_S = 60.0
BANK_LIMIT_DEG = 30.0  # the Aerosonde's (aircraft/aerosonde/aircraft.toml)
SINGLE_REF = (52.0, 4.0)  # BlueSky's home area
BATCH_SPACING_DEG = 0.5  # 55 km between pairs: far beyond any detection range
BATCH_ROWS = 40  # pairs per column of latitudes (40 to 59.5 deg)
RUNS = (
    "bluesky-single-off",
    "bluesky-single-mvp",
    "bluesky-batched-off",
    "bluesky-batched-mvp",
    "wellclear",
)


def default_venv() -> Path:
    cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return cache / "wellclear" / "bluesky-venv"


def skip_line(venv: Path) -> str:
    return (
        f"peer_bluesky: skipped: BlueSky is not installed (install it into its own venv: "
        f"python -m venv {venv} && {venv}/bin/pip install bluesky-simulator, or run this "
        f"script with --install; or give --bluesky-python PATH)"
    )


# --- the rebuild: pure, no BlueSky -------------------------------------------------------


def isa(altitude_m: float) -> tuple[float, float]:
    """ISA troposphere: pressure (Pa) and density (kg/m^3) at a geometric altitude."""
    t = T0 - LAPSE * altitude_m
    rho = RHO0 * (t / T0) ** 4.256848030018761
    return rho * R_AIR * t, rho


def tas_to_cas(tas_mps: float, altitude_m: float) -> float:
    """True to calibrated airspeed (compressible, ISA), as BlueSky's CRE and ADDWPT take it."""
    p, rho = isa(altitude_m)
    qc = p * ((1.0 + rho * tas_mps * tas_mps / (7.0 * p)) ** 3.5 - 1.0)
    return math.sqrt(7.0 * P0 / RHO0 * ((qc / P0 + 1.0) ** (2.0 / 7.0) - 1.0))


def cas_to_tas(cas_mps: float, altitude_m: float) -> float:
    p, rho = isa(altitude_m)
    qc = P0 * ((1.0 + RHO0 * cas_mps * cas_mps / (7.0 * P0)) ** 3.5 - 1.0)
    return math.sqrt(7.0 * p / rho * ((1.0 + qc / p) ** (2.0 / 7.0) - 1.0))


def ned_to_latlon(north_m: float, east_m: float, ref: tuple[float, float]) -> tuple[float, float]:
    lat0, lon0 = ref
    lat = lat0 + math.degrees(north_m / R_EARTH_M)
    lon = lon0 + math.degrees(east_m / (R_EARTH_M * math.cos(math.radians(lat0))))
    return lat, lon


def latlon_to_ned(lat: Any, lon: Any, ref: tuple[float, float]) -> tuple[Any, Any]:
    """The inverse of ned_to_latlon (floats or numpy arrays)."""
    lat0, lon0 = ref
    north = (lat - lat0) * (math.pi / 180.0) * R_EARTH_M
    east = (lon - lon0) * (math.pi / 180.0) * R_EARTH_M * math.cos(math.radians(lat0))
    return north, east


class NotRebuilt(ValueError):
    """An encounter BlueSky's commands here cannot express (tracks, wind, a turn the long way)."""


G0 = 9.80665  # BlueSky's g
AX = "#AX"  # not BlueSky's: the worker sets that aircraft's perf.axmax (m/s^2), no command does


@dataclass(frozen=True)
class Pair:
    """One encounter rebuilt: its aircraft ids, reference point, duration and commands."""

    encounter_id: str
    ownship: str
    intruders: tuple[str, ...]
    ref: tuple[float, float]
    duration_s: float
    commands: tuple[tuple[float, str], ...]  # (time s, stack command), in time order
    speeds: tuple[tuple[str, float], ...]  # each aircraft's true airspeed, m/s, to check

    def to_dict(self) -> dict[str, Any]:
        return {
            "encounter_id": self.encounter_id,
            "ownship": self.ownship,
            "intruders": list(self.intruders),
            "ref": list(self.ref),
            "duration_s": self.duration_s,
            "commands": [list(c) for c in self.commands],
            "speeds": [list(s) for s in self.speeds],
        }


def rebuild(encounter: Encounter, prefix: str, ref: tuple[float, float]) -> Pair:
    """The encounter as BlueSky stack commands: aircraft ids prefix + "O" (the ownship) and
    prefix + "I1", "I2", ... (the intruders), about the reference point `ref` (lat, lon)."""
    env = encounter.environment
    if any(env.wind_ned) or env.turbulence is not None:
        raise NotRebuilt(f"{encounter.id}: wind or turbulence")
    own = encounter.ownship
    n, e, d = own.position_ned
    alt = -d
    lat, lon = ned_to_latlon(n, e, ref)
    ownship = f"{prefix}O"
    cas = tas_to_cas(own.airspeed_mps, alt)
    commands = [
        f"CRE {ownship} UAS {lat:.9f} {lon:.9f} {math.degrees(own.heading_rad) % 360.0:.6f} "
        f"{alt / FT:.4f} {cas / KT:.5f}",
        f"BANK {ownship} {BANK_LIMIT_DEG:g}",
    ]
    for wn, we, wd in own.waypoints_ned:
        wlat, wlon = ned_to_latlon(wn, we, ref)
        wcas = tas_to_cas(own.airspeed_mps, -wd)
        commands.append(f"ADDWPT {ownship} {wlat:.9f} {wlon:.9f} {-wd / FT:.4f} {wcas / KT:.5f}")
    commands.append(f"LNAV {ownship} ON")
    speeds = [(ownship, own.airspeed_mps)]
    timed: list[tuple[float, str]] = []
    intruders = []
    for k, intruder in enumerate(encounter.intruders, start=1):
        if intruder.track is not None:
            raise NotRebuilt(f"{encounter.id}: {intruder.id} flies a tabulated track")
        acid = f"{prefix}I{k}"
        intruders.append(acid)
        speeds.append((acid, intruder.speed_mps))
        n, e, d = intruder.position_ned
        alt = -d
        lat, lon = ned_to_latlon(n, e, ref)
        # the intruder's speed is over the ground; in still air that is its true airspeed
        cas = tas_to_cas(intruder.speed_mps, alt)
        commands.append(
            f"CRE {acid} UAS {lat:.9f} {lon:.9f} {math.degrees(intruder.heading_rad) % 360.0:.6f} "
            f"{alt / FT:.4f} {cas / KT:.5f}"
        )
        vr = intruder.vertical_rate_mps
        if vr != 0.0:
            # a target beyond the flight's end, at the intruder's rate
            target = alt + vr * (encounter.duration_s + 60.0)
            commands.append(f"ALT {acid} {target / FT:.4f} {vr / FPM:.4f}")
        for m in intruder.maneuvers:
            timed.extend(maneuver_commands(encounter.id, acid, intruder, m))
    timed = [(0.0, c) for c in commands] + sorted(timed, key=lambda tc: tc[0])
    return Pair(
        encounter.id,
        ownship,
        tuple(intruders),
        ref,
        encounter.duration_s,
        tuple(timed),
        tuple(speeds),
    )


def maneuver_commands(
    encounter_id: str, acid: str, intruder: Any, m: Any
) -> list[tuple[float, str]]:
    """One maneuver as timed commands, from the intruder's own state at its start (the
    encounter's closed-form motion): a turn as the bank giving its rate at that speed and
    the target heading (BlueSky turns the short way: a longer turn is not rebuilt), a climb
    or descent as the target altitude at its rate, a speed change as the target's CAS at
    that altitude with the acceleration."""
    (pos,), (vel,) = intruder.states_at([m.start_s])
    speed = math.hypot(vel[0], vel[1])
    heading = math.atan2(vel[1], vel[0])
    alt = -float(pos[2])
    out: list[tuple[float, str]] = []
    if m.turn_rate_rad_s is not None and m.target_heading_rad is not None:
        sign = 1.0 if m.turn_rate_rad_s > 0 else -1.0
        angle = (sign * (m.target_heading_rad - heading)) % (2.0 * math.pi)
        if angle > math.pi + 1e-9 and angle < 2.0 * math.pi - 1e-9:
            raise NotRebuilt(f"{encounter_id}: {intruder.id} turns {math.degrees(angle):.0f} deg")
        if 1e-9 < angle < 2.0 * math.pi - 1e-9:
            bank = math.degrees(math.atan(abs(m.turn_rate_rad_s) * speed / G0))
            out.append((m.start_s, f"BANK {acid} {bank:.5f}"))
            target = math.degrees(m.target_heading_rad) % 360.0
            out.append((m.start_s, f"HDG {acid} {target:.6f}"))
    if m.vertical_speed_mps is not None and m.target_altitude_m is not None:
        delta = m.target_altitude_m - alt
        if abs(delta) > 1e-6:
            vs = math.copysign(m.vertical_speed_mps, delta)
            out.append((m.start_s, f"ALT {acid} {m.target_altitude_m / FT:.4f} {vs / FPM:.4f}"))
    if m.acceleration_mps2 is not None and m.target_speed_mps is not None:
        out.append((m.start_s, f"{AX} {acid} {m.acceleration_mps2:.6f}"))
        cas = tas_to_cas(m.target_speed_mps, alt)
        out.append((m.start_s, f"SPD {acid} {cas / KT:.5f}"))
    return out


def settings_commands(equipped: bool, pairs: Sequence[Pair]) -> list[str]:
    """CD&R off, or MVP with our mvp's protected volume and look-ahead, intruders not
    resolving (they fly their script, as in wellclear)."""
    if not equipped:
        return ["ASAS OFF"]
    out = [
        "ASAS ON",
        "RESO MVP",
        f"ZONER {MVP_PROTECTED_M[0] / NM:.6f}",
        f"ZONEDH {MVP_PROTECTED_M[1] / FT:.4f}",
        f"DTLOOK {MVP_LOOK_AHEAD_S:g}",
    ]
    out += [f"RESOOFF {acid}" for pair in pairs for acid in pair.intruders]
    return out


def scenario_text(commands: Iterable[tuple[float, str]]) -> str:
    """A BlueSky scenario file: each command at its time (HH:MM:SS.hh>CMD); our #AX lines
    stay as comments (a scenario cannot set an acceleration limit)."""
    lines = []
    for t_s, command in commands:
        h, rest = divmod(round(t_s, 2), 3600.0)
        m, s = divmod(rest, 60.0)
        stamp = f"{int(h):02d}:{int(m):02d}:{s:05.2f}"
        lines.append(f"# {stamp} {command}" if command.startswith(AX) else f"{stamp}>{command}")
    return "".join(line + "\n" for line in lines)


def single_ref() -> tuple[float, float]:
    return SINGLE_REF


def batched_ref(index: int) -> tuple[float, float]:
    return (
        40.0 + BATCH_SPACING_DEG * (index % BATCH_ROWS),
        SINGLE_REF[1] + BATCH_SPACING_DEG * (index // BATCH_ROWS),
    )


# --- the verdicts: pure --------------------------------------------------------------------


def inside(horizontal_m: Any, vertical_m: Any, volume: tuple[float, float]) -> Any:
    """Strictly inside a cylinder (encounters.types.Volume.contains' rule), element-wise."""
    return (abs(horizontal_m) < volume[0]) & (abs(vertical_m) < volume[1])


def verdicts(horizontal_m: Sequence[float], vertical_m: Sequence[float]) -> dict[str, Any]:
    """NMAC and loss of well clear over one intruder's samples (the same instants)."""
    nmac = any(inside(h, v, NMAC_M) for h, v in zip(horizontal_m, vertical_m, strict=True))
    lowc = any(inside(h, v, WELL_CLEAR_M) for h, v in zip(horizontal_m, vertical_m, strict=True))
    return {"nmac": bool(nmac), "lowc": bool(lowc), "min_horizontal_m": float(min(horizontal_m))}


def combine(per_intruder: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """An encounter's verdict: NMAC (LoWC) with any intruder."""
    return {
        "nmac": any(v["nmac"] for v in per_intruder),
        "lowc": any(v["lowc"] for v in per_intruder),
        "min_horizontal_m": min(v["min_horizontal_m"] for v in per_intruder),
    }


def agreement(ours: dict[str, dict[str, Any]], theirs: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Per verdict: how many of the encounters both flew agree, and the ids that do not."""
    ids = sorted(set(ours) & set(theirs))
    out: dict[str, Any] = {"n": len(ids)}
    for key in ("nmac", "lowc"):
        differ = [i for i in ids if bool(ours[i][key]) != bool(theirs[i][key])]
        out[key] = {
            "agree": len(ids) - len(differ),
            "differ": differ,
            "ours": sum(bool(ours[i][key]) for i in ids),
            "theirs": sum(bool(theirs[i][key]) for i in ids),
        }
    return out


# --- the worker: runs under BlueSky's interpreter ----------------------------------------


def worker(job_path: Path, result_path: Path) -> None:
    """Fly the job's pairs in BlueSky, one sim each ("single") or all in one ("batched")."""
    t_start = time.perf_counter()
    job = json.loads(job_path.read_text())
    import bluesky as bs
    import numpy as np

    workdir = Path(job["workdir"])
    workdir.mkdir(parents=True, exist_ok=True)
    config = workdir / "peer.cfg"
    if not config.exists():
        from bluesky.pathfinder import resource

        default = Path(str(resource("default.cfg")))
        text = default.read_text()
        # point masses without an envelope: our aircraft fly at 15-75 m/s, below any
        # performance model's airliner
        text = text.replace("performance_model = 'openap'", "performance_model = 'perfbase'")
        config.write_text(text)
    bs.init(mode="sim", detached=True, configfile=str(config), workdir=str(workdir))
    t_ready = time.perf_counter()
    pairs = [
        Pair(
            p["encounter_id"],
            p["ownship"],
            tuple(p["intruders"]),
            tuple(p["ref"]),
            p["duration_s"],
            tuple((t, c) for t, c in p["commands"]),
            tuple((a, s) for a, s in p["speeds"]),
        )
        for p in job["pairs"]
    ]
    equipped = bool(job["equipped"])
    flight_s = 0.0
    results: dict[str, Any] = {}
    tas_error = 0.0  # m/s

    def fly(group: list[Pair]) -> float:
        nonlocal tas_error
        for c in settings_commands(equipped, group):
            bs.stack.stack(c)
        pending = sorted((tc for pair in group for tc in pair.commands), key=lambda tc: tc[0])
        index: dict[str, int] = {}

        def due(t: float) -> None:
            while pending and pending[0][0] <= t + 1e-9:
                command = pending.pop(0)[1]
                if command.startswith(AX):
                    _, acid, value = command.split()
                    bs.traf.perf.axmax[index[acid]] = float(value)
                else:
                    bs.stack.stack(command)

        t0 = time.perf_counter()
        while pending and pending[0][0] <= 1e-9 and not pending[0][1].startswith(AX):
            bs.stack.stack(pending.pop(0)[1])
        bs.sim.step()
        index.update({acid: i for i, acid in enumerate(bs.traf.id)})
        own = np.array([index[p.ownship] for p in group for _ in p.intruders])
        intr = np.array([index[a] for p in group for a in p.intruders])
        refs = np.array([p.ref for p in group for _ in p.intruders])
        ends = np.array([p.duration_s for p in group for _ in p.intruders])
        cos0 = np.cos(np.radians(refs[:, 0]))
        # the CAS given to CRE must come out as the encounter's true airspeed
        tas_error = max(
            [tas_error]
            + [abs(float(bs.traf.tas[index[a]]) - s) for p in group for a, s in p.speeds]
        )
        hs, vs = [], []
        end = max(p.duration_s for p in group)
        while True:
            t = bs.sim.simt
            lat, lon, alt = bs.traf.lat, bs.traf.lon, bs.traf.alt
            dn = (lat[intr] - lat[own]) * (math.pi / 180.0) * R_EARTH_M
            de = (lon[intr] - lon[own]) * (math.pi / 180.0) * R_EARTH_M * cos0
            h = np.hypot(dn, de)
            v = alt[intr] - alt[own]
            live = t <= ends + 1e-9
            hs.append(np.where(live, h, np.inf))
            vs.append(np.where(live, v, np.inf))
            if t >= end - 1e-9:
                break
            due(t)
            bs.sim.step()
        elapsed = time.perf_counter() - t0
        h_all, v_all = np.array(hs), np.array(vs)
        k = 0
        for pair in group:
            per = []
            for _ in pair.intruders:
                per.append(verdicts(h_all[:, k].tolist(), v_all[:, k].tolist()))
                k += 1
            results[pair.encounter_id] = combine(per)
        return elapsed

    if job["mode"] == "single":
        for pair in pairs:
            bs.sim.reset()
            flight_s += fly([pair])
    else:
        flight_s += fly(pairs)
    import importlib.metadata

    result_path.write_text(
        json.dumps(
            {
                "verdicts": results,
                "flight_s": flight_s,
                "ready_s": t_ready - t_start,
                "tas_error_mps": tas_error,
                "simdt_s": float(bs.sim.simdt),
                "version": importlib.metadata.version("bluesky-simulator"),
            }
        )
    )


# --- the driver ----------------------------------------------------------------------------


def bluesky_version(python: Path) -> str | None:
    """BlueSky's version under that interpreter, None when it cannot import bluesky."""
    if not python.exists():
        return None
    try:
        done = subprocess.run(
            [
                str(python),
                "-c",
                "import importlib.metadata as m, bluesky; print(m.version('bluesky-simulator'))",
            ],
            capture_output=True,
            text=True,
            timeout=120,
        )
    except (OSError, subprocess.TimeoutExpired):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


def install(venv: Path) -> None:
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    subprocess.run([str(venv / "bin" / "pip"), "install", "-q", "bluesky-simulator"], check=True)


def wellclear(*args: str) -> list[str]:
    return [sys.executable, "-m", "harness.cli", *args]


def project_env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def run_bluesky(python: Path, job: dict[str, Any], work: Path, name: str) -> dict[str, Any]:
    job_path, result_path = work / f"{name}.job.json", work / f"{name}.result.json"
    job_path.write_text(json.dumps(job))
    result_path.unlink(missing_ok=True)
    t0 = time.perf_counter()
    done = subprocess.run(
        [str(python), __file__, "--worker", str(job_path), str(result_path)],
        capture_output=True,
        text=True,
    )
    wall = time.perf_counter() - t0
    if done.returncode != 0 or not result_path.exists():
        tail = (done.stderr or done.stdout).strip().splitlines()[-5:]
        raise RuntimeError(f"BlueSky run {name} failed: " + " | ".join(tail))
    result: dict[str, Any] = json.loads(result_path.read_text())
    result["wall_s"] = wall
    return result


def run_wellclear(
    files: Sequence[Path], ids: Sequence[str], out: Path, workers: int
) -> dict[str, Any]:
    t0 = time.perf_counter()
    done = subprocess.run(
        wellclear(
            "batch",
            "--encounters",
            *map(str, files),
            "--equipage",
            "none,mvp",
            "--workers",
            str(workers),
            "--out",
            str(out),
            "--force",
            "--no-progress",
        ),
        capture_output=True,
        text=True,
        cwd=ROOT,
        env=project_env(),
    )
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise RuntimeError(f"wellclear batch failed: {done.stderr.strip()[-500:]}")
    verdicts_by: dict[str, dict[str, Any]] = {"none": {}, "mvp": {}}
    flight = {"none": 0.0, "mvp": 0.0}
    with open(out / "encounters.csv", newline="") as f:
        for row in csv.DictReader(f):
            eq = row["equipage"]
            flight[eq] += float(row["wall_time_s"])
            verdicts_by[eq][ids[int(row["batch_index"])]] = {
                "nmac": row["nmac"] == "True",
                "lowc": row["lowc"] == "True",
                "min_horizontal_m": float(row["min_horizontal_m"]),
                "status": row["status"],
            }
    return {"wall_s": wall, "flight_s": flight, "verdicts": verdicts_by}


def git_commit() -> str:
    done = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True
    )
    return done.stdout.strip() or "unknown"


def loadavg() -> str:
    try:
        return Path("/proc/loadavg").read_text().split()[0]
    except OSError:
        return "n/a"


def measure(args: argparse.Namespace, python: Path, version: str) -> dict[str, Any]:
    from encounters import load

    work = Path(args.work) if args.work else Path(tempfile.mkdtemp(prefix="peer-bluesky-"))
    work.mkdir(parents=True, exist_ok=True)
    samples = work / "encounters"
    done = subprocess.run(
        wellclear("sample", "--n", str(args.n), "--seed", str(args.seed), "--out", str(samples)),
        capture_output=True,
        text=True,
        cwd=ROOT,
        env=project_env(),
    )
    if done.returncode != 0:
        raise RuntimeError(f"wellclear sample failed: {done.stderr.strip()}")
    files = [samples / f"rnd-{args.seed}-{i}.toml" for i in range(args.n)]
    single: list[Pair] = []
    batched: list[Pair] = []
    flown: list[Path] = []
    skipped: list[str] = []
    for path in files:
        encounter = load(path)
        try:
            single.append(rebuild(encounter, "S", single_ref()))
            batched.append(rebuild(encounter, f"E{len(batched)}", batched_ref(len(batched))))
            flown.append(path)
        except NotRebuilt as why:
            skipped.append(str(why))
    ids = [p.encounter_id for p in single]
    n = len(ids)
    if n == 0:
        raise RuntimeError("no encounter could be rebuilt")
    bs_work = str(default_venv().parent / "bluesky-work")
    jobs = {
        f"bluesky-{mode}-{eq}": {
            "mode": mode,
            "equipped": eq == "mvp",
            "workdir": bs_work,
            "pairs": [p.to_dict() for p in pairs],
        }
        for mode, pairs in (("single", single), ("batched", batched))
        for eq in ("off", "mvp")
    }
    load_before = loadavg()
    rounds: list[dict[str, Any]] = []
    for r in range(args.rounds):
        order = RUNS if r % 2 == 0 else tuple(reversed(RUNS))
        figures: dict[str, Any] = {}
        for name in order:
            if name == "wellclear":
                figures[name] = run_wellclear(flown, ids, work / f"wellclear-{r}", args.workers)
            else:
                figures[name] = run_bluesky(python, jobs[name], work, name)
            print(
                f"round {r + 1}/{args.rounds}: {name} {figures[name]['wall_s']:.1f} s",
                file=sys.stderr,
            )
        rounds.append(figures)
    load_after = loadavg()
    per: dict[str, dict[str, list[float]]] = {}
    for figures in rounds:
        for name in RUNS:
            if name == "wellclear":
                w = figures[name]
                for eq, other in (("none", "mvp"), ("mvp", "none")):
                    d = per.setdefault(f"wellclear-{eq}", {"start": [], "flight": []})
                    d["start"].append((w["wall_s"] - w["flight_s"][other]) / n)
                    d["flight"].append(w["flight_s"][eq] / n)
            else:
                d = per.setdefault(name, {"start": [], "flight": []})
                d["start"].append(figures[name]["wall_s"] / n)
                d["flight"].append(figures[name]["flight_s"] / n)
    medians = {
        k: {"start_s": statistics.median(v["start"]), "flight_s": statistics.median(v["flight"])}
        for k, v in per.items()
    }
    first = rounds[0]
    ours = first["wellclear"]["verdicts"]
    steady = all(f[name]["verdicts"] == first[name]["verdicts"] for f in rounds for name in RUNS)
    agree = {
        "unequipped": {
            mode: agreement(ours["none"], first[f"bluesky-{mode}-off"]["verdicts"])
            for mode in ("single", "batched")
        },
        "equipped": {
            mode: agreement(ours["mvp"], first[f"bluesky-{mode}-mvp"]["verdicts"])
            for mode in ("single", "batched")
        },
    }
    return {
        "date": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "commit": git_commit(),
        "load_before": load_before,
        "load_after": load_after,
        "n": n,
        "seed": args.seed,
        "rounds": args.rounds,
        "workers": args.workers,
        "skipped": skipped,
        "bluesky": version,
        "simdt_s": first["bluesky-single-off"]["simdt_s"],
        "tas_error_mps": max(first[k]["tas_error_mps"] for k in jobs),
        "medians": medians,
        "agreement": agree,
        "verdicts_repeat": steady,
        "ok": {eq: sum(v["status"] == "ok" for v in ours[eq].values()) for eq in ours},
    }


def ratio(a: float, b: float) -> str:
    return f"{a / b:.2f}"


def markdown(result: dict[str, Any], command: str) -> str:
    m = result["medians"]
    n = result["n"]
    rows = [
        (
            "BlueSky, one sim per encounter (CD&R off / MVP)",
            "bluesky-single-off",
            "bluesky-single-mvp",
        ),
        ("BlueSky, the pairs in one sim (off / MVP)", "bluesky-batched-off", "bluesky-batched-mvp"),
        (
            f"wellclear batch, none / mvp ({result['workers']} worker"
            f"{'s' if result['workers'] != 1 else ''})",
            "wellclear-none",
            "wellclear-mvp",
        ),
    ]
    out = [
        f"`{command}`: {n} encounters of `wellclear sample --n {n} --seed {result['seed']}`, "
        f"{result['rounds']} round{'s' if result['rounds'] != 1 else ''} in alternating order, "
        f"medians; BlueSky "
        f"{result['bluesky']} (point masses, no performance envelope, {result['simdt_s']:g} s "
        f"steps). {result['date']}, commit {result['commit']}, load average "
        f"{result['load_before']} before and {result['load_after']} after.",
        "",
        "| run | wall s / encounter, with start-up | flight only |",
        "|---|---|---|",
    ]
    for label, a, b in rows:
        out.append(
            f"| {label} | {m[a]['start_s']:.3f} / {m[b]['start_s']:.3f} | "
            f"{m[a]['flight_s']:.3f} / {m[b]['flight_s']:.3f} |"
        )
    out.append("")
    for eq, other, label in (("none", "off", "unequipped"), ("mvp", "mvp", "equipped")):
        w = m[f"wellclear-{eq}"]
        for mode in ("batched", "single"):
            b = m[f"bluesky-{mode}-{other}"]
            out.append(
                f"- wellclear {eq} / BlueSky {mode} ({label}): flight only "
                f"{ratio(w['flight_s'], b['flight_s'])}, with start-up "
                f"{ratio(w['start_s'], b['start_s'])}."
            )
    out.append("")
    for label, key in (
        ("Unequipped (none against CD&R off)", "unequipped"),
        ("Equipped (our mvp against BlueSky's MVP)", "equipped"),
    ):
        parts = []
        for mode in ("single", "batched"):
            a = result["agreement"][key][mode]
            words = []
            for verdict, name in (("nmac", "NMAC"), ("lowc", "loss of well clear")):
                v = a[verdict]
                words.append(
                    f"{name} {v['agree']}/{a['n']} (ours {v['ours']}, BlueSky's {v['theirs']}"
                    + (f"; differ: {', '.join(v['differ'])}" if v["differ"] else "")
                    + ")"
                )
            parts.append(f"{mode}: " + ", ".join(words))
        out.append(f"- {label}, verdicts agreeing: " + "; ".join(parts) + ".")
    if result["skipped"]:
        out.append(f"- Not rebuilt: {'; '.join(result['skipped'])}.")
    if not result["verdicts_repeat"]:
        out.append("- The verdicts differed between rounds: the first round's are quoted.")
    return "\n".join(out)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=50, help="encounters (default 50)")
    parser.add_argument("--seed", type=int, default=5, help="the sample's seed (default 5)")
    parser.add_argument("--rounds", type=int, default=2, help="rounds, alternating (default 2)")
    parser.add_argument("--workers", type=int, default=1, help="wellclear's workers (default 1)")
    parser.add_argument("--bluesky-python", type=Path, help="an interpreter that has bluesky")
    parser.add_argument(
        "--install", action="store_true", help="create the default BlueSky venv if it is missing"
    )
    parser.add_argument("--work", help="a folder for the samples, jobs and runs (default: new)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--markdown", action="store_true", help="print the table as Markdown")
    parser.add_argument("--worker", nargs=2, metavar=("JOB", "RESULT"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        worker(Path(args.worker[0]), Path(args.worker[1]))
        return 0
    venv = default_venv()
    python = args.bluesky_python or venv / "bin" / "python"
    if args.install and args.bluesky_python is None and bluesky_version(python) is None:
        install(venv)
    version = bluesky_version(python)
    if version is None:
        print(skip_line(venv))
        return 0
    sys.path.insert(0, str(ROOT))
    result = measure(args, python, version)
    command = "python benchmarks/peer_bluesky.py " + " ".join(
        a for a in (argv if argv is not None else sys.argv[1:]) if a not in ("--json", "--markdown")
    )
    if args.json:
        print(json.dumps(result))
    else:
        print(markdown(result, command.strip()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
