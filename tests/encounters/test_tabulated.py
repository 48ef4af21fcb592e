"""Tabulated intruders: a track of timed states, interpolated by cubic Hermite, built from rates,
written and read in encounter files, validated."""

from __future__ import annotations

import math
import pickle
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import encounters as E
from encounters import IntruderSpec, Maneuver, StateTable
from encounters.motion import track_arrays, wrap_rad
from encounters.validation import TRACK_END_TOLERANCE_S

START = (100.0, -50.0, -200.0)


def uneven_table(seed: int = 3, n: int = 12) -> StateTable:
    """Rows at uneven times with arbitrary (not mutually consistent) positions and velocities."""
    rng = np.random.default_rng(seed)
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.3, 2.5, n - 1))])
    p = rng.uniform(-500.0, 500.0, (n, 3))
    v = rng.uniform(-40.0, 40.0, (n, 3))
    return StateTable.from_arrays(track_arrays(t, p, v))


def tabulated(track: StateTable, ident: str = "intruder-1") -> IntruderSpec:
    return IntruderSpec.tabulated(ident, "small-uas", track)


def closed(heading: float, speed: float, climb: float, *maneuvers: Maneuver) -> IntruderSpec:
    return IntruderSpec("intruder-1", "small-uas", START, heading, speed, climb, maneuvers)


# --- the motion -----------------------------------------------------------------------------


def test_at_the_rows_the_states_are_the_rows_exactly() -> None:
    tab = uneven_table()
    pos, vel = tabulated(tab).states_at(tab.times_s)
    assert np.array_equal(pos, np.array(tab.positions_ned))
    assert np.array_equal(vel, np.array(tab.velocities_ned))
    # one time at a time too (the surveillance's calls)
    for k, t in enumerate(tab.times_s):
        p1, v1 = tab.states_at(t)
        assert tuple(p1[0]) == tab.positions_ned[k] and tuple(v1[0]) == tab.velocities_ned[k]


def test_between_rows_the_velocity_is_the_derivative_of_the_position() -> None:
    tab = uneven_table()
    t = np.random.default_rng(8).uniform(0.0, tab.times_s[-1], 400)
    t = t[np.min(np.abs(t[:, None] - np.array(tab.times_s)[None, :]), axis=1) > 1e-3]
    d = 1e-5
    pos_hi, _ = tab.states_at(t + d)
    pos_lo, _ = tab.states_at(t - d)
    _, vel = tab.states_at(t)
    # central difference of a cubic: exact up to d^2 |p'''| / 6 and the round-off of |p| / d
    np.testing.assert_allclose((pos_hi - pos_lo) / (2 * d), vel, rtol=0.0, atol=1e-4)
    assert np.abs(vel).max() > 20.0  # the comparison is not between zeros


def test_the_path_is_c1_at_every_row() -> None:
    tab = uneven_table()
    inner = np.array(tab.times_s[1:-1])
    eps = 1e-10  # the rows are wild: |p''| up to ~1e4 m/s^2, so v moves ~1e-6 m/s in eps
    p_left, v_left = tab.states_at(inner - eps)  # the end of the previous interval
    p_row, v_row = tab.states_at(inner)
    np.testing.assert_allclose(p_left, p_row, rtol=0.0, atol=1e-6)
    np.testing.assert_allclose(v_left, v_row, rtol=0.0, atol=1e-4)


def test_outside_the_rows_straight_on_along_the_end_velocities() -> None:
    tab = uneven_table()
    last, v_last = np.array(tab.positions_ned[-1]), np.array(tab.velocities_ned[-1])
    dt = np.array([0.5, 3.0, 30.0])
    pos, vel = tab.states_at(tab.times_s[-1] + dt)
    np.testing.assert_allclose(pos, last + dt[:, None] * v_last, rtol=1e-15, atol=1e-12)
    assert np.array_equal(vel, np.tile(v_last, (3, 1)))
    first, v_first = np.array(tab.positions_ned[0]), np.array(tab.velocities_ned[0])
    pos, vel = tab.states_at([-2.0])
    np.testing.assert_allclose(pos[0], first - 2.0 * v_first, rtol=1e-15, atol=1e-12)
    assert np.array_equal(vel[0], v_first)


def _hermite_bounds(speed: float, turn_rate: float, dt: float) -> tuple[float, float]:
    """Cubic Hermite error on a circle of |p''''| = v w^3: h^4/384 on positions, sqrt(3)/216
    h^3 on velocities (the classical bounds), plus round-off."""
    d4 = speed * abs(turn_rate) ** 3
    return d4 * dt**4 / 384 + 1e-9, math.sqrt(3) / 216 * d4 * dt**3 + 1e-9


