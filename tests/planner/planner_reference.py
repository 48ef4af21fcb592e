"""A plain per-edge Python implementation of one planning cycle, for checking the planner.

Written apart from planner/costs.py and planner/search.py (one edge, one sample and one
intruder at a time, no numpy): the tests compare the planner's edge costs and plans with it,
and benchmarks/planner_latency.py times it. It shares only the maneuver graph (nodes, edges,
levels) with the planner.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence

from planner import ManeuverGraph, OwnshipState, PlannerConfig, Track


def reference_edge_costs(
    graph: ManeuverGraph,
    cfg: PlannerConfig,
    own: OwnshipState,
    tracks: Sequence[Track],
    w_s: Sequence[float],
    w_f: Sequence[float],
) -> list[float]:
    """Total cost (E21) of every graph edge, in the order of graph.edges."""
    c, s = math.cos(own.heading_rad), math.sin(own.heading_rad)
    ox, oy, oz = own.position_ned

    def local(p: Sequence[float]) -> tuple[float, float, float]:  # E16
        dx, dy = p[0] - ox, p[1] - oy
        return (c * dx + s * dy, -s * dx + c * dy, p[2] - oz)

    intruders = []
    for t in tracks:
        vx, vy, vz = t.velocity_ned
        vel = [c * vx + s * vy, -s * vx + c * vy, vz]
        if cfg.intruder_velocity == "relative":
            vel[0] -= own.speed_mps
        intruders.append((local(t.position_ned), (vel[0], vel[1], vel[2])))
    ws, wf = local(w_s), local(w_f)
    level_time = cfg.r / own.speed_mps
    positions = graph.positions.tolist()
    levels = graph.levels.tolist()
    dest = graph.destination
    n_s = cfg.samples_per_edge
    half_h = cfg.h_s / 2
    costs = []
    for a, b in graph.edges.tolist():
        na = positions[a]
        if b == dest:
            costs.append(math.dist(wf, na) if cfg.destination_cost == "distance" else 0.0)
            continue
        nb = positions[b]
        level = levels[b]
        d = [nb[i] - na[i] for i in range(3)]
        length = math.sqrt(d[0] ** 2 + d[1] ** 2 + d[2] ** 2)  # E4
        u = [x / length for x in d]
        e = u if cfg.maneuver_direction == "unit" else d
        man = (
            cfg.c_L * (-e[1] if e[1] <= 0 else 0.0) ** 2  # E19, E20
            + cfg.c_R * (e[1] if e[1] > 0 else 0.0) ** 2
            + cfg.c_z * e[2] ** 2
        )
        step = d if cfg.sample_spacing == "fraction" else [x * cfg.r for x in u]  # E9
        dev = _segment_distance(nb if cfg.deviation_node == "end" else na, ws, wf)  # E18
        col = 0.0
        threat = 0.0
        for p, v in intruders:
            hit = False
            for q in range(1, n_s + 1):
                tau = ((level - 1) * n_s + q) * level_time / n_s  # E10, E11
                sample = [na[i] + q / n_s * step[i] for i in range(3)]
                diff = [sample[i] - (p[i] + v[i] * tau) for i in range(3)]
                h2 = diff[0] ** 2 + diff[1] ** 2
                if h2 <= cfg.d_s**2 and abs(diff[2]) <= half_h:  # E12
                    hit = True
                dist = math.sqrt(h2 + diff[2] ** 2)
                threat += 1.0 / max(dist, cfg.threat_min_distance_m)  # E14, E15
            if cfg.collision_check == "swept":
                t0 = (level - 1) * level_time
                aa = [na[i] - p[i] - v[i] * t0 for i in range(3)]
                bb = [step[i] - v[i] * level_time for i in range(3)]
                hit = _swept(aa, bb, cfg.d_s, half_h)
            if hit:
                col += cfg.C_max  # E13
        costs.append(length + col + cfg.k1 * threat + cfg.k2 * dev + cfg.k3 * man)
    return costs


def reference_search(graph: ManeuverGraph, costs: Sequence[float]) -> tuple[list[int], float]:
    """Dijkstra with a binary heap from node 0 to the destination: (node path, cost)."""
    dest = graph.destination
    out: list[list[tuple[int, int]]] = [[] for _ in range(graph.num_nodes)]
    for i, (a, b) in enumerate(graph.edges.tolist()):
        out[a].append((b, i))
    best = [math.inf] * graph.num_nodes
    prev = [-1] * graph.num_nodes
    best[0] = 0.0
    heap = [(0.0, 0)]
    while heap:
        d0, node = heapq.heappop(heap)
        if d0 > best[node]:
            continue
        for nxt, i in out[node]:
            if d0 + costs[i] < best[nxt]:
                best[nxt] = d0 + costs[i]
                prev[nxt] = node
                heapq.heappush(heap, (best[nxt], nxt))
    path = [dest]
    while path[-1] != 0:
        path.append(prev[path[-1]])
    return path[::-1], best[dest]


def reference_plan(
    graph: ManeuverGraph,
    cfg: PlannerConfig,
    own: OwnshipState,
    tracks: Sequence[Track],
    w_s: Sequence[float],
    w_f: Sequence[float],
) -> tuple[list[int], float]:
    """The whole cycle: edge costs, then the least-cost node path and its cost."""
    return reference_search(graph, reference_edge_costs(graph, cfg, own, tracks, w_s, w_f))


def _segment_distance(n: Sequence[float], a: Sequence[float], b: Sequence[float]) -> float:
    leg = [b[i] - a[i] for i in range(3)]
    leg2 = sum(x * x for x in leg)
    if leg2 < 1e-12:
        return math.dist(n, a)
    rho = sum((n[i] - a[i]) * leg[i] for i in range(3)) / leg2
    rho = min(max(rho, 0.0), 1.0)
    return math.dist(n, [a[i] + rho * leg[i] for i in range(3)])


def _swept(a: Sequence[float], b: Sequence[float], radius: float, half_h: float) -> bool:
    """Whether a + s b, s in [0, 1], enters the cylinder (radius, half height) at the origin:
    the horizontal quadratic and the vertical linear condition intersected as intervals."""
    lo, hi = 0.0, 1.0
    qa = b[0] ** 2 + b[1] ** 2
    qb = 2.0 * (a[0] * b[0] + a[1] * b[1])
    qc = a[0] ** 2 + a[1] ** 2 - radius**2
    if qa > 0.0:
        disc = qb * qb - 4.0 * qa * qc
        if disc < 0.0:
            return False
        root = math.sqrt(disc)
        lo, hi = max(lo, (-qb - root) / (2 * qa)), min(hi, (-qb + root) / (2 * qa))
    elif qc > 0.0:
        return False
    if b[2] != 0.0:
        z1, z2 = (-half_h - a[2]) / b[2], (half_h - a[2]) / b[2]
        lo, hi = max(lo, min(z1, z2)), min(hi, max(z1, z2))
    elif abs(a[2]) > half_h:
        return False
    return lo <= hi
