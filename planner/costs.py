"""Edge costs: length (E4), collision (E8, E12, E13), threat (E14, E15), deviation (E17, E18),
maneuver (E19, E20), destination, and the total (E21). Vectorised over edges x samples x
intruders."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.config import PlannerConfig
from planner.graph import ManeuverGraph
from planner.sampling import EdgeSamples
from planner.volumes import planning_cylinder

FloatArray = NDArray[np.float64]

TERMS = ("length", "collision", "threat", "deviation", "maneuver", "destination")
# Rows of EdgeCostTerms.table: the terms in TERMS order, then their weighted sum.
LENGTH, COLLISION, THREAT, DEVIATION, MANEUVER, DESTINATION, TOTAL = range(len(TERMS) + 1)


@dataclass(frozen=True)
class EdgeCostTerms:
    """Per-edge cost terms, unweighted, over all graph edges (zero where a term does not apply).

    ``table`` rows: length (E4), collision (E13), threat (E15), deviation (E18), maneuver
    (E20), destination, total; total = length + collision + k1 threat + k2 deviation
    + k3 maneuver + destination (E21). ``hit``: flight edges that enter a collision volume.
    """

    table: FloatArray
    hit: NDArray[np.bool_]

    @property
    def length(self) -> FloatArray:
        row: FloatArray = self.table[LENGTH]
        return row

    @property
    def collision(self) -> FloatArray:
        row: FloatArray = self.table[COLLISION]
        return row

    @property
    def threat(self) -> FloatArray:
        row: FloatArray = self.table[THREAT]
        return row

    @property
    def deviation(self) -> FloatArray:
        row: FloatArray = self.table[DEVIATION]
        return row

    @property
    def maneuver(self) -> FloatArray:
        row: FloatArray = self.table[MANEUVER]
        return row

    @property
    def destination(self) -> FloatArray:
        row: FloatArray = self.table[DESTINATION]
        return row

    @property
    def total(self) -> FloatArray:
        row: FloatArray = self.table[TOTAL]
        return row


def maneuver_cost(direction: FloatArray, config: PlannerConfig) -> FloatArray:
    """E19, E20: C_m = c_L L^2 + c_R R^2 + c_z u_z^2 from direction rows (x, y, z)."""
    lateral = direction[:, 1]
    left = np.where(lateral <= 0.0, -lateral, 0.0)
    right = np.where(lateral > 0.0, lateral, 0.0)
    result: FloatArray = (
        config.c_L * left**2 + config.c_R * right**2 + config.c_z * direction[:, 2] ** 2
    )
    return result


def deviation(points: FloatArray, w_s: FloatArray, w_f: FloatArray) -> FloatArray:
    """E17, E18: distance from each point (n, 3) to the segment [w_s, w_f]."""
    leg = w_f - w_s
    leg2 = float(leg @ leg)
    rel = points - w_s
    if leg2 < 1e-12:  # a leg under a micrometre: the distance to w_s
        result: FloatArray = np.sqrt(np.einsum("ij,ij->i", rel, rel))
        return result
    # rho clipped to [0, 1] by maximum and minimum (np.clip's Python wrapper costs more than
    # the arithmetic at these sizes; the values are the same, -0.0 for 0.0 at most, which
    # the squares below do not see)
    rho = np.multiply(rel @ leg, 1.0 / leg2)
    np.maximum(rho, 0.0, out=rho)
    np.minimum(rho, 1.0, out=rho)
    # |rel - rho leg| directly: the expanded form cancels for points on the leg (~1e-5 m)
    rel -= rho[:, None] * leg
    dist: FloatArray = np.sqrt(np.einsum("ij,ij->i", rel, rel))
    return dist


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
        volume = planning_cylinder(config)
        self.half_height = volume.half_height_m
        self.radius2 = volume.radius_m**2
        self.min_distance2 = config.threat_min_distance_m**2
        self.limits2 = np.array([self.radius2, self.half_height**2])[:, None, None]
        # Weight of each table row in E21 (the total row's own weight is 1).
        self.weights = np.ones(TOTAL + 1)
        self.weights[[THREAT, DEVIATION, MANEUVER]] = (config.k1, config.k2, config.k3)
        self.level_numbers = np.arange(1, graph.m + 1, dtype=np.float64)
        # The descending flight edges and how far below the start their end node lies.
        end_z = graph.positions[graph.edges[:flight, 1], 2]
        self.descent_edges = np.flatnonzero(end_z > 0.0)
        self.descent_end_z = end_z[self.descent_edges]
        # Fixed per graph: the floor matters only above the lowest descent end.
        self.descent_z_max = (
            float(self.descent_end_z.max()) if self.descent_edges.size else -math.inf
        )
        # A cycle's table starts as a copy of this one (the per-graph rows filled in).
        self.blank = np.zeros((TOTAL + 1, graph.num_edges))
        self.blank[LENGTH] = self.length
        self.blank[MANEUVER] = self.maneuver
        self.no_hit = np.zeros(graph.num_edges, dtype=np.bool_)
        self.sample_points = smp.points_xyz[:, None, :]  # (3, 1, E' S)
        # The swept check's columns after the samples' (E' S, then E' edge starts, then E'
        # edge steps), so that one broadcast gives p_q - c_q, A and B (see _swept): the
        # point, whether the intruder's position is subtracted, the multiple of T.
        samples, edges = smp.points_xyz.shape[1], flight
        self.stacked_points = np.concatenate((smp.points_xyz, smp.start.T, smp.step.T), axis=1)[
            :, None, :
        ]
        self.stacked_mask = np.concatenate((np.ones(samples + edges), np.zeros(edges)))
        self.stacked_fraction = np.concatenate(
            (smp.sample_fraction, smp.start_fraction, np.ones(edges))
        )
        self.columns = (samples, samples + edges)
        self.minus_plus = np.array([-1.0, 1.0])[:, None, None, None]

    def evaluate(
        self,
        intruder_pos: FloatArray,
        intruder_vel: FloatArray,
        level_time_s: float,
        w_s: FloatArray,
        w_f: FloatArray,
        floor_z: float = math.inf,
    ) -> EdgeCostTerms:
        """All terms for intruders at local positions (n, 3) moving at local velocities (n, 3)
        (already relative if so configured), T = `level_time_s`, local waypoints w_s, w_f;
        an edge ending below the start and below the local z `floor_z` costs more than any
        path's collisions (min_height_m)."""
        cfg = self.config
        flight = self.num_flight
        out = self.blank.copy()
        hit = self.no_hit.copy()
        n = intruder_pos.shape[0]
        if n:
            smp = self.samples
            pos = intruder_pos.T[:, :, None]
            vel = intruder_vel.T[:, :, None]
            shape = (n, flight, smp.samples_per_edge)
            if cfg.collision_check == "samples":
                # E10, E11: p_q - c_q with c_q = p_int + v_int tau_q, (3, n, E' S).
                diff = self.sample_points - pos
                diff -= vel * (smp.sample_fraction * level_time_s)
                sq = diff * diff
                horizontal2 = sq[0] + sq[1]
                distance2 = horizontal2 + sq[2]
                inside = (horizontal2 <= self.radius2) & (np.abs(diff[2]) <= self.half_height)
                hits = inside.reshape(shape).any(axis=2)  # E12
            else:
                distance2, hits = self._swept(pos, vel, level_time_s)
            collision = out[COLLISION, :flight]
            np.add.reduce(hits, axis=0, dtype=np.float64, out=collision)  # counts, exact
            collision *= cfg.C_max  # E13
            np.logical_or.reduce(hits, axis=0, out=hit[:flight])
            np.maximum(distance2, self.min_distance2, out=distance2)
            np.sqrt(distance2, out=distance2)
            np.divide(1.0, distance2, out=distance2)
            out[THREAT, :flight] = distance2.reshape(shape).sum(axis=(0, 2))  # E14, E15
        if floor_z < self.descent_z_max:
            below = self.descent_edges[self.descent_end_z > floor_z]
            # More than any path's collision costs (m edges, n intruders each): the ground
            # is worse than any intruder's volume.
            out[COLLISION, below] += cfg.C_max * self.graph.m * (n + 1)
            hit[below] = True
        np.take(
            deviation(self.node_points, w_s, w_f), self.deviation_node, out=out[DEVIATION, :flight]
        )  # E18
        if cfg.destination_cost == "distance":
            rest = w_f - self.final_points
            np.sqrt(np.einsum("ij,ij->i", rest, rest), out=out[DESTINATION, flight:])
        total = out[TOTAL]
        np.multiply(out[THREAT], cfg.k1, out=total)  # E21
        total += self.static
        total += out[COLLISION]
        total += cfg.k2 * out[DEVIATION]
        total += out[DESTINATION]
        return EdgeCostTerms(out, hit)

    def _swept(
        self, pos: FloatArray, vel: FloatArray, level_time_s: float
    ) -> tuple[FloatArray, NDArray[np.bool_]]:
        """The samples' squared distances (n, E' S) to intruders at pos moving at vel
        ((3, n, 1) each; E10, E11), and whether each (intruder, flight edge) pair enters the
        cylinder at some instant of the edge interval.

        On an edge the relative position is A + s B, s in [0, 1]; the horizontal and the
        vertical condition are each a quadratic |.|^2 <= limit^2 in s, solved together: rows
        0 (horizontal) and 1 (vertical) of (2, n, E') arrays. p_q - c_q, A and B are the
        columns of one (3, n, E' S + 2 E') array: point - pos - vel (fraction T), pos left
        out of B (times 0)."""
        samples, starts = self.columns
        d = self.stacked_points - pos * self.stacked_mask
        d -= vel * (self.stacked_fraction * level_time_s)
        dd = d * d
        ab = d[:, :, starts:] * d[:, :, samples:starts]  # A B, (3, n, E')
        # x^2 + y^2 in row 0, z^2 in row 1, of every column
        sums = dd[1:]
        sums[0] += dd[0]
        distance2 = sums[0, :, :samples] + sums[1, :, :samples]  # (x^2 + y^2) + z^2
        qa = sums[:, :, starts:]  # B.B
        qa += 1e-12  # no relative motion: roots at +-inf when inside, none when outside
        hb = ab[1:]
        hb[0] += ab[0]
        qc = sums[:, :, samples:starts]  # A.A - limit^2
        qc -= self.limits2
        disc = hb * hb
        disc -= qa * qc
        real = disc >= 0.0
        np.maximum(disc, 0.0, out=disc)
        root = np.sqrt(disc, out=disc)
        # the roots (-hb -+ root) / qa, lo in row 0 and hi in row 1 of (2, 2, n, E')
        lo_hi = self.minus_plus * root
        lo_hi -= hb
        lo_hi /= qa
        first = np.maximum(lo_hi[0, 0], lo_hi[0, 1])
        np.maximum(first, 0.0, out=first)
        last = np.minimum(lo_hi[1, 0], lo_hi[1, 1])
        np.minimum(last, 1.0, out=last)
        hits: NDArray[np.bool_] = first <= last
        hits &= real[0]
        hits &= real[1]
        return distance2, hits