@pytest.mark.parametrize(
    ("name", "turn_deg_s", "accel", "climb", "dt"),
    [
        ("straight", 0.0, 0.0, 0.0, 1.0),
        ("climb", 0.0, 0.0, 2.5, 1.0),
        ("descent-at-2s", 0.0, 0.0, -4.0, 2.0),
        ("right-turn", 6.0, 0.0, 0.0, 1.0),
        ("left-turn-climbing", -3.0, 0.0, 1.5, 1.0),
        ("accelerating", 0.0, 0.4, 0.0, 1.0),
    ],
)
def test_rates_of_a_constant_motion_give_the_closed_form(
    name: str, turn_deg_s: float, accel: float, climb: float, dt: float
) -> None:
    n = 50
    heading, speed, w = 0.3, 30.0, math.radians(turn_deg_s)
    span = n * dt
    maneuvers = []
    if w:  # a turn that lasts the whole table
        maneuvers.append(
            Maneuver(0.0, turn_rate_rad_s=w, target_heading_rad=heading + w * span * 1.01)
        )
    if accel:
        maneuvers.append(
            Maneuver(0.0, acceleration_mps2=accel, target_speed_mps=speed + 2 * accel * span)
        )
    want = closed(heading, speed, climb, *maneuvers)
    track = StateTable.from_rates(
        START, heading, speed, [w] * n, [accel] * n, [climb] * (n + 1), dt
    )
    got = tabulated(track)
    assert got.position_ned == START and got.speed_mps == pytest.approx(speed, abs=1e-12)
    # at the rows: the closed form, but for the round-off of summing n steps
    rows = np.array(track.times_s)
    np.testing.assert_allclose(rows, dt * np.arange(n + 1))
    p_tab, v_tab = got.states_at(rows)
    p_cf, v_cf = want.states_at(rows)
    np.testing.assert_allclose(p_tab, p_cf, rtol=0.0, atol=1e-9)
    np.testing.assert_allclose(v_tab, v_cf, rtol=0.0, atol=1e-11)
    # between them: within the Hermite bounds (exact for the straight, climbing and
    # accelerating lines, whose positions are at most quadratic)
    t = np.linspace(0.0, span, 20 * n + 7)
    p_tab, v_tab = got.states_at(t)
    p_cf, v_cf = want.states_at(t)
    pos_tol, vel_tol = _hermite_bounds(speed, w, dt)
    assert np.abs(p_tab - p_cf).max() <= pos_tol
    assert np.abs(v_tab - v_cf).max() <= vel_tol


def test_samples_of_a_constant_turn_give_the_closed_form() -> None:
    n, w, speed, psi0 = 40, math.radians(-5.0), 25.0, -2.0
    heading = (psi0 + w * np.arange(n + 1) + np.pi) % (2 * np.pi) - np.pi
    assert np.any(np.diff(heading) > np.pi)  # the samples wrap across -pi / pi
    track = StateTable.from_samples(START, [speed] * (n + 1), heading, [1.0] * (n + 1))
    turn = Maneuver(0.0, turn_rate_rad_s=w, target_heading_rad=wrap_rad(psi0 + w * n * 1.01))
    want = closed(psi0, speed, 1.0, turn)
    t = np.linspace(0.0, n, 801)
    p_tab, v_tab = tabulated(track).states_at(t)
    p_cf, v_cf = want.states_at(t)
    pos_tol, vel_tol = _hermite_bounds(speed, w, 1.0)
    assert np.abs(p_tab - p_cf).max() <= pos_tol
    assert np.abs(v_tab - v_cf).max() <= vel_tol


def test_a_vertical_rate_ramp_gives_the_quadratic_altitude() -> None:
    # The vertical rate varies linearly between its samples at the rows: a ramp from 0 to
    # 4 m/s over 20 s is a constant vertical acceleration of 0.2 m/s^2, the altitude a
    # parabola, which the Hermite curve reproduces exactly.
    n = 20
    climb = 0.2 * np.arange(n + 1)
    track = StateTable.from_rates(START, 0.0, 25.0, [0.0] * n, [0.0] * n, list(climb))
    t = np.linspace(0.0, n, 413)
    pos, vel = track.states_at(t)
    np.testing.assert_allclose(-pos[:, 2], -START[2] + 0.1 * t * t, rtol=0.0, atol=1e-9)
    np.testing.assert_allclose(-vel[:, 2], 0.2 * t, rtol=0.0, atol=1e-12)


