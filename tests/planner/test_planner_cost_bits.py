"""The planning cycle's cheaper forms give the bits of the forms they replace.

The references below are CostModel.evaluate (with its swept check and deviation) and the
threat tests as they were before the planning cycle was made cheaper, kept here verbatim (but
for reading the model's per-graph arrays from its samples), so a change of either side shows.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.typing import NDArray

from planner import LocalLevelPlanner, OwnshipState, PlannerConfig, Track, detect_threats
from planner.costs import (
    COLLISION,
    DESTINATION,
    DEVIATION,
    LENGTH,
    MANEUVER,
    THREAT,
    TOTAL,
    CostModel,
)
from planner.detection import conflict_flags, entry_conflicts, entry_flags

FloatArray = NDArray[np.float64]


def reference_deviation(points: FloatArray, w_s: FloatArray, w_f: FloatArray) -> FloatArray:
    leg = w_f - w_s
    leg2 = float(leg @ leg)
    rel = points - w_s
    if leg2 < 1e-12:
        result: FloatArray = np.sqrt(np.einsum("ij,ij->i", rel, rel))
        return result
    rho = np.clip((rel @ leg) * (1.0 / leg2), 0.0, 1.0)
    diff = rel - rho[:, None] * leg
    result = np.sqrt(np.einsum("ij,ij->i", diff, diff))
    return result


def reference_swept(
    model: CostModel, pos: FloatArray, vel: FloatArray, level_time_s: float
) -> NDArray[np.bool_]:
    smp = model.samples
    edge_start = np.ascontiguousarray(smp.start.T)[:, None, :]
    edge_step = np.ascontiguousarray(smp.step.T)[:, None, :]
    edge_t0 = smp.start_fraction[None, None, :]
    a = edge_start - pos - vel * (edge_t0 * level_time_s)
    b = edge_step - vel * level_time_s
    ab = a * b
    bb = b * b
    aa = a * a
    qa = bb[1:]
    qa[0] += bb[0]
    qa += 1e-12
    hb = ab[1:]
    hb[0] += ab[0]
    qc = aa[1:]
    qc[0] += aa[0]
    qc -= model.limits2
    disc = hb * hb
    disc -= qa * qc
    real = disc >= 0.0
    np.maximum(disc, 0.0, out=disc)
    root = np.sqrt(disc, out=disc)
    lo = -hb
    hi = lo + root
    lo -= root
    lo /= qa
    hi /= qa
    first = np.maximum(np.maximum(lo[0], lo[1]), 0.0)
    last = np.minimum(np.minimum(hi[0], hi[1]), 1.0)
    result: NDArray[np.bool_] = (first <= last) & real[0] & real[1]
    return result


def reference_evaluate(
    model: CostModel,
    intruder_pos: FloatArray,
    intruder_vel: FloatArray,
    level_time_s: float,
    w_s: FloatArray,
    w_f: FloatArray,
    floor_z: float,
) -> tuple[FloatArray, NDArray[np.bool_]]:
    cfg = model.config
    flight = model.num_flight
    out = np.zeros((TOTAL + 1, model.num_edges))
    out[LENGTH] = model.length
    out[MANEUVER] = model.maneuver
    hit = np.zeros(model.num_edges, dtype=np.bool_)
    n = intruder_pos.shape[0]
    if n:
        smp = model.samples
        pos = intruder_pos.T[:, :, None]
        vel = intruder_vel.T[:, :, None]
        diff = smp.points_xyz[:, None, :] - pos
        diff -= vel * (smp.sample_fraction * level_time_s)
        sq = diff * diff
        horizontal2 = sq[0] + sq[1]
        distance2 = horizontal2 + sq[2]
        shape = (n, flight, smp.samples_per_edge)
        if cfg.collision_check == "samples":
            inside = (horizontal2 <= model.radius2) & (np.abs(diff[2]) <= model.half_height)
            hits = inside.reshape(shape).any(axis=2)
        else:
            hits = reference_swept(model, pos, vel, level_time_s)
        out[COLLISION, :flight] = hits.sum(axis=0)
        out[COLLISION, :flight] *= cfg.C_max
        hit[:flight] = hits.any(axis=0)
        np.maximum(distance2, model.min_distance2, out=distance2)
        np.sqrt(distance2, out=distance2)
        np.divide(1.0, distance2, out=distance2)
        out[THREAT, :flight] = distance2.reshape(shape).sum(axis=(0, 2))
    if model.descent_end_z.size and floor_z < model.descent_end_z.max():
        below = model.descent_edges[model.descent_end_z > floor_z]
        out[COLLISION, below] += cfg.C_max * model.graph.m * (n + 1)
        hit[below] = True
    out[DEVIATION, :flight] = reference_deviation(model.node_points, w_s, w_f)[model.deviation_node]
    if cfg.destination_cost == "distance":
        rest = w_f - model.final_points
        out[DESTINATION, flight:] = np.sqrt(np.einsum("ij,ij->i", rest, rest))
    total = out[TOTAL]
    np.multiply(out[THREAT], cfg.k1, out=total)
    total += model.static
    total += out[COLLISION]
    total += cfg.k2 * out[DEVIATION]
    total += out[DESTINATION]
    return out, hit


CONFIGS = [
    {},
    {"collision_check": "samples"},
    {"sample_spacing": "fixed", "samples_per_edge": 5},
    {"intruder_velocity": "relative", "deviation_node": "start", "destination_cost": "zero"},
    {"m": 4, "k": 5, "maneuver_direction": "raw", "min_height_m": 60.0},
    {"r": 300.0, "m": 2, "d_s": 250.0, "h_s": 100.0, "threat_min_distance_m": 50.0},
]


@pytest.mark.parametrize("changes", CONFIGS)
def test_evaluate_gives_the_reference_bits(changes: dict[str, object]) -> None:
    rng = np.random.default_rng(21)
    planner = LocalLevelPlanner(PlannerConfig(**changes))  # type: ignore[arg-type]
    model = planner._model
    reach = planner.config.m * planner.config.r
    hits_seen = floors_seen = 0
    for case in range(300):
        n = int(rng.integers(0, 6))
        pos = rng.uniform(-reach, reach, (n, 3)) * np.array([1.0, 1.0, 0.3])
        vel = rng.uniform(-50.0, 50.0, (n, 3)) * np.array([1.0, 1.0, 0.2])
        if case % 7 == 0 and n:
            vel[0] = 0.0  # no relative motion for the swept check's 1e-12
        if case % 11 == 0 and n:
            pos[0] = model.samples.points[int(rng.integers(len(model.samples.points)))]
        level_time = float(rng.uniform(5.0, 40.0))
        w_s = rng.uniform(-600.0, 600.0, 3)
        w_f = w_s.copy() if case % 13 == 0 else rng.uniform(-2000.0, 2000.0, 3)  # degenerate
        floor_z = math.inf if case % 3 else float(rng.uniform(-50.0, 200.0))
        if case % 5 == 0 and model.descent_end_z.size:  # just above the lowest descent end
            floor_z = float(model.descent_end_z.max()) - 0.5
        want_table, want_hit = reference_evaluate(model, pos, vel, level_time, w_s, w_f, floor_z)
        got = model.evaluate(pos, vel, level_time, w_s, w_f, floor_z)
        assert got.table.tobytes() == want_table.tobytes(), case
        assert got.hit.tobytes() == want_hit.tobytes(), case
        hits_seen += int(want_hit[: model.num_flight].any())
        floors_seen += int(math.isfinite(floor_z) and floor_z < model.descent_end_z.max())
    assert hits_seen > 20 and floors_seen > 5  # the cases reach the collision and floor terms


def _tangent_tracks(
    rng: np.random.Generator, own: OwnshipState, vel: FloatArray, radius: float, n: int
) -> list[Track]:
    """Tracks passing the ownship at the threat radius, to within a few ulps (either side),
    in 20 s: where the horizontal miss's rounding decides the CPA test."""
    tracks = []
    for i in range(n):
        a = float(rng.uniform(-math.pi, math.pi)) if i % 4 else 0.0  # 0: the miss exactly
        scale = radius * (1.0 + float(rng.integers(-4, 5)) * 2.0**-52) if i % 4 else radius
        miss = np.array([scale * math.cos(a), scale * math.sin(a), 0.0])
        rel_v = 25.0 * np.array([-math.sin(a), math.cos(a), 0.0])
        p = miss - rel_v * 20.0 + np.asarray(own.position_ned)
        tracks.append(Track(tuple(p.tolist()), tuple((rel_v + vel).tolist()), id=i))
    return tracks


