"""Flying a waypoint mission: the JSBSim ownship, its autopilot and the path manager.

`GuidedOwnship` is the guidance step (run the ownship one guidance period, update the path
manager, command the autopilot) that the closed loop reuses; `fly_mission` flies a whole
mission with it and returns the recorded trajectory.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from aircraft.data import AircraftData
from harness.flight.errors import FlightParameterError
from harness.flight.guidance import GuidanceConfig, Mode, PassedWaypoint, PathManager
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

    The path manager is updated with the state at the end of each period and its command
    goes to the autopilot, so the 120 Hz JSBSim steps inside `Ownship.run` carry no Python
    work. The constructor commands the first leg from the initial state.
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
        self._update = path_manager.update
        self._command = ownship.command
        self.state: OwnshipSnapshot = ownship.state
        self._steer()

    def step(self) -> OwnshipSnapshot:
        """Fly one guidance period, then update the guidance; the state at the period's end."""
        self._run(self.period_s)
        self.state = state = self.ownship.state
        self._command(*self._update(state))  # (course, altitude, airspeed); inline: hot path
        return state

    def replace_ahead(self, waypoints_ned: Sequence[Sequence[float]]) -> None:
        """Replace the waypoints ahead (see `PathManager.replace_ahead`); takes effect now."""
        self.path_manager.replace_ahead(waypoints_ned)
        self._steer()

    def _steer(self) -> None:
        """Update the path manager with the current state and command the autopilot."""
        self._command(*self._update(self.state))


class TrajectoryRecorder:
    """Appends ownship and guidance samples to plain lists; `frame()` builds the DataFrame."""

    def __init__(self) -> None:
        self._rows: list[tuple[OwnshipSnapshot, float, float, int, Mode]] = []

    def record(self, state: OwnshipSnapshot, path_manager: PathManager) -> None:
        """Keep the (immutable) snapshot and the guidance figures; unpacked in `frame()`."""
        pm = path_manager
        self._rows.append((state, pm.cross_track_m, pm.along_track_m, pm.leg_number, pm.mode))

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
    recorder.record(guided.state, pm)
    state = guided.state
    for k in range(1, math.ceil(duration_s * guidance_rate_hz) + 1):
        state = guided.step()
        if k % every == 0:
            recorder.record(state, pm)
        if pm.done:
            break
    if recorder.last_time_s < state.time_s:
        recorder.record(state, pm)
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