def test_rate_sequences_of_the_wrong_length_are_refused() -> None:
    with pytest.raises(E.InputError, match="vertical_rate_mps"):
        StateTable.from_rates(START, 0.0, 20.0, [0.0] * 3, [0.0] * 3, [0.0] * 3)
    with pytest.raises(E.InputError, match="acceleration_mps2"):
        StateTable.from_rates(START, 0.0, 20.0, [0.0] * 3, [0.0] * 2, [0.0] * 4)
    with pytest.raises(E.InputError, match="speed_mps"):
        StateTable.from_samples(START, [20.0] * 3, [0.0] * 2, [0.0] * 3)


def test_vectorised_over_many_times_in_any_order() -> None:
    tab = uneven_table(n=200)
    rng = np.random.default_rng(1)
    t = rng.uniform(-5.0, tab.times_s[-1] + 5.0, 10_000)
    pos, vel = tab.states_at(t)
    assert pos.shape == vel.shape == (10_000, 3)
    order = np.argsort(t)
    p_sorted, v_sorted = tab.states_at(t[order])
    assert np.array_equal(p_sorted, pos[order]) and np.array_equal(v_sorted, vel[order])
    p_one = np.vstack([tab.states_at(x)[0] for x in t[:50]])
    assert np.array_equal(p_one, pos[:50])


# --- the type ---------------------------------------------------------------------------------


def test_start_state_is_the_first_row() -> None:
    track = StateTable(
        (0.0, 10.0),
        ((5.0, 6.0, -100.0), (5.0, 306.0, -120.0)),
        ((0.0, 30.0, -2.0), (0.0, 30.0, -2.0)),
    )
    spec = tabulated(track)
    assert spec.position_ned == (5.0, 6.0, -100.0)
    assert spec.heading_rad == pytest.approx(math.pi / 2, abs=1e-15)
    assert spec.speed_mps == 30.0 and spec.vertical_rate_mps == 2.0
    assert spec.maneuvers == () and spec.track is track


def test_tracks_pickle_compare_and_hash_without_their_arrays() -> None:
    spec = tabulated(uneven_table())
    assert spec.track is not None
    spec.states_at([1.0])  # builds the arrays
    assert "arrays" in vars(spec.track)
    again = pickle.loads(pickle.dumps(spec))
    assert again == spec and hash(again) == hash(spec)
    assert again.track is not None and "arrays" not in vars(again.track)
    assert np.array_equal(again.states_at([1.7])[0], spec.states_at([1.7])[0])
    other = replace(spec.track, times_s=(*spec.track.times_s[:-1], spec.track.times_s[-1] + 1))
    assert other != spec.track


def test_closest_pass_and_geometry_columns_read_the_track() -> None:
    enc = E.load(E.library_file("tabulated-weave"))
    p = E.nominal_pass(enc, 0)
    # the header's figures: CPA at 50 s, 10 m horizontal, 5 m above, climbing at 3 m/s
    assert p.nmac and p.t_cpa_s == pytest.approx(50.0, abs=0.1)
    assert p.hmd_m == pytest.approx(10.0, abs=0.5) and p.vmd_m == pytest.approx(5.0, abs=0.5)
    assert p.climb_rate_mps == pytest.approx(3.0, abs=0.01)
    cols = enc.geometry_columns()
    assert cols["geom_vertical"] == "climbing" and cols["intruder_class"] == "small-uas"


# --- the file format ----------------------------------------------------------------------------


def _tracked_encounter(track: StateTable) -> E.Encounter:
    enc = E.load(E.library_file("head-on"))
    end = track.times_s[-1]
    # a mission the ownship flies within the track's time (the run covers its mission)
    own = replace(enc.ownship, waypoints_ned=((min(2640.0, 0.9 * 22.0 * end), 0.0, -200.0),))
    return replace(enc, duration_s=end, ownship=own, intruders=(tabulated(track),))


