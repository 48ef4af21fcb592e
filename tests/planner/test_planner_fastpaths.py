"""The planner's plain-float paths give the same bits as the numpy forms they replace.

The references below are the array forms as they were before the plain-float paths (kept
here verbatim, so a change of either side shows): random cases, plus the special ones
(no horizontal or vertical relative motion, inside now, a tangent pass).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.typing import NDArray

from planner import OwnshipState, PlannerConfig, Track, detect_threats
from planner.bands import KinematicBands, project_turns
from planner.detection import SCALAR_ROWS, linear_conflicts, linear_conflicts_array
from planner.resolution import GRAVITY_MPS2

FloatArray = NDArray[np.float64]


def reference_detect(
    ownship: OwnshipState,
    tracks: list[Track],
    cfg: PlannerConfig,
    horizon: float,
    own_vel: FloatArray,
) -> tuple[FloatArray, ...]:
    """detect_threats' arrays as the numpy form computed them."""
    n = len(tracks)
    pos = np.array([t.position_ned for t in tracks], dtype=np.float64).reshape(n, 3)
    vel = np.array([t.velocity_ned for t in tracks], dtype=np.float64).reshape(n, 3)
    p = pos - np.asarray(ownship.position_ned)
    v = vel - own_vel
    speed2 = v[:, 0] ** 2 + v[:, 1] ** 2
    closing = -(p[:, 0] * v[:, 0] + p[:, 1] * v[:, 1])
    safe = np.where(speed2 > 0.0, speed2, 1.0)
    t_cpa = np.where(speed2 > 0.0, closing / safe, 0.0)
    miss = p + v * t_cpa[:, None]
    horizontal = np.hypot(miss[:, 0], miss[:, 1])
    vertical = np.abs(miss[:, 2])
    radius = cfg.d_s + cfg.threat_buffer_horizontal_m
    half_height = 0.5 * cfg.h_s + cfg.threat_buffer_vertical_m
    threat = (t_cpa >= 0.0) & (t_cpa <= horizon) & (horizontal < radius) & (vertical < half_height)
    entering = linear_conflicts_array(p, v, horizon, radius, half_height)
    return t_cpa, horizontal, vertical, threat, entering


