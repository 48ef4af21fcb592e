"""The MIT LL sampler against the counts: marginals and joints of the initial network, exact
conditioning on fixed bins, one and two steps of the Markov chain, within-bin resampling,
dequantisation, the track limits and the kinematics.

Every draw is at a fixed seed, so each test is deterministic; a chi-square p-value below
P_MIN fails. The sample sizes make a wrong column order or parent ordering fail by far."""

from __future__ import annotations

import itertools
import math

import numpy as np
import numpy.typing as npt
import pandas as pd
import pytest
from scipy import stats  # type: ignore[import-untyped]

from encounters.errors import InputError
from encounters.mitll import (
    UNITS,
    BayesNetModel,
    TrackLimits,
    load,
    to_si,
    track_from_rates,
    vendored,
    vendored_models,
    vendored_path,
)
from tests.encounters.mitll_exact import (
    bins_of,
    chi2_p,
    compare,
    observed_joint,
    start_state,
    step_joint,
    two_step_joint,
)

P_MIN = 1e-4
STANDARD = "uncor_1200code_v2p1"
FloatArray = npt.NDArray[np.float64]


def table(model: BayesNetModel, label: str) -> FloatArray:
    counts = model.params.initial.counts[model.labels.index(label)]
    assert counts is not None
    return counts


@pytest.fixture(scope="module")
def standard() -> BayesNetModel:
    return vendored(STANDARD)


@pytest.fixture(scope="module")
def initial(standard: BayesNetModel) -> pd.DataFrame:
    return standard.sample_initial(200_000, np.random.default_rng(1))


# -- initial network -------------------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(set(vendored_models()) - {STANDARD}))
def test_marginals_of_every_shipped_model(name: str) -> None:
    model = vendored(name)
    frame = model.sample_initial(100_000, np.random.default_rng(2))
    assert list(frame.columns) == list(model.labels)
    for label in model.labels:
        observed = np.bincount(
            bins_of(model, label, frame[label]),
            minlength=model.params.initial.r[model.labels.index(label)],
        )
        assert chi2_p(observed, table(model, label).sum(axis=0)) > P_MIN, label


def test_marginals_of_the_standard_model(standard: BayesNetModel, initial: pd.DataFrame) -> None:
    for label in standard.labels:
        r = standard.params.initial.r[standard.labels.index(label)]
        observed = np.bincount(bins_of(standard, label, initial[label]), minlength=r)
        assert chi2_p(observed, table(standard, label).sum(axis=0)) > P_MIN, label
    # the README's figures, within 3 standard errors
    n = len(initial)
    for label, share in (("\\dot h", 0.7774), ("\\dot \\psi", 0.885)):
        got = float((initial[label] == 0.0).mean())
        assert abs(got - share) < 3 * math.sqrt(share * (1 - share) / n) + 5e-4, label
    speed = np.bincount(bins_of(standard, "v", initial["v"]), minlength=8) / n
    readme = np.array([0.41, 2.40, 20.06, 41.00, 16.81, 11.66, 7.06, 0.58]) / 100
    assert np.all(np.abs(speed - readme) < 3 * np.sqrt(readme * (1 - readme) / n) + 5e-5)


@pytest.mark.parametrize("child", ["v", "\\dot v", "\\dot h"])
def test_joints_of_the_standard_model(
    standard: BayesNetModel, initial: pd.DataFrame, child: str
) -> None:
    """The network is fully connected, so a child's table, normalised, is the joint of the
    child and every variable before it: configuration = sum of bins, first variable fastest."""
    i = standard.labels.index(child)
    config = np.zeros(len(initial), dtype=np.int64)
    stride = 1
    for label in standard.labels[:i]:
        config += bins_of(standard, label, initial[label]) * stride
        stride *= standard.params.initial.r[standard.labels.index(label)]
    r = standard.params.initial.r[i]
    cell = config * r + bins_of(standard, child, initial[child])
    counts = table(standard, child)
    observed = np.bincount(cell, minlength=counts.size)
    assert chi2_p(observed, counts) > P_MIN


