"""LocalLevelPlanner: one planning cycle (frame, costs, search, back to NED) and its Plan."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planner.config import PlannerConfig
from planner.costs import TERMS, TOTAL, CostModel, EdgeCostTerms
from planner.frame import LocalFrame
from planner.graph import ManeuverGraph
from planner.search import GraphSearch
from planner.state import OwnshipState, Track
from planner.validation import is_clean3, point3

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Plan:
    """The least-cost path of one cycle.

    ``waypoints_ned`` (n x 3, m): the path's nodes of levels 1..m in NED (start and
    destination excluded); ``times_s``: when the ownship reaches each, l T after planning;
    ``node_path``: graph node indices from the start (0) to the destination;
    ``edge_path``: graph edge indices along it; ``cost``: the sum of the path's edge costs
    as ``edge_costs`` gives them; ``cost_terms``: the same split by weighted term (length,
    collision, threat = k1 C_th, deviation = k2 C_dev, maneuver = k3 C_m, destination), which
    sums to ``cost``; ``collision_free``: no edge of the path enters a collision volume.
    """

    waypoints_ned: FloatArray
    node_path: tuple[int, ...]
    edge_path: tuple[int, ...]
    times_s: FloatArray
    cost: float
    cost_terms: Mapping[str, float]
    collision_free: bool
    waypoints_local: FloatArray
    level_time_s: float


class LocalLevelPlanner:
    """The local-level planner of Sahawneh and Beard (2017), settings in `config`.

    The maneuver graph, its samples, the static costs and the search structure are built
    once, with the instance (its config is frozen); a cycle only computes the
    intruder-dependent terms.
    """

    name = "local-level"

    def __init__(self, config: PlannerConfig | None = None) -> None:
        self.config = config if config is not None else PlannerConfig()
        cfg = self.config
        self.graph, self._model, self._search = _built(cfg)

    def edge_cost_terms(
        self, ownship: OwnshipState, tracks: Sequence[Track], w_s: ArrayLike, w_f: ArrayLike
    ) -> EdgeCostTerms:
        """Every term of every edge (unweighted) and the total (E21)."""
        return self._terms(ownship, tracks, w_s, w_f)[0]

    def edge_costs(
        self, ownship: OwnshipState, tracks: Sequence[Track], w_s: ArrayLike, w_f: ArrayLike
    ) -> tuple[NDArray[np.int64], FloatArray]:
        """(edges E x 2, total cost of each edge), for checking the search against others."""
        terms = self._terms(ownship, tracks, w_s, w_f)[0]
        return self.graph.edges, terms.total

    def plan(
        self, ownship: OwnshipState, tracks: Sequence[Track], w_s: ArrayLike, w_f: ArrayLike
    ) -> Plan:
        """The least-cost avoidance path from the ownship toward w_f (from w_s), NED metres.

        Raises NoPath when no finite-cost path exists (it cannot with finite inputs: C_max is
        finite, so a plan through a collision edge comes back with collision_free False).
        """
        terms, frame, level_time = self._terms(ownship, tracks, w_s, w_f)
        graph, model = self.graph, self._model
        nodes, edges, _ = self._search.run(terms.total)
        edge_index = np.array(edges)
        sums = (terms.table[:, edge_index].sum(axis=1) * model.weights).tolist()
        local = graph.positions[nodes[1:-1]]
        return Plan(
            waypoints_ned=frame.to_ned(local),
            node_path=tuple(nodes),
            edge_path=tuple(edges),
            times_s=model.level_numbers * level_time,
            cost=sums[TOTAL],
            cost_terms=dict(zip(TERMS, sums[:TOTAL], strict=True)),
            collision_free=not bool(terms.hit[edge_index].any()),
            waypoints_local=local,
            level_time_s=level_time,
        )

    def _terms(
        self, ownship: OwnshipState, tracks: Sequence[Track], w_s: ArrayLike, w_f: ArrayLike
    ) -> tuple[EdgeCostTerms, LocalFrame, float]:
        cfg = self.config
        model = self._model
        frame = LocalFrame(ownship.position_ned, ownship.heading_rad)  # E16
        n = len(tracks)
        pos = frame.to_local(np.array([t.position_ned for t in tracks]).reshape(n, 3))
        vel = frame.vectors_to_local(np.array([t.velocity_ned for t in tracks]).reshape(n, 3))
        if cfg.intruder_velocity == "relative":
            vel[:, 0] -= ownship.speed_mps
        ends = frame.to_local(_ends(w_s, w_f))
        level_time = cfg.r / ownship.speed_mps
        # A node's NED down is the ownship's plus its local z (the frame does not tilt).
        floor_z = (-cfg.min_height_m - frame.origin_ned[2]) if cfg.min_height_m > 0 else math.inf
        terms = model.evaluate(pos, vel, level_time, ends[0], ends[1], float(floor_z))
        return terms, frame, level_time


def _ends(w_s: ArrayLike, w_f: ArrayLike) -> FloatArray:
    """(w_s, w_f) as a (2, 3) array, each checked as point3 checks it (quick for tuples of
    finite floats, the loop's waypoints)."""
    if is_clean3(w_s) and is_clean3(w_f):
        return np.array((w_s, w_f), dtype=np.float64)
    return np.array((point3("w_s", w_s), point3("w_f", w_f)))


@lru_cache(maxsize=16)
def _graph(key: tuple[float, int, int, float, float]) -> ManeuverGraph:
    return ManeuverGraph(*key)


@lru_cache(maxsize=16)
def _built(config: PlannerConfig) -> tuple[ManeuverGraph, CostModel, GraphSearch]:
    """The per-config structures, shared by planners of equal configs (every flight builds
    one; none changes them after construction)."""
    graph = _graph(config.graph_key)
    model, search = CostModel(graph, config), GraphSearch(graph, config.search)
    for holder in (model, model.samples, search):
        for value in vars(holder).values():
            if isinstance(value, np.ndarray):
                value.flags.writeable = False  # shared: a write would change other flights
    return graph, model, search