def test_a_track_round_trips_exactly(tmp_path: Path) -> None:
    rng = np.random.default_rng(4)
    n = 61
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.1, 3.0, n - 1))])
    p = np.column_stack(
        [rng.uniform(800, 3000, n), rng.uniform(-900, 900, n), -rng.uniform(50, 400, n)]
    )
    v = np.column_stack([rng.uniform(-40, -10, n), rng.normal(0, 5, n), rng.normal(0, 3, n)])
    v[3] = (-20.0, -0.0, 0.0)
    track = StateTable.from_arrays(track_arrays(t, p, v))
    enc = _tracked_encounter(track)
    E.validate(enc)
    path = E.dump(enc, tmp_path / "t.toml")
    again = E.load(path)
    assert again == enc and hash(again) == hash(enc)
    assert again.intruders[0].track == track
    text = path.read_text()
    assert "[intruders.track]" in text and "position_ned_m = [2" not in text
    rows = [line for line in text.splitlines() if line.startswith("    [") and line.count(",") == 7]
    assert len(rows) == n  # one line a row


def test_the_library_file_reads_as_its_header_says() -> None:
    enc = E.load(E.library_file("tabulated-weave"))
    (intr,) = enc.intruders
    assert intr.track is not None and not intr.maneuvers
    tab = intr.track
    assert tab.times_s == tuple(float(k) for k in range(121))
    _, vel = intr.states_at(tab.times_s)
    heading = np.degrees(np.arctan2(vel[:, 1], vel[:, 0])) % 360.0
    assert heading.min() < 225.0 - 25 and heading.max() > 225.0 + 25  # it weaves
    assert np.all(-vel[:, 2] >= 0.99) and np.all(-vel[:, 2] <= 3.01)  # climbs at 1 to 3 m/s


BAD_DIR = Path(__file__).resolve().parents[1] / "data" / "bad_encounters"


def test_the_corpus_track_base_is_good(tmp_path: Path) -> None:
    base = tmp_path / "base.toml"
    base.write_text((BAD_DIR / "base-track.toml.txt").read_text())
    enc = E.load(base)
    assert enc.intruders[1].track is not None
    assert len(list(BAD_DIR.glob("track-*.toml"))) >= 12


# --- what validation refuses of a track built in Python ---------------------------------------


def _refused(enc: E.Encounter) -> E.InputError:
    with pytest.raises(E.InputError) as info:
        E.validate(enc, "here")
    return info.value


def test_validation_of_tracks_built_in_python() -> None:
    track = StateTable.from_rates(
        (1500.0, 0.0, -200.0), math.pi, 30.0, [0.0] * 130, [0.0] * 130, [0.0] * 131
    )
    enc = _tracked_encounter(track)
    E.validate(enc)
    intr = enc.intruders[0]
    tab = track

    def with_track(**changes: object) -> E.Encounter:
        return replace(enc, intruders=(replace(intr, track=replace(tab, **changes)),))

    err = _refused(with_track(velocities_ned=tab.velocities_ned[:-1]))
    assert err.field == "intruders[0].track.rows" and "unequal length" in err.problem
    err = _refused(
        with_track(
            times_s=(0.0,),
            positions_ned=tab.positions_ned[:1],
            velocities_ned=tab.velocities_ned[:1],
        )
    )
    assert err.field == "intruders[0].track.rows" and "at least 2 rows" in err.problem
    nan_row = (tab.positions_ned[5][0], math.nan, tab.positions_ned[5][2])
    err = _refused(
        with_track(positions_ned=(*tab.positions_ned[:5], nan_row, *tab.positions_ned[6:]))
    )
    assert err.field == "intruders[0].track.rows[5][2]" and "finite" in err.problem
    bad_times = (*tab.times_s[:7], tab.times_s[6], *tab.times_s[8:])
    err = _refused(with_track(times_s=bad_times))
    assert err.field == "intruders[0].track.rows[7][0]" and "increase strictly" in err.problem
    err = _refused(replace(enc, duration_s=track.times_s[-1] + TRACK_END_TOLERANCE_S + 0.01))
    assert err.field == "intruders[0].track.rows[130][0]" and "cover the encounter" in err.problem
    E.validate(replace(enc, duration_s=track.times_s[-1] + TRACK_END_TOLERANCE_S))  # the tolerance
    turn = Maneuver(10.0, turn_rate_rad_s=0.05, target_heading_rad=0.0)
    err = _refused(replace(enc, intruders=(replace(intr, maneuvers=(turn,)),)))
    assert err.field == "intruders[0].maneuvers" and "track" in err.problem
    # a start state that is not the first row
    err = _refused(replace(enc, intruders=(replace(intr, speed_mps=31.0),)))
    assert err.field == "intruders[0].speed_mps" and "first row" in err.problem
    err = _refused(replace(enc, intruders=(replace(intr, position_ned=(1500.0, 0.0, -201.0)),)))
    assert err.field == "intruders[0].position_ned_m" and "first row" in err.problem