def test_fixed_bins_condition_exactly(standard: BayesNetModel) -> None:
    """Fixing A = 2 (class C) and L = 1 draws G from P(G | A, L), not from P(G); fixing v = 5
    draws G, A, L jointly from P(G, A, L | v) and \\dot v below it as usual."""
    rng = np.random.default_rng(3)
    frame = standard.sample_initial(100_000, rng, fixed={"A": 2, "L": 1})
    assert (frame["A"] == 2).all()
    assert ((frame["L"] >= 500) & (frame["L"] <= 1200)).all()
    # table rows: G + 4 A + 16 L (first parent fastest), so in C order [L, A, G, v]
    joint_v = table(standard, "v").reshape(4, 4, 4, 8)  # [L, A, G, v]
    expected = joint_v[0, 1]  # [G, v] given L = 1, A = 2
    observed = np.zeros((4, 8))
    np.add.at(observed, (frame["G"] - 1, bins_of(standard, "v", frame["v"])), 1)
    assert chi2_p(observed, expected) > P_MIN
    # the unconditioned G marginal is far from this one
    assert chi2_p(observed.sum(axis=1), table(standard, "G").sum(axis=0)) < 1e-6

    frame = standard.sample_initial(100_000, rng, fixed={"v": 5})
    assert ((frame["v"] >= 120) & (frame["v"] <= 140)).all()
    config = (
        (frame["G"] - 1) + 4 * (frame["A"] - 1) + 16 * bins_of(standard, "L", frame["L"])
    ).to_numpy()
    observed_gal = np.bincount(config, minlength=64)
    assert chi2_p(observed_gal, table(standard, "v")[:, 4]) > P_MIN
    vdot = table(standard, "\\dot v")  # rows G + 4A + 16L + 64v
    p_cfg = table(standard, "v")[:, 4] / table(standard, "v")[:, 4].sum()
    rows = vdot[np.arange(64) + 64 * 4]
    conditional = rows / np.maximum(rows.sum(axis=1, keepdims=True), 1.0)  # 0 where p_cfg is
    expected_vdot = (p_cfg[:, None] * conditional).sum(axis=0)
    observed_vdot = np.bincount(bins_of(standard, "\\dot v", frame["\\dot v"]), minlength=5)
    assert chi2_p(observed_vdot, expected_vdot) > P_MIN


def test_a_fixed_bin_of_probability_zero_is_refused() -> None:
    balloon = vendored("balloon_v1")  # no balloon in the counts above 5,000 ft
    with pytest.raises(InputError, match="L=4 has probability 0"):
        balloon.sample_initial(10, np.random.default_rng(0), fixed={"L": 4})
    with pytest.raises(InputError, match="not a bin from 1 to 4"):
        balloon.sample_initial(10, np.random.default_rng(0), fixed={"L": 5})
    with pytest.raises(InputError, match="no variable 'X'"):
        balloon.sample_initial(10, np.random.default_rng(0), fixed={"X": 1})


def test_the_dirichlet_pseudo_count() -> None:
    path = vendored_path("balloon_v1")
    plain = load(path).sample_initial(50_000, np.random.default_rng(4))
    zero = load(path, pseudo_count_initial=0.0).sample_initial(50_000, np.random.default_rng(4))
    pd.testing.assert_frame_equal(plain, zero)
    model = load(path, pseudo_count_initial=1000.0)
    frame = model.sample_initial(50_000, np.random.default_rng(4))
    counts = table(model, "L").sum(axis=0)
    observed = np.bincount(bins_of(model, "L", frame["L"]), minlength=4)
    assert chi2_p(observed, counts + 1000.0) > P_MIN
    assert chi2_p(observed, counts) == 0.0  # bin 4 has no counts but now has draws
    hdot = table(model, "\\dot h") + 1000.0  # per L configuration
    p_l = (counts + 1000.0) / (counts + 1000.0).sum()
    expected = (p_l[:, None] * hdot / hdot.sum(axis=1, keepdims=True)).sum(axis=0)
    observed = np.bincount(bins_of(model, "\\dot h", frame["\\dot h"]), minlength=7)
    assert chi2_p(observed, expected) > P_MIN
    with pytest.raises(InputError, match="pseudo_count_transition"):
        load(path, pseudo_count_transition=-1.0)


def test_dequantisation_uniform_in_the_bin_and_exactly_zero_in_the_zero_bin(
    standard: BayesNetModel, initial: pd.DataFrame
) -> None:
    for label in ("L", "v", "\\dot v", "\\dot h", "\\dot \\psi"):
        i = standard.labels.index(label)
        edges = standard.params.boundaries[i]
        assert edges is not None
        b = bins_of(standard, label, initial[label])
        zero = standard.params.zero_bins[i]
        for k in range(edges.size - 1):
            x = initial[label].to_numpy()[b == k]
            if k == zero:
                assert x.size > 1000 and np.all(x == 0.0), label
            elif x.size > 200:
                u = (x - edges[k]) / (edges[k + 1] - edges[k])
                assert stats.kstest(u, "uniform").pvalue > P_MIN, (label, k)


