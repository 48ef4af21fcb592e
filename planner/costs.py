"""Edge costs: length (E4), collision (E8, E12, E13), threat (E14, E15), deviation (E17, E18),
maneuver (E19, E20), destination, and the total (E21). Vectorised over edges x samples x
intruders."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.config import PlannerConfig
from planner.graph import ManeuverGraph
from planner.sampling import EdgeSamples

FloatArray = NDArray[np.float64]

TERMS = ("length", "collision", "threat", "deviation", "maneuver", "destination")


@dataclass(frozen=True)
class EdgeCostTerms:
    """Per-edge cost terms, unweighted, over all graph edges (zero where a term does not apply).

    ``total`` = length + collision + k1 threat + k2 deviation + k3 maneuver + destination (E21).
    ``hit`` is True on flight edges that enter a collision volume.
    """

    length: FloatArray
    collision: FloatArray
    threat: FloatArray
    deviation: FloatArray
    maneuver: FloatArray
    destination: FloatArray
    total: FloatArray
    hit: NDArray[np.bool_]


def maneuver_cost(direction: FloatArray, config: PlannerConfig) -> FloatArray:
    """E19, E20: C_m = c_L L^2 + c_R R^2 + c_z u_z^2 from direction rows (x, y, z)."""
    lateral = direction[:, 1]
    left = np.where(lateral <= 0.0, -lateral, 0.0)
    right = np.where(lateral > 0.0, lateral, 0.0)
    result: FloatArray = (config.c_L * left**2 + config.c_R * right**2
                          + config.c_z * direction[:, 2] ** 2)
    return result


def deviation(points: FloatArray, w_s: FloatArray, w_f: FloatArray) -> FloatArray:
    """E17, E18: distance from each point (n, 3) to the segment [w_s, w_f]."""
    leg = w_f - w_s
    leg2 = float(leg @ leg)
    rel = points - w_s
    if leg2 == 0.0:
        result: FloatArray = np.sqrt((rel * rel).sum(axis=1))
        return result
    rho = np.clip((rel @ leg) / leg2, 0.0, 1.0)
    off = rel - rho[:, None] * leg
    result = np.sqrt((off * off).sum(axis=1))
    return result


class CostModel:
    """The per-graph constants of the cost and the per-cycle evaluation of every edge."""

    def __init__(self, graph: ManeuverGraph, config: PlannerConfig) -> None:
        self.graph = graph
        self.config = config
        self.samples = EdgeSamples(graph, config.samples_per_edge, config.sample_spacing)
        smp = self.samples
        flight = smp.num_edges
        self.num_edges = graph.num_edges
        self.num_flight = flight
        direction = smp.unit if config.maneuver_direction == "unit" else smp.delta
        self.length = np.zeros(graph.num_edges)
        self.length[:flight] = smp.length_m
        self.maneuver = np.zeros(graph.num_edges)
        self.maneuver[:flight] = maneuver_cost(direction, config)
        # Cost that does not change between cycles: C_L + k3 C_m.
        self.static = self.length + config.k3 * self.maneuver
        self.deviation_node = smp.target if config.deviation_node == "end" else smp.source
        self.final_nodes = graph.edges[flight:, 0]
        self.node_points = graph.positions[:-1]
        self.final_points = graph.positions[self.final_nodes]
        self.half_height = 0.5 * config.h_s
        self.radius2 = config.d_s**2
        self.min_distance2 = config.threat_min_distance_m**2

    def evaluate(self, intruder_pos: FloatArray, intruder_vel: FloatArray, level_time_s: float,
                 w_s: FloatArray, w_f: FloatArray) -> EdgeCostTerms:
        """All terms for intruders at local positions (n, 3) moving at local velocities (n, 3)
        (already relative if so configured), T = `level_time_s`, local waypoints w_s, w_f."""
        cfg = self.config
        n_edges, flight = self.num_edges, self.num_flight
        collision = np.zeros(n_edges)
        threat = np.zeros(n_edges)
        hit = np.zeros(n_edges, dtype=np.bool_)
        if intruder_pos.shape[0]:
            smp = self.samples
            tau = smp.time_fraction * level_time_s
            # E10, E11: c = p_int + v_int tau at the distinct sample instants, (3, n, m S).
            pred = intruder_pos.T[:, :, None] + intruder_vel.T[:, :, None] * tau
            diff = smp.points_xyz[:, None, :] - pred[:, :, smp.time_index]
            sq = diff * diff
            horizontal2 = sq[0] + sq[1]
            distance2 = horizontal2 + sq[2]
            s = smp.samples_per_edge
            if cfg.collision_check == "samples":
                inside = (horizontal2 <= self.radius2) & (np.abs(diff[2]) <= self.half_height)
                hits = inside.reshape(-1, flight, s).any(axis=2)  # E12
            else:
                hits = self._swept_hits(intruder_pos, intruder_vel, level_time_s)
            collision[:flight] = cfg.C_max * hits.sum(axis=0)  # E13
            hit[:flight] = hits.any(axis=0)
            np.maximum(distance2, self.min_distance2, out=distance2)
            threat[:flight] = (1.0 / np.sqrt(distance2)).reshape(-1, flight, s).sum(axis=(0, 2))
        dev_nodes = deviation(self.node_points, w_s, w_f)
        dev = np.zeros(n_edges)
        dev[:flight] = dev_nodes[self.deviation_node]  # E18
        destination = np.zeros(n_edges)
        if cfg.destination_cost == "distance":
            rest = w_f - self.final_points
            destination[flight:] = np.sqrt((rest * rest).sum(axis=1))
        total = (self.static + collision + cfg.k1 * threat + cfg.k2 * dev + destination)  # E21
        return EdgeCostTerms(self.length, collision, threat, dev, self.maneuver, destination,
                             total, hit)

    def _swept_hits(self, pos: FloatArray, vel: FloatArray, level_time_s: float
                    ) -> NDArray[np.bool_]:
        """Whether each (intruder, flight edge) pair enters the cylinder at any instant of the
        edge interval: relative motion is A + s B for s in [0, 1], solved in closed form."""
        smp = self.samples
        t0 = smp.start_fraction * level_time_s  # (E',)
        a = smp.start[None, :, :] - pos[:, None, :] - vel[:, None, :] * t0[None, :, None]
        b = smp.step[None, :, :] - vel[:, None, :] * level_time_s
        qa = b[..., 0] ** 2 + b[..., 1] ** 2
        qb = 2.0 * (a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1])
        qc = a[..., 0] ** 2 + a[..., 1] ** 2 - self.radius2
        with np.errstate(all="ignore"):
            disc = qb * qb - 4.0 * qa * qc
            root = np.sqrt(np.maximum(disc, 0.0))
            moving = qa > 0.0
            h_lo = np.where(moving, (-qb - root) / (2.0 * qa), -np.inf)
            h_hi = np.where(moving, (-qb + root) / (2.0 * qa), np.inf)
            h_empty = np.where(moving, disc < 0.0, qc > 0.0)
            bz, az = b[..., 2], a[..., 2]
            climbing = bz != 0.0
            z1 = (-self.half_height - az) / bz
            z2 = (self.half_height - az) / bz
            v_lo = np.where(climbing, np.minimum(z1, z2), -np.inf)
            v_hi = np.where(climbing, np.maximum(z1, z2), np.inf)
            v_empty = ~climbing & (np.abs(az) > self.half_height)
        lo = np.maximum(np.maximum(h_lo, v_lo), 0.0)
        hi = np.minimum(np.minimum(h_hi, v_hi), 1.0)
        result: NDArray[np.bool_] = (lo <= hi) & ~h_empty & ~v_empty
        return result
