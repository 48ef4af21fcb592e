"""Flying a waypoint mission: the JSBSim ownship, its autopilot and the path manager.

`GuidedOwnship` is the guidance step (run the ownship one guidance period, hand the
autopilot the next segment when one has ended) that the closed loop reuses; `fly_mission`
flies a whole mission with it and returns the recorded trajectory.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from aircraft.data import AircraftData
from harness.flight.errors import FlightParameterError
from harness.flight.guidance import (
    DONE,
    LINE,
    ORBIT,
    GuidanceConfig,
    Mode,
    PassedWaypoint,
    PathManager,
)
from harness.flight.ownship import Ownship, OwnshipSnapshot

if TYPE_CHECKING:
    import pandas as pd  # loaded for the trajectory, after the flight

TRAJECTORY_COLUMNS = (
    "t_s",
    "north_m",
    "east_m",
    "down_m",
    "airspeed_mps",
    "course_rad",
    "roll_rad",
    "cross_track_m",
    "along_track_m",
    "leg",
    "mode",
)


class GuidedOwnship:
    """An ownship flown by a path manager; one `step()` is one guidance period.

    The path manager's field and switching run in the autopilot's guidance channel at every
    JSBSim step (docs/guidance.md): Python hands it one segment at a time (the leg, its
    fillet, the line after it) and, once per guidance period, reads whether it has ended
    (one property): if so, the path manager advances and the next segment goes in. The
    channel flies on along the line after the segment meanwhile, so the period bounds only
    how late a waypoint is booked, not the flight. The constructor loads the first segment.
    """

    def __init__(
        self, ownship: Ownship, path_manager: PathManager, guidance_rate_hz: float = 20.0
    ) -> None:
        if not (math.isfinite(guidance_rate_hz) and guidance_rate_hz > 0.0):
            raise FlightParameterError("GuidedOwnship", "guidance_rate_hz", "must be positive")
        self.ownship = ownship
        self.path_manager = path_manager
        self.period_s = 1.0 / guidance_rate_hz
        self._run = ownship.run  # bound once: step() runs at the guidance rate
        self._passed = ownship.segment_passed_s
        ownship.command(airspeed_mps=path_manager.airspeed_mps)
        ownship.engage_guidance(path_manager.gain_values())
        ownship.set_segment(path_manager.segment_values())

    @property
    def state(self) -> OwnshipSnapshot:
        """The ownship's state now."""
        return self.ownship.state

    def step(self) -> None:
        """Fly one guidance period; then, if the segment has ended, load the next one."""
        self._run(self.period_s)
        if self._passed() >= 0.0:
            self.sync()

    def sync(self) -> None:
        """Book a segment the autopilot has ended and load the next (none once done)."""
        pm = self.path_manager
        passed_s = self._passed()
        if passed_s < 0.0 or pm.done:
            return
        pm.advance(passed_s)
        if not pm.done:
            self.ownship.set_segment(pm.segment_values())

    def replace_ahead(self, waypoints_ned: Sequence[Sequence[float]]) -> None:
        """Replace the waypoints ahead (see `PathManager.replace_ahead`), anchored at the
        current position and commanded altitude; takes effect from the next JSBSim step."""
        self.sync()
        pm = self.path_manager
        ship = self.ownship
        pm.observe(ship.state, ship.get("ap/altitude-cmd-m"))
        pm.replace_ahead(waypoints_ned)
        ship.set_segment(pm.segment_values())

    def figures(self) -> tuple[float, float, int, Mode]:
        """Cross- and along-track position (m) relative to the line flown, the leg's number
        and the mode ("line", "orbit", "done"), as the path manager books them now (its
        `mode`, `cross_track_m` and `along_track_m` are refreshed to them)."""
        self.sync()
        pm = self.path_manager
        mode, cross, along = self.ownship.guidance_figures()
        name: Mode = DONE if pm.done else ORBIT if mode == 1 else LINE
        pm.refresh(name, cross, along)
        return cross, along, pm.leg_number, name


class TrajectoryRecorder:
    """Appends ownship and guidance samples to plain lists; `frame()` builds the DataFrame."""

    def __init__(self) -> None:
        self._rows: list[tuple[OwnshipSnapshot, float, float, int, Mode]] = []

    def record(self, state: OwnshipSnapshot, guided: GuidedOwnship) -> None:
        """Keep the (immutable) snapshot and the guidance figures; unpacked in `frame()`."""
        self._rows.append((state, *guided.figures()))

    @property
    def last_time_s(self) -> float:
        return float(self._rows[-1][0].time_s) if self._rows else -math.inf

    def frame(self) -> pd.DataFrame:
        import pandas as pd

        rows = self._rows
        pos = np.array([r[0].position_ned for r in rows], dtype=np.float64).reshape(-1, 3)
        return pd.DataFrame(
            {
                "t_s": np.array([r[0].time_s for r in rows], dtype=np.float64),
                "north_m": pos[:, 0],
                "east_m": pos[:, 1],
                "down_m": pos[:, 2],
                "airspeed_mps": np.array([r[0].airspeed_mps for r in rows], dtype=np.float64),
                "course_rad": np.array([r[0].course_rad for r in rows], dtype=np.float64),
                "roll_rad": np.array([r[0].roll_rad for r in rows], dtype=np.float64),
                "cross_track_m": np.array([r[1] for r in rows], dtype=np.float64),
                "along_track_m": np.array([r[2] for r in rows], dtype=np.float64),
                "leg": np.array([r[3] for r in rows], dtype=np.int64),
                "mode": [r[4] for r in rows],
            },
            columns=list(TRAJECTORY_COLUMNS),
        )