# -- dynamic network --------------------------------------------------------------------------

START = {
    "G": 1,
    "A": 4,
    "L": 2000.0,
    "v": 100.0,
    "\\dot v": 0.0,
    "\\dot h": 0.0,
    "\\dot \\psi": 3.0,
}


@pytest.fixture(scope="module")
def two_steps(standard: BayesNetModel) -> tuple[dict[str, npt.NDArray[np.int16]], int]:
    tracks = standard.sample_tracks(200_000, 2, np.random.default_rng(5), start=START, limits=False)
    return tracks.bins, len(tracks)


def test_one_step_from_a_fixed_start_follows_the_counts_column(
    standard: BayesNetModel, two_steps: tuple[dict[str, npt.NDArray[np.int16]], int]
) -> None:
    bins, _ = two_steps
    s0 = start_state(standard, START)
    for label, b in s0.items():
        assert np.all(bins[standard.labels[label]][:, 0] == b + 1)
    assert compare(observed_joint(standard, bins, 1), step_joint(standard, s0))[0] > P_MIN


def test_two_steps_on_are_a_markov_chain_not_the_fast_path(
    standard: BayesNetModel, two_steps: tuple[dict[str, npt.NDArray[np.int16]], int]
) -> None:
    """Two steps: sum over the first step's states of its probability times the next step
    from there. The published fast path would give the first step's column again."""
    bins, _ = two_steps
    s0 = start_state(standard, START)
    observed = observed_joint(standard, bins, 2)
    assert compare(observed, two_step_joint(standard, s0))[0] > P_MIN
    # the test tells the two apart
    assert compare(observed, step_joint(standard, s0))[0] < 1e-6


def test_one_step_of_the_glider_draws_next_step_parents_first() -> None:
    """The glider's \\dot v(t+1) has \\dot h(t+1) and \\dot \\psi(t+1) as parents."""
    glider = vendored("glider_v1")
    start = {"L": 2000.0, "v": 40.0, "\\dot v": 0.3, "\\dot h": -300.0, "\\dot \\psi": 5.0}
    tracks = glider.sample_tracks(100_000, 1, np.random.default_rng(6), start=start, limits=False)
    s0 = start_state(glider, start)
    assert compare(observed_joint(glider, tracks.bins, 1), step_joint(glider, s0))[0] > P_MIN


def test_within_bin_resampling_at_the_resample_rates(standard: BayesNetModel) -> None:
    tracks = standard.sample_tracks(5_000, 60, np.random.default_rng(7), limits=False)
    for label in ("\\dot v", "\\dot h", "\\dot \\psi"):
        i = standard.labels.index(label)
        b, x = tracks.bins[label], tracks.values[label]
        zero_bin = standard.params.zero_bins[i]
        assert zero_bin is not None
        zero = zero_bin + 1
        same = (b[:, 1:] == b[:, :-1]) & (b[:, 1:] != zero)
        changed = x[:, 1:] != x[:, :-1]
        k, n = int((changed & same).sum()), int(same.sum())
        rate = standard.params.resample_rates[i]
        assert n > 10_000
        assert stats.binomtest(k, n, rate).pvalue > P_MIN, (label, k / n, rate)
        moved = b[:, 1:] != b[:, :-1]
        assert np.all(changed[moved & (b[:, 1:] != zero)])
        assert np.all(x[b == zero] == 0.0)


# -- tracks -----------------------------------------------------------------------------------


def test_the_track_limits_of_the_standard_model(standard: BayesNetModel) -> None:
    """1st percentile of speed in 30-60 kt, 99th in 165-250 kt (the README's marginals)."""
    assert standard.limits == TrackLimits((30.0, 250.0), (-1250.0, 1250.0), 0.0)
    rng = np.random.default_rng(8)
    kept = standard.sample_tracks(2_000, 180, rng)
    assert kept.rejected > 0
    assert np.all(standard.limits.accept(kept.values))
    assert np.all((kept.values["v"] >= 30) & (kept.values["v"] <= 250))
    assert np.all(np.abs(kept.values["\\dot h"]) <= 1250) and np.all(kept.values["L"] >= 0)
    free = standard.sample_tracks(2_000, 180, rng, limits=False)
    assert not np.all(standard.limits.accept(free.values))