def random_motion(rng: np.random.Generator, n: int) -> tuple[FloatArray, FloatArray]:
    p = rng.uniform(-900.0, 900.0, (n, 3)) * np.array([1.0, 1.0, 0.2])
    v = rng.uniform(-60.0, 60.0, (n, 3)) * np.array([1.0, 1.0, 0.1])
    k = n // 8
    v[:k, :2] = 0.0  # no horizontal relative motion
    p[: k // 2, :2] = rng.uniform(-240.0, 240.0, (k // 2, 2))  # ... inside horizontally
    v[k : 2 * k, 2] = 0.0  # level
    p[k : k + k // 2, 2] = rng.uniform(-60.0, 60.0, k // 2)  # ... inside vertically
    # passes tangent to the cylinder: miss distance exactly the radius
    t = 3 * k
    v[2 * k : t] = np.array([0.0, 20.0, 0.0])
    p[2 * k : t] = np.array([350.0, -400.0, 0.0])
    return p, v


def test_the_plain_float_entry_test_equals_the_array_form() -> None:
    rng = np.random.default_rng(11)
    p, v = random_motion(rng, 4000)
    want = linear_conflicts_array(p, v, 60.0, 350.0, 65.0)
    assert 0 < want.sum() < len(want)
    got = np.concatenate(
        [
            linear_conflicts(p[i : i + SCALAR_ROWS], v[i : i + SCALAR_ROWS], 60.0, 350.0, 65.0)
            for i in range(0, len(p), SCALAR_ROWS)
        ]
    )
    np.testing.assert_array_equal(got, want)
    assert linear_conflicts(np.zeros((0, 3)), np.zeros((0, 3)), 60.0, 350.0, 65.0).shape == (0,)


@pytest.mark.parametrize("own_velocity", [None, "given"])
def test_detect_threats_gives_the_array_forms_bits(own_velocity: str | None) -> None:
    rng = np.random.default_rng(12)
    cfg = PlannerConfig()
    for case in range(400):
        n = int(rng.integers(0, 6))
        p, v = random_motion(rng, 8)
        own = OwnshipState(
            tuple(rng.uniform(-500.0, 500.0, 3)),
            float(rng.uniform(-4.0, 4.0)),
            float(rng.uniform(10.0, 40.0)),
        )
        tracks = [Track(tuple(p[i] + own.position_ned), tuple(v[i]), id=i) for i in range(n)]
        if own_velocity is None:
            vel = np.array(
                [
                    own.speed_mps * math.cos(own.heading_rad),
                    own.speed_mps * math.sin(own.heading_rad),
                    0.0,
                ]
            )
            report = detect_threats(own, tracks, cfg)
        else:
            vel = rng.uniform(-30.0, 30.0, 3)
            report = detect_threats(own, tracks, cfg, ownship_velocity_ned=vel)
        want = reference_detect(own, tracks, cfg, report.look_ahead_s, vel)
        got = (
            report.t_cpa_s,
            report.horizontal_miss_m,
            report.vertical_miss_m,
            report.is_threat,
            report.enters_volume,
        )
        for g, w in zip(got, want, strict=True):
            assert g.dtype == w.dtype and g.shape == w.shape, case
            np.testing.assert_array_equal(g, w)  # NaN-free: exact equality, bit for bit
            assert g.tobytes() == w.tobytes(), case


def test_planners_of_equal_configs_share_their_structures() -> None:
    from planner import LocalLevelPlanner
    from planner.validation import vector3

    cfg = PlannerConfig()
    a, b = LocalLevelPlanner(cfg), LocalLevelPlanner(cfg.replace())
    smaller = LocalLevelPlanner(cfg.replace(d_s=200.0, h_s=80.0))
    assert a.graph is b.graph is smaller.graph and a._model is b._model
    assert smaller._model is not a._model and smaller._model.radius2 != a._model.radius2
    with pytest.raises(ValueError):
        a._model.static[0] = 1.0  # shared, so read-only
    # the numpy fast path of vector3 gives the tuple path's floats
    v = np.array([1.5, -2.25, 1e-300])
    assert vector3("v", v) == vector3("v", tuple(v.tolist())) == (1.5, -2.25, 1e-300)
    assert all(type(x) is float for x in vector3("v", v))


def reference_bands(
    bands: KinematicBands,
    position: FloatArray,
    own_vel: FloatArray,
    course_rad: float,
    rel: FloatArray,
    intr_vel: FloatArray,
    back: FloatArray,
) -> tuple[float, float, bool]:
    """KinematicBands.resolve as the (k, v, n, t) array form computed it."""
    cfg = bands.config
    speed = max(math.hypot(own_vel[0], own_vel[1]), 1.0)
    mission_course = math.atan2(back[1], back[0])
    rates = np.array([float(back[2]), -cfg.climb_rate_mps, cfg.climb_rate_mps])
    headings = (mission_course + bands.offsets).astype(np.float64)
    turn_rate = GRAVITY_MPS2 * math.tan(cfg.bank_limit_rad) / speed
    horiz = project_turns(course_rad, speed, headings, turn_rate, bands.times)
    t = bands.times
    intr = rel[:, None, :] + intr_vel[:, None, :] * t[None, :, None]
    dh = intr[None, :, :, :2] - horiz[:, None, :, :]
    h_sep = np.hypot(dh[..., 0], dh[..., 1]) / cfg.protected_horizontal_m
    own_z = rates[:, None] * t[None, :]
    v_sep = np.abs(intr[None, :, :, 2] - own_z[:, None, :]) / cfg.protected_vertical_m
    sep = np.maximum(h_sep[:, None], v_sep[None])
    closest = sep.min(axis=2)
    inside = closest < 1.0
    violates = inside.any(axis=2)
    cost = np.abs(bands.offsets)[:, None] + np.array([0.0, 1.0, 1.0])[None] * (
        cfg.vertical_cost_rad
    )
    target = position[2] + rates * cfg.look_ahead_s
    if not violates.all():
        k, v = np.unravel_index(np.argmin(np.where(violates, np.inf, cost)), cost.shape)
        return float(headings[k]), float(target[v]), True
    first = np.where(inside, t[None, None, :], np.inf).min(axis=2)
    depth = closest.min(axis=2)
    order = np.lexsort((cost.ravel(), -depth.ravel(), -first.ravel()))
    k, v = np.unravel_index(order[0], cost.shape)
    return float(headings[k]), float(target[v]), False


def test_bands_resolve_as_the_array_form_did() -> None:
    rng = np.random.default_rng(13)
    bands = KinematicBands()
    recoveries = resolved = 0
    for _ in range(150):
        n = int(rng.integers(1, 6))
        position = np.array([0.0, 0.0, -float(rng.uniform(150.0, 400.0))])
        own_vel = np.array([*rng.uniform(-25.0, 25.0, 2), rng.uniform(-2.0, 2.0)])
        spread = float(rng.choice([300.0, 1500.0, 4000.0]))
        rel = rng.uniform(-spread, spread, (n, 3)) * np.array([1.0, 1.0, 0.05])
        intr_vel = rng.uniform(-30.0, 30.0, (n, 3)) * np.array([1.0, 1.0, 0.1])
        back = np.array([*rng.uniform(-25.0, 25.0, 2), rng.uniform(-3.0, 3.0)])
        course = float(rng.uniform(-math.pi, math.pi))
        got = bands.resolve(position, own_vel, course, rel, intr_vel, np.ones(n, bool), back)
        want = reference_bands(bands, position, own_vel, course, rel, intr_vel, back)
        assert got == want
        recoveries += not got[2]
        resolved += got[2]
    assert recoveries > 5 and resolved > 5  # both branches checked


def test_the_entry_test_alone_equals_detect_threats_entry_flags() -> None:
    from planner.detection import entry_conflicts

    rng = np.random.default_rng(14)
    cfg = PlannerConfig()
    flagged = 0
    for _ in range(300):
        n = int(rng.integers(0, 6))
        p, v = random_motion(rng, 8)
        own = OwnshipState(tuple(rng.uniform(-500.0, 500.0, 3)), 0.0, 22.0)
        tracks = [Track(tuple(p[i] + own.position_ned), tuple(v[i]), id=i) for i in range(n)]
        vel = rng.uniform(-30.0, 30.0, 3)
        horizon = float(rng.uniform(0.0, 90.0))
        want = detect_threats(
            own, tracks, cfg, look_ahead_s=horizon, ownship_velocity_ned=vel
        ).enters_volume
        got = entry_conflicts(own, tracks, cfg, horizon, vel)
        assert got.dtype == want.dtype and got.shape == want.shape
        np.testing.assert_array_equal(got, want)
        flagged += int(got.sum())
    assert flagged > 20


def reference_turns(
    course_rad: float,
    speed_mps: float,
    targets_rad: FloatArray,
    turn_rate_rps: float,
    times_s: FloatArray,
) -> FloatArray:
    """project_turns as the two-branch np.where form computed it."""
    delta = (targets_rad - course_rad + math.pi) % (2 * math.pi) - math.pi
    turn_s = np.abs(delta) / turn_rate_rps
    sign = np.sign(delta)
    t = times_s[None, :]
    in_turn = np.minimum(t, turn_s[:, None])
    omega = (sign * turn_rate_rps)[:, None]
    safe = np.where(omega != 0.0, omega, 1.0)
    heading = course_rad + omega * in_turn
    arc_n = np.where(
        omega != 0.0,
        speed_mps * (np.sin(heading) - math.sin(course_rad)) / safe,
        speed_mps * in_turn * math.cos(course_rad),
    )
    arc_e = np.where(
        omega != 0.0,
        -speed_mps * (np.cos(heading) - math.cos(course_rad)) / safe,
        speed_mps * in_turn * math.sin(course_rad),
    )
    straight = t - in_turn
    final = course_rad + omega * turn_s[:, None]
    north = arc_n + speed_mps * straight * np.cos(final)
    east = arc_e + speed_mps * straight * np.sin(final)
    return np.stack([north, east], axis=-1)


def test_project_turns_gives_the_two_branch_forms_bits() -> None:
    rng = np.random.default_rng(15)
    times = np.arange(0.0, 60.0 + 1e-9, 1.0)
    for case in range(200):
        course = float(rng.uniform(-math.pi, math.pi))
        targets = course + rng.uniform(-4.0, 4.0, 40)
        targets[:3] = course  # no turn: the straight rows
        speed, rate = float(rng.uniform(10.0, 40.0)), float(rng.uniform(0.1, 0.6))
        got = project_turns(course, speed, targets, rate, times)
        want = reference_turns(course, speed, targets, rate, times)
        assert got.shape == want.shape and got.tobytes() == want.tobytes(), case
    # all rows straight, and none
    for targets in (np.full(5, 0.3), np.array([1.0, 2.0])):
        assert (
            project_turns(0.3, 20.0, targets, 0.3, times).tobytes()
            == reference_turns(0.3, 20.0, targets, 0.3, times).tobytes()
        )


def test_a_non_finite_row_is_judged_as_the_array_form_judges_it() -> None:
    # a NaN height: numpy's maximum propagates it (no conflict); max() would drop it
    p = np.array([[100.0, 0.0, math.nan], [5000.0, 0.0, 0.0], [100.0, 0.0, 0.0]])
    v = np.array([[-10.0, 0.0, 1.0], [-math.inf, 0.0, 0.0], [math.nan, 0.0, math.nan]])
    with np.errstate(invalid="ignore"):
        want = linear_conflicts_array(p, v, 60.0, 350.0, 65.0)
        np.testing.assert_array_equal(linear_conflicts(p, v, 60.0, 350.0, 65.0), want)
    assert not want[0] and not want[1]