def test_conflict_flags_are_detect_threats_conflicts() -> None:
    rng = np.random.default_rng(22)
    cfg = PlannerConfig()
    radius = cfg.d_s + cfg.threat_buffer_horizontal_m
    for case in range(400):
        own = OwnshipState(
            tuple(rng.uniform(-500.0, 500.0, 3)),
            float(rng.uniform(-4.0, 4.0)),
            float(rng.uniform(10.0, 40.0)),
        )
        vel = rng.uniform(-30.0, 30.0, 3)
        n = int(rng.integers(0, 6))
        tracks = [
            Track(
                tuple(rng.uniform(-900.0, 900.0, 3) * np.array([1.0, 1.0, 0.1]) + own.position_ned),
                tuple(rng.uniform(-60.0, 60.0, 3) * np.array([1.0, 1.0, 0.1])),
                id=i,
            )
            for i in range(n)
        ]
        tracks += _tangent_tracks(rng, own, vel, radius, int(rng.integers(0, 3)))
        horizon = cfg.look_ahead_s(own.speed_mps)
        report = detect_threats(own, tracks, cfg, ownship_velocity_ned=vel)
        got = conflict_flags(own, tracks, cfg, horizon, vel)
        assert got == report.conflicts.tolist(), case
        assert all(type(flag) is bool for flag in got)
        entering = entry_flags(own, tracks, cfg, horizon, vel)
        assert entering == report.enters_volume.tolist(), case
        assert entering == entry_conflicts(own, tracks, cfg, horizon, vel).tolist(), case
    # On the radius, to the ulp: both sides are met, and the flags agree.
    own = OwnshipState((0.0, 0.0, 0.0), 0.0, 20.0)
    still = np.zeros(3)
    tangent = _tangent_tracks(rng, own, still, radius, 400)
    report = detect_threats(own, tangent, cfg, ownship_velocity_ned=still)
    assert report.is_threat.any() and not report.is_threat.all()
    assert np.abs(report.horizontal_miss_m - radius).max() < 1e-9 * radius
    assert (report.horizontal_miss_m == radius).any()
    assert conflict_flags(own, tangent, cfg, cfg.look_ahead_s(20.0), still) == (
        report.conflicts.tolist()
    )