def test_a_track_frame_and_its_start(standard: BayesNetModel) -> None:
    track = standard.sample_track(30, np.random.default_rng(9), start=START)
    assert list(track.columns) == ["t_s", *standard.labels]
    assert track["t_s"].tolist() == list(range(31))
    assert track["G"].dtype == np.int64 and track["A"].dtype == np.int64
    assert (track["G"] == 1).all() and (track["A"] == 4).all()
    for label, value in START.items():
        assert track[label].iloc[0] == value
    np.testing.assert_allclose(
        np.diff(track["L"]), track["\\dot h"].iloc[:-1] / 60.0, rtol=0, atol=1e-9
    )
    np.testing.assert_allclose(np.diff(track["v"]), track["\\dot v"].iloc[:-1], rtol=0, atol=1e-9)
    partial = standard.sample_initial(5, np.random.default_rng(9), fixed={"L": 2})
    assert ((partial["L"] >= 1200) & (partial["L"] <= 3000)).all()
    with pytest.raises(InputError, match="outside the model's range"):
        standard.sample_track(10, np.random.default_rng(9), start={"v": 400.0})
    with pytest.raises(InputError, match="whole number of seconds"):
        standard.sample_track(10.5, np.random.default_rng(9))
    with pytest.raises(InputError, match=r"start: outside the track limits \(speed 30 to 250"):
        standard.sample_track(10, np.random.default_rng(9), start={"v": 20.0})
    slow = standard.sample_track(10, np.random.default_rng(9), start={"v": 20.0}, limits=False)
    assert slow["v"].iloc[0] == 20.0
    with pytest.raises(InputError, match="left the limits"):  # decelerates below 30 kt
        standard.sample_tracks(5, 60, np.random.default_rng(9), start={"v": 30.5, "\\dot v": -1.5})
    empty = standard.sample_tracks(0, 10, np.random.default_rng(9))
    assert len(empty) == 0 and empty.values["L"].shape == (0, 11)


def test_the_same_seed_gives_the_same_tracks(standard: BayesNetModel) -> None:
    a = standard.sample_tracks(300, 60, np.random.default_rng(10))
    b = standard.sample_tracks(300, 60, np.random.default_rng(10))
    c = standard.sample_tracks(300, 60, np.random.default_rng(11))
    for label in standard.labels:
        np.testing.assert_array_equal(a.values[label], b.values[label])
    assert not np.array_equal(a.values["L"], c.values["L"])
    pd.testing.assert_frame_equal(a.frame(7), b.frame(7))


def test_track_from_rates_turns_on_a_circle_and_climbs() -> None:
    n_steps, speed, omega, dt = 200, 20.0, 0.1, 1.0
    ned = track_from_rates(
        300.0,
        speed,
        0.5,
        np.zeros((1, n_steps + 1)),
        np.full((1, n_steps + 1), 2.0),
        np.full((1, n_steps + 1), omega),
    )
    xy = ned.position_ned_m[0, :, :2]
    np.testing.assert_allclose(np.linalg.norm(np.diff(xy, axis=0), axis=1), speed * dt)
    (ax, ay), (bx, by), (cx, cy) = xy[:3]
    d = 2 * (ax * (by - cy) + bx * (cy - ay) + cx * (ay - by))
    ux = (
        (ax**2 + ay**2) * (by - cy) + (bx**2 + by**2) * (cy - ay) + (cx**2 + cy**2) * (ay - by)
    ) / d
    uy = (
        (ax**2 + ay**2) * (cx - bx) + (bx**2 + by**2) * (ax - cx) + (cx**2 + cy**2) * (bx - ax)
    ) / d
    radius = speed * dt / (2 * math.sin(omega * dt / 2))
    np.testing.assert_allclose(np.hypot(xy[:, 0] - ux, xy[:, 1] - uy), radius, rtol=1e-9)
    # a right turn from heading 0.5 rad: the centre lies to the right of the first chord
    chord = xy[1] - xy[0]
    assert chord[0] * (uy - xy[0, 1]) - chord[1] * (ux - xy[0, 0]) > 0
    np.testing.assert_allclose(ned.position_ned_m[0, :, 2], -(300.0 + 2.0 * np.arange(201)))
    assert np.all((ned.heading_rad >= -math.pi) & (ned.heading_rad < math.pi))
    assert ned.heading_rad[0, 0] == 0.5
    straight = track_from_rates(
        0.0, 10.0, 0.0, np.full((1, 11), 1.0), np.zeros((1, 11)), np.zeros((1, 11))
    )
    np.testing.assert_allclose(straight.speed_mps[0], 10.0 + np.arange(11))
    np.testing.assert_allclose(straight.position_ned_m[0, -1], [145.0, 0.0, 0.0])