@dataclass(frozen=True)
class MissionResult:
    """A flown mission: the trajectory (10 Hz by default) and the waypoints passed."""

    trajectory: pd.DataFrame  # TRAJECTORY_COLUMNS
    passed: tuple[PassedWaypoint, ...]
    completed: bool  # the last waypoint was passed
    waypoints_ned: tuple[tuple[float, float, float], ...]
    fillet_radius_m: float
    sim_time_s: float


def mission_length_m(start_ned: Sequence[float], waypoints_ned: Sequence[Sequence[float]]) -> float:
    """Horizontal length of the polyline start -> waypoints, in metres."""
    points = np.asarray([tuple(start_ned), *[tuple(w) for w in waypoints_ned]], dtype=np.float64)
    return float(np.sum(np.hypot(np.diff(points[:, 0]), np.diff(points[:, 1]))))


def fly_mission(
    start_ned: Sequence[float],
    heading_rad: float,
    airspeed_mps: float,
    waypoints_ned: Sequence[Sequence[float]],
    *,
    seed: int = 0,
    wind_ned: Sequence[float] = (0.0, 0.0, 0.0),
    turbulence: str | None = None,
    duration_s: float | None = None,
    guidance_rate_hz: float = 20.0,
    record_rate_hz: float = 10.0,
    config: GuidanceConfig | None = None,
    aircraft: AircraftData | str = "aerosonde",
) -> MissionResult:
    """Fly `waypoints_ned` from `start_ned` until the last one is passed or time runs out.

    `duration_s` bounds the flight (default: twice the mission length at the airspeed, plus a
    minute). `record_rate_hz` must divide `guidance_rate_hz`. A diverged ownship raises
    `harness.flight.errors.Diverged`.
    """
    if not (math.isfinite(record_rate_hz) and 0.0 < record_rate_hz <= guidance_rate_hz):
        raise FlightParameterError(
            "fly_mission", "record_rate_hz", "must be in (0, guidance_rate_hz]"
        )
    every = round(guidance_rate_hz / record_rate_hz)
    if abs(every * record_rate_hz - guidance_rate_hz) > 1e-9 * guidance_rate_hz:
        raise FlightParameterError("fly_mission", "record_rate_hz", "must divide guidance_rate_hz")
    pm = PathManager(waypoints_ned, start_ned, airspeed_mps, config)
    if duration_s is None:
        duration_s = 2.0 * mission_length_m(start_ned, waypoints_ned) / pm.airspeed_mps + 60.0
    if not (math.isfinite(duration_s) and duration_s > 0.0):
        raise FlightParameterError(
            "fly_mission", "duration_s", f"must be positive, got {duration_s}"
        )
    sn, se, sd = start_ned
    wn, we, wd = wind_ned
    ownship = Ownship(
        (float(sn), float(se), float(sd)),
        heading_rad,
        airspeed_mps,
        seed=seed,
        wind_ned=(float(wn), float(we), float(wd)),
        turbulence=turbulence,
        aircraft=aircraft,
    )
    guided = GuidedOwnship(ownship, pm, guidance_rate_hz)
    recorder = TrajectoryRecorder()
    recorder.record(guided.state, guided)
    for k in range(1, math.ceil(duration_s * guidance_rate_hz) + 1):
        guided.step()
        if k % every == 0:
            recorder.record(guided.state, guided)
        if pm.done:
            break
    state = guided.state
    if recorder.last_time_s < state.time_s:
        recorder.record(state, guided)
    return MissionResult(
        trajectory=recorder.frame(),
        passed=pm.passed,
        completed=pm.done,
        waypoints_ned=tuple((float(w[0]), float(w[1]), float(w[2])) for w in waypoints_ned),
        fillet_radius_m=pm.fillet_radius_m,
        sim_time_s=float(state.time_s),
    )


__all__ = [
    "TRAJECTORY_COLUMNS",
    "GuidedOwnship",
    "MissionResult",
    "TrajectoryRecorder",
    "fly_mission",
    "mission_length_m",
]
