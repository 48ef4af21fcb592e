"""What one flown encounter measured: `EncounterResult` with `.to_frame()` and `.summary()`."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal, get_args

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    import pandas as pd  # loaded when a row is made, after the flight

    from encounters.types import Encounter, JsonObject

# A run's (and its row's) status: how it ended (harness.flight.loop.run_encounter).
Status = Literal["ok", "diverged", "planner_error", "timeout", "error"]
STATUSES: tuple[Status, ...] = get_args(Status)

# The row contract (common.md); encounter.geometry_columns() follows these.
COLUMNS = (
    "encounter_id",
    "equipage",
    "seed",
    "status",
    "error",
    "nmac",
    "lowc",
    "n_nmac_intruders",
    "min_horizontal_m",
    "vertical_at_min_m",
    "t_min_s",
    "worst_intruder",
    "path_length_m",
    "nominal_path_length_m",
    "path_ratio",
    "extra_path_m",
    "max_deviation_m",
    "time_lost_s",
    "mission_complete",
    "planner_cycles",
    "unresolved_cycles",
    "avoid_time_s",
    "latency_p50_ms",
    "latency_p99_ms",
    "latency_max_ms",
    "wall_time_s",
    "sim_time_s",
)

NAN = float("nan")
# Flags and counts that are missing (<NA>) in the row of a failed run.
ROW_DTYPES = {
    "nmac": "boolean",
    "lowc": "boolean",
    "n_nmac_intruders": "Int64",
    "mission_complete": "boolean",
}
# The path cost: unknown (censored) for a run that did not complete its mission.
PATH_COST_COLUMNS = ("path_length_m", "path_ratio", "extra_path_m", "time_lost_s")


@dataclass(frozen=True)
class IntruderMetrics:
    """Separation from one intruder over the run (metres, seconds)."""

    id: str
    min_horizontal_m: float
    vertical_at_min_m: float
    t_min_s: float
    nmac: bool
    lowc: bool


@dataclass(frozen=True)
class PlanRecord:
    """One planning cycle: when, against which threats, what it produced, how long it took."""

    time_s: float
    threat_ids: tuple[str, ...]
    waypoints_ned: tuple[tuple[float, float, float], ...]
    latency_s: float
    collision_free: bool


@dataclass(frozen=True, eq=False)
class EncounterResult:
    """Outcome of `harness.loop.run_encounter` for one encounter, equipage and seed.

    Path metrics run from the start to the mission's last waypoint (mission_complete_s, when
    the path manager passed it; NaN if it was not reached) or to the end of the run. An "ok"
    run that ended at the time limit before its mission was complete has a censored path
    cost: the rows and summary say `mission_complete` false and leave path_length_m,
    path_ratio, extra_path_m and time_lost_s empty (the attributes keep what was flown).

    A failed run (status not "ok") was not flown to its end, so its outcome is unknown: the
    flags `nmac`, `lowc` and `n_nmac_intruders` are missing (None here, <NA> in rows, an empty
    cell in CSV, null in JSON), never False. What was measured over the flown part (the
    per-intruder separations, path metrics) is kept; it is NaN when nothing was flown.
    """

    encounter: Encounter
    equipage: str
    seed: int
    status: Status
    error: str
    intruders: tuple[IntruderMetrics, ...]
    trajectory: pd.DataFrame
    path_length_m: float = NAN
    nominal_path_length_m: float = NAN
    max_deviation_m: float = NAN
    time_lost_s: float = NAN
    mission_complete_s: float = NAN
    planner_cycles: int = 0
    latency_p50_ms: float = NAN
    latency_p99_ms: float = NAN
    latency_max_ms: float = NAN
    avoid_time_s: float = 0.0
    wall_time_s: float = NAN
    sim_time_s: float = 0.0
    plans: tuple[PlanRecord, ...] = ()
    config: JsonObject = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise ValueError(f"status must be one of {STATUSES}, got {self.status!r}")

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def unresolved_cycles(self) -> int:
        """Planning cycles whose decision was not conflict-free: the logic flew a fallback
        (daidalus: no preferred resolution, or only recovery bands; a resolver: no conflict-free
        heading or rate; the local-level planner: no collision-free path)."""
        return sum(1 for p in self.plans if not p.collision_free)

    @property
    def mission_complete(self) -> bool | None:
        """Whether the ownship passed its mission's last waypoint; None when a failed run
        ended before it had."""
        if math.isfinite(self.mission_complete_s):
            return True
        return False if self.ok else None

    @property
    def path_censored(self) -> bool:
        """An "ok" run stopped at the time limit, its mission not complete."""
        return self.mission_complete is False

    @property
    def nmac(self) -> bool | None:
        """Whether any intruder came within the NMAC volume; None when the run failed."""
        return any(m.nmac for m in self.intruders) if self.ok else None

    @property
    def lowc(self) -> bool | None:
        """Whether well clear was lost with any intruder; None when the run failed."""
        return any(m.lowc for m in self.intruders) if self.ok else None

    @property
    def n_nmac_intruders(self) -> int | None:
        return sum(m.nmac for m in self.intruders) if self.ok else None

    @property
    def worst(self) -> IntruderMetrics | None:
        """The intruder with the smallest horizontal separation (NMAC intruders first)."""
        if not self.intruders:
            return None
        return min(self.intruders, key=lambda m: (not m.nmac, m.min_horizontal_m))

    @property
    def latency_total_ms(self) -> float:
        """Planner time over the run (the paper's Table 2 "total run time"), ms."""
        return float(sum(p.latency_s for p in self.plans if not math.isnan(p.latency_s)) * 1e3)

    @property
    def latency_mean_ms(self) -> float:
        """Mean planning-cycle time, ms (NaN without cycles)."""
        return self.latency_total_ms / self.planner_cycles if self.planner_cycles else NAN

    @property
    def avoidance_waypoints_ned(self) -> NDArray[np.float64]:
        """Every avoidance waypoint planned during the run, in order (n x 3, NED metres)."""
        rows = [w for p in self.plans for w in p.waypoints_ned]
        return np.asarray(rows, dtype=float).reshape(-1, 3)

    def to_frame(self) -> pd.DataFrame:
        """One row with the contract's columns plus the encounter's geometry columns."""
        import pandas as pd

        worst = self.worst
        nominal = self.nominal_path_length_m
        row: dict[str, object] = {
            "encounter_id": self.encounter.id,
            "equipage": self.equipage,
            "seed": int(self.seed),
            "status": self.status,
            "error": self.error,
            "nmac": _na(self.nmac),
            "lowc": _na(self.lowc),
            "n_nmac_intruders": _na(self.n_nmac_intruders),
            "min_horizontal_m": worst.min_horizontal_m if worst else NAN,
            "vertical_at_min_m": worst.vertical_at_min_m if worst else NAN,
            "t_min_s": worst.t_min_s if worst else NAN,
            "worst_intruder": worst.id if worst else "",
            "path_length_m": self.path_length_m,
            "nominal_path_length_m": nominal,
            "path_ratio": self.path_length_m / nominal if nominal > 0 else NAN,
            "extra_path_m": self.path_length_m - nominal,
            "max_deviation_m": self.max_deviation_m,
            "time_lost_s": self.time_lost_s,
            "mission_complete": _na(self.mission_complete),
            "planner_cycles": int(self.planner_cycles),
            "unresolved_cycles": self.unresolved_cycles,
            "avoid_time_s": self.avoid_time_s,
            "latency_p50_ms": self.latency_p50_ms,
            "latency_p99_ms": self.latency_p99_ms,
            "latency_max_ms": self.latency_max_ms,
            "wall_time_s": self.wall_time_s,
            "sim_time_s": self.sim_time_s,
        }
        if self.path_censored:
            row.update(dict.fromkeys(PATH_COST_COLUMNS, NAN))
        row.update(self.encounter.geometry_columns())
        frame = pd.DataFrame([row])
        # Nullable dtypes whatever the status, so ok and failed rows concatenate alike.
        return frame.astype(ROW_DTYPES)

    def summary(self) -> JsonObject:
        """The run's summary.json (ARCHITECTURE.md), JSON-safe (NaN -> null)."""
        out: JsonObject = {
            "encounter_id": self.encounter.id,
            "seed": int(self.seed),
            "status": self.status,
            "error": self.error,
            "equipage": self.equipage,
            "nmac": self.nmac,
            "lowc": self.lowc,
            "path_length_m": _json(self.path_length_m),
            "nominal_path_length_m": _json(self.nominal_path_length_m),
            "max_deviation_m": _json(self.max_deviation_m),
            "time_lost_s": _json(self.time_lost_s),
            "mission_complete_s": _json(self.mission_complete_s),
            "mission_complete": self.mission_complete,
            "intruders": [
                {
                    "id": m.id,
                    "min_horizontal_m": _json(m.min_horizontal_m),
                    "vertical_at_min_m": _json(m.vertical_at_min_m),
                    "nmac": m.nmac if self.ok else None,
                    "lowc": m.lowc if self.ok else None,
                    "t_min_s": _json(m.t_min_s),
                }
                for m in self.intruders
            ],
            "planner": {
                "cycles": int(self.planner_cycles),
                "unresolved_cycles": self.unresolved_cycles,
                "avoid_time_s": _json(self.avoid_time_s),
                "latency_ms": {
                    "p50": _json(self.latency_p50_ms),
                    "p99": _json(self.latency_p99_ms),
                    "max": _json(self.latency_max_ms),
                    "mean": _json(self.latency_mean_ms),
                    "total": _json(self.latency_total_ms),
                },
            },
            "wall_time_s": _json(self.wall_time_s),
            "sim_time_s": _json(self.sim_time_s),
        }
        if self.path_censored:
            out.update(dict.fromkeys(set(PATH_COST_COLUMNS) & set(out)))
        return out


def _na(value: object) -> object:
    import pandas as pd

    return pd.NA if value is None else value


def _json(value: float) -> float | None:
    v = float(value)
    return None if math.isnan(v) or math.isinf(v) else round(v, 6)