def test_tracks_in_si_agree_with_the_file_units(standard: BayesNetModel) -> None:
    tracks = standard.sample_tracks(50, 120, np.random.default_rng(12))
    heading = np.linspace(-3, 3, 50)
    ned = tracks.to_ned(heading)
    np.testing.assert_allclose(
        -ned.position_ned_m[:, :, 2], tracks.values["L"] * 0.3048, rtol=1e-12
    )
    np.testing.assert_allclose(ned.speed_mps, tracks.values["v"] * 1852 / 3600, rtol=1e-12)
    np.testing.assert_allclose(ned.turn_rate_rad_s, np.radians(tracks.values["\\dot \\psi"]))
    np.testing.assert_allclose(ned.heading_rad[:, 0], heading)
    step = np.linalg.norm(np.diff(ned.position_ned_m[:, :, :2], axis=1), axis=2)
    np.testing.assert_allclose(step, ned.speed_mps[:, :-1], rtol=1e-9)
    si = to_si(tracks.frame(0))
    assert list(si.columns) == [
        "t_s",
        "G",
        "A",
        "altitude_m",
        "airspeed_mps",
        "acceleration_mps2",
        "vertical_rate_mps",
        "turn_rate_rad_s",
    ]
    np.testing.assert_allclose(si["vertical_rate_mps"], tracks.frame(0)["\\dot h"] * 0.00508)
    assert UNITS["\\dot \\psi"].file_unit == "deg/s"


@pytest.mark.parametrize("name", vendored_models())
def test_every_shipped_model_samples_tracks(name: str) -> None:
    model = vendored(name)
    tracks = model.sample_tracks(200, 60, np.random.default_rng(13))
    assert len(tracks) == 200 and tracks.t_s[-1] == 60
    ned = tracks.to_ned()
    assert np.all(np.isfinite(ned.position_ned_m))
    assert np.all(model.limits.accept(tracks.values))
    frame = tracks.frame(0)
    assert list(frame.columns) == ["t_s", *model.labels]


def test_exact_conditioning_matches_brute_force_on_the_weather_balloon() -> None:
    """Fixing \\dot h draws L from P(L | \\dot h) (L is its parent)."""
    model = vendored("weatherballoon_v1")
    frame = model.sample_initial(50_000, np.random.default_rng(14), fixed={"\\dot h": 3})
    hdot = table(model, "\\dot h")  # rows: L's bins
    observed = np.bincount(bins_of(model, "L", frame["L"]), minlength=6)
    assert chi2_p(observed, hdot[:, 2]) > P_MIN
    assert ((frame["\\dot h"] >= 600) & (frame["\\dot h"] <= 900)).all()
    assert list(itertools.islice(frame.columns, 2)) == ["L", "\\dot h"]


def test_a_transition_column_without_counts_keeps_the_bin(standard: BayesNetModel) -> None:
    """L 2, v 5, \\dot v 5, \\dot h 5, \\dot \\psi 1 occurs in the initial counts, but the
    transition data never saw it: \\dot v(t+1) has no counts there (the published sampler
    would jump to \\dot v's first bin, -2 to -1 kt/s)."""
    tr = standard.params.transition
    j = tr.index("\\dot v(t+1)")
    bins = {"L": 1, "v": 4, "\\dot v(t)": 4, "\\dot h(t)": 4, "\\dot \\psi(t)": 0}  # 0-based
    config = sum(bins[tr.labels[q]] * s for q, s in zip(tr.parents[j], tr.strides(j), strict=True))
    counts = tr.counts[j]
    assert counts is not None and counts[config].sum() == 0
    start = {"L": 2000.0, "v": 130.0, "\\dot v": 1.5, "\\dot h": 500.0, "\\dot \\psi": -7.0}
    tracks = standard.sample_tracks(300, 1, np.random.default_rng(15), start=start, limits=False)
    assert np.all(tracks.bins["\\dot v"][:, 1] == 5)
    assert tracks.empty_columns >= 300
