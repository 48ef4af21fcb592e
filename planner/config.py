"""PlannerConfig: the graph parameters, the cost weights and the options of the planner."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Literal, get_args

from planner.errors import PlannerInputError
from planner.validation import choice, integer, nonnegative_float, positive_float

IntruderVelocity = Literal["absolute", "relative"]
SampleSpacing = Literal["fraction", "fixed"]
DeviationNode = Literal["end", "start"]
DestinationCost = Literal["distance", "zero"]
ManeuverDirection = Literal["unit", "raw"]
CollisionCheck = Literal["samples", "swept"]
Search = Literal["dijkstra", "scipy", "levels"]
# The option fields and their Literal types: the allowed values are read from the types.
OPTIONS: dict[str, Any] = {
    "intruder_velocity": IntruderVelocity,
    "sample_spacing": SampleSpacing,
    "deviation_node": DeviationNode,
    "destination_cost": DestinationCost,
    "maneuver_direction": ManeuverDirection,
    "collision_check": CollisionCheck,
    "search": Search,
}


@dataclass(frozen=True)
class PlannerConfig:
    """Everything the local-level planner needs besides the situation. Metres, seconds, radians.

    Graph (E1-E3): ring spacing ``r`` (m), levels ``m``, fan-out ``k`` (odd), heading step
    ``psi_d`` (rad, in (0, pi/2]), altitude step ``h_d`` (m). Defaults: the paper's example.
    The look-ahead is ``m * r / speed`` (``look_ahead_s``); the sensor range ``m * r``.

    Collision volume (E12, E13): a cylinder of radius ``d_s`` (m) and height ``h_s`` (m)
    centred on each predicted intruder position (the paper's 500 ft and 200 ft).

    Weights of the total cost (E21), C = C_L + C_col + k1 C_th + k2 C_dev + k3 C_m, all in
    metres of path:

    * ``C_max`` (1e7 m): cost of an edge that enters a collision volume, far above any sum
      of the other terms, so a colliding edge is taken only when no path avoids one.
    * ``k1`` (m^2): threat weight. C_th sums 1/distance (m^-1) to the intruders over an
      edge's samples (E14, E15); with k1 = 2e5, passing an intruder at 250 m instead of
      500 m at one sample costs 400 m of path.
    * ``k2`` (1): deviation weight on the end node's distance from the mission leg (E17,
      E18); with k2 = 0.3 an end node 350 m off the leg costs ~100 m.
    * ``k3`` (m) with ``c_L``, ``c_R``, ``c_z`` (1): the maneuver term (E19, E20) on the
      edge direction, C_m = c_L L^2 + c_R R^2 + c_z u_z^2 (left, right and vertical
      components). c_R < c_L prefers right turns (right-of-way): with k3 = 300, a 45 degree
      right turn costs 75 m, a left one 150 m. Vertical edges have small u_z (h_d / r = 0.1
      gives u_z^2 ~ 0.01), so c_z sets how climbs compare with turns: at 150 one 50 m climb
      over a 500 m level costs ~450 m, and the planner turns unless turning is blocked.
    * ``threat_min_distance_m`` (m): the distance in 1/d is clipped here (no infinities).
    * ``min_height_m`` (m, not in the paper): a terrain floor. An edge ending at a node below
      the ownship and lower than this above the NED origin (the encounters' ground) costs
      C_max m (n + 1) with n intruders, more than any path's collision costs, and the plan
      using it is not collision free. A node at or above the ownship is never blocked, so an
      ownship already below the floor can still fly level or climb. 0 (the default): no floor.

    The defaults are the paper's graph and volume and weights chosen on their own; the closed
    loop flies other values (harness.flight.config.LOOP_PLANNER_PARAMETERS), and
    docs/tuning.md gives the flights behind them.

    Detection (section 7): a track is a threat when 0 <= t_cpa <= look-ahead and its
    horizontal and vertical misses are below ``d_s + threat_buffer_horizontal_m`` and
    ``h_s / 2 + threat_buffer_vertical_m`` (m). The buffers stop the avoidance from ending the
    moment the predicted miss reaches d_s; with 100 m and 15 m the paper's intruder 2
    (predicted miss 153 m) is a threat, as its text says.

    Options (the spec's decisions are the defaults, the literal readings the alternatives):

    * ``intruder_velocity``: "absolute" propagates intruders with their own velocity in the
      frozen frame; "relative" with v_int - v_own (the literal text).
    * ``sample_spacing``: "fraction" puts sample q at n_i + (q/S)(n_{i+1} - n_i); "fixed" at
      n_i + q v_o T_s u, a step of r/S along the edge (E9, literal).
    * ``deviation_node``: "end" measures E18 at the edge's end node; "start" at n_i (literal).
    * ``destination_cost``: "distance" gives level-m -> destination edges |w_f - n|; "zero"
      makes the destination free.
    * ``maneuver_direction``: "unit" uses the unit edge direction in E19; "raw" the raw
      difference n_{i+1} - n_i (metres, so C_m then scales with r^2).
    * ``collision_check``: "swept" (default) tests the whole edge interval in closed form
      (relative motion is linear on an edge); "samples" tests only the S sample instants
      (E12, E13 as printed). Decision: with the paper's graph (T_s = 7.6 s at 22 m/s) a
      head-on pair closing at 63 m/s moves 480 m between samples, more than the 305 m
      volume, so the sampled test can step over a collision (tests show one); the swept
      test cannot. The threat cost (E14, E15) stays on the samples.
    * ``samples_per_edge``: S, the paper's 3.
    * ``search``: "dijkstra" (heap-based, on the precomputed adjacency), "scipy"
      (scipy.sparse.csgraph.dijkstra) or "levels" (exact shortest path over the graph's
      levels, vectorised; the graph is a layered DAG). All give the least-cost path.
    """

    r: float = 500.0
    m: int = 3
    k: int = 3
    psi_d: float = math.pi / 4
    h_d: float = 50.0
    d_s: float = 152.4
    h_s: float = 61.0
    k1: float = 2.0e5
    k2: float = 0.3
    k3: float = 300.0
    c_L: float = 1.0
    c_R: float = 0.5
    c_z: float = 150.0
    C_max: float = 1.0e7
    threat_min_distance_m: float = 1.0
    threat_buffer_horizontal_m: float = 100.0
    threat_buffer_vertical_m: float = 15.0
    min_height_m: float = 0.0
    intruder_velocity: IntruderVelocity = "absolute"
    sample_spacing: SampleSpacing = "fraction"
    deviation_node: DeviationNode = "end"
    destination_cost: DestinationCost = "distance"
    maneuver_direction: ManeuverDirection = "unit"
    collision_check: CollisionCheck = "swept"
    samples_per_edge: int = 3
    search: Search = "dijkstra"

    def __post_init__(self) -> None:
        clean: dict[str, object] = {
            "r": positive_float("r", self.r),
            "m": integer("m", self.m, 1),
            "k": _odd("k", self.k),
            "psi_d": _heading_step("psi_d", self.psi_d),
            "h_d": positive_float("h_d", self.h_d),
            "d_s": positive_float("d_s", self.d_s),
            "h_s": positive_float("h_s", self.h_s),
            "C_max": positive_float("C_max", self.C_max),
            "threat_min_distance_m": positive_float(
                "threat_min_distance_m", self.threat_min_distance_m
            ),
            "samples_per_edge": integer("samples_per_edge", self.samples_per_edge, 1),
        }
        for name in (
            "k1",
            "k2",
            "k3",
            "c_L",
            "c_R",
            "c_z",
            "threat_buffer_horizontal_m",
            "threat_buffer_vertical_m",
            "min_height_m",
        ):
            clean[name] = nonnegative_float(name, getattr(self, name))
        for name in OPTIONS:
            clean[name] = choice(name, getattr(self, name), get_args(OPTIONS[name]))
        for name, value in clean.items():
            object.__setattr__(self, name, value)

    @property
    def graph_key(self) -> tuple[float, int, int, float, float]:
        """The parameters the maneuver graph depends on: (r, m, k, psi_d, h_d)."""
        return (self.r, self.m, self.k, self.psi_d, self.h_d)

    @property
    def sensor_range_m(self) -> float:
        """Radius of the outermost ring, m * r (the paper's detection range d_r)."""
        return self.m * self.r

    def level_time_s(self, speed_mps: float) -> float:
        """T = r / v_o, the time between two levels at the ownship speed."""
        return self.r / positive_float("speed_mps", speed_mps)

    def look_ahead_s(self, speed_mps: float) -> float:
        """The planning horizon m T = m r / v_o."""
        return self.m * self.level_time_s(speed_mps)

    def to_dict(self) -> dict[str, object]:
        """All fields as plain Python values (JSON- and TOML-ready)."""
        return dataclasses.asdict(self)

    def replace(self, **changes: object) -> PlannerConfig:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)  # type: ignore[arg-type]


def _odd(field: str, value: object) -> int:
    number = integer(field, value, 1)
    if number % 2 == 0:
        raise PlannerInputError(field, f"must be odd (straight plus pairs of turns), got {number}")
    return number


def _heading_step(field: str, value: object) -> float:
    number = positive_float(field, value)
    if number > math.pi / 2:
        raise PlannerInputError(field, f"must be in (0, pi/2], got {number!r}")
    return number
