"""The MIT LL encounter model: settings, the pairing's two published defects avoided, exact
weights, the geometry the flown tables give."""

from __future__ import annotations

import hashlib
import math
import pickle
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy import integrate, special  # type: ignore[import-untyped]
from scipy import stats as sps

from encounters import InputError, model_from_name, validate
from encounters.mitll import vendored_path
from encounters.mitll.model import MitllEncounterModel, mean_relative_speed
from encounters.mitll.settings import MitllSettings, load_settings, settings_from_dict
from encounters.mitll.units import FT_M
from encounters.motion import closest_pass
from encounters.random_model import MODELS_DIR, model_from_toml, sample_seed_sequence
from encounters.types import NMAC_VOLUME

FT_S = 0.3048


@pytest.fixture(scope="module")
def model() -> MitllEncounterModel:
    return MitllEncounterModel()


def _draw(model: MitllEncounterModel, index: int, seed: int = 5) -> tuple:
    rng = np.random.default_rng(sample_seed_sequence(seed, index))
    return model.sample_with_draws(rng, encounter_id=f"t-{index}")


# -- the relative speed: the complete elliptic integral in its parameter m = k^2 --------------


def _integrated(v1: float, v2: float) -> float:
    value, _ = integrate.quad(
        lambda a: abs(v1 - v2 * complex(math.cos(a), math.sin(a))),
        0.0,
        2.0 * math.pi,
        epsabs=1e-12,
        epsrel=1e-12,
        limit=200,
    )
    return float(value / (2.0 * math.pi))


@pytest.mark.parametrize(
    ("v1", "v2"), [(150 * FT_S, 100 * FT_S), (22.0, 60.0), (22.0, 22.0), (5.0, 120.0), (40.0, 0.0)]
)
def test_mean_relative_speed_is_the_integral_over_uniform_heading(v1: float, v2: float) -> None:
    assert mean_relative_speed(v1, v2) == pytest.approx(_integrated(v1, v2), rel=1e-9)
    assert mean_relative_speed(v2, v1) == pytest.approx(mean_relative_speed(v1, v2), rel=1e-12)


def test_the_modulus_in_place_of_the_parameter_is_two_percent_low() -> None:
    # The published pairing tool's defect: E(k) instead of E(m = k^2). The test above tells
    # them apart by far more than its tolerance.
    v1, v2 = 150 * FT_S, 100 * FT_S
    k = math.sqrt(4 * v1 * v2) / (v1 + v2)
    wrong = 2 / math.pi * (v1 + v2) * special.ellipe(k)
    assert wrong / _integrated(v1, v2) == pytest.approx(0.98, abs=0.005)
    assert mean_relative_speed(22.0, 22.0) == pytest.approx(4 * 22.0 / math.pi)


# -- settings ------------------------------------------------------------------------------


def test_the_shipped_file_is_the_default_settings() -> None:
    assert load_settings(MODELS_DIR / "mitll.toml") == MitllSettings()
    s = MitllSettings()
    assert settings_from_dict(s.to_dict()) == s  # to_dict is the file's table
    m = model_from_name("mitll")
    assert isinstance(m, MitllEncounterModel)
    d = m.to_dict()
    assert d["parameter_file"] == "uncor_1200only_fwse_v1p2.txt"
    assert d["sha256"] == m.bayes_net.sha256 and len(d["sha256"]) == 64
    assert d["parameter_shipped"] is True and d["settings"] == s.to_dict()


BAD_SETTINGS = [
    ("bar = 1", "bar", "unknown key"),
    ('kind = "other"', "kind", "unknown model kind 'other'"),
    ("[intruder]\nfoo = 1", "intruder.foo", "unknown key"),
    ("[intruder]\naltitude_layer = 9", "intruder.altitude_layer", "not a bin of L"),
    ("[intruder]\naltitude_layer = 1.5", "intruder.altitude_layer", "whole number"),
    ('[intruder]\nclass = "jet"', "intruder.class", "unknown class"),
    ("[intruder]\nmin_altitude_ft = -1.0", "intruder.min_altitude_ft", ">= 0"),
    ("[intruder]\nmin_altitude_ft = 1000.0", "intruder.min_altitude_ft", "no intruder fits"),
    ('[geometry]\nhmd_max_ft = "x"', "geometry.hmd_max_ft", "finite number"),
    ("[geometry]\nt_cpa_s = [60.0, 30.0]", "geometry.t_cpa_s", "lo <= hi"),
    ("[geometry]\nt_cpa_s = [30.0, nan]", "geometry.t_cpa_s[1]", "finite number"),
    ("[geometry]\nn_intruders_p = [0.5, 0.4]", "geometry.n_intruders_p", "summing to 1"),
    ("[geometry]\nduration_after_cpa_s = 15.0", "geometry.duration_after_cpa_s", ">= 20"),
    ("[geometry]\nvmd_max_ft = 0.0", "geometry.vmd_max_ft", "> 0"),
    ("[ownship]\naltitude_ft = [10.0, 400.0]", "ownship.altitude_ft", "floor"),
    ("[ownship]\nairspeed_mps = 40.0", "ownship.airspeed_mps", "range"),
    ("[ownship]\np_dogleg = 1.5", "ownship.p_dogleg", "probability"),
    ("[proposal]\ncore_fraction = 1.0", "proposal.core_fraction", "< 1"),
    ("[proposal]\ncore_hmd_ft = 5000.0", "proposal.core_hmd_ft", "hmd_max_ft"),
    ("[fixed]\nQ = 1", "fixed.Q", "no variable 'Q'"),
    ("[fixed]\nA = 7", "fixed.A", "not a bin of A"),
    ('[fixed]\nA = "x"', "fixed.A", "bin >= 1"),
    ("[fixed]\nL = 2", "fixed.L", "give it once"),
    ('parameter_file = "nope.txt"', "parameter_file", "no such file"),
    ('parameter_file = "balloon_v1"', "parameter_file", "conventional aircraft"),
    ("pseudo_count_initial = -1.0", "pseudo_count_initial", ">= 0"),
    ("fixed = 3", "fixed", "table"),
    ("intruder = 3", "intruder", "table"),
]


@pytest.mark.parametrize(
    ("text", "field", "problem"), BAD_SETTINGS, ids=[f for _, f, _ in BAD_SETTINGS]
)
def test_a_bad_setting_is_one_line_naming_file_and_key(
    tmp_path: Path, text: str, field: str, problem: str
) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(f'kind = "mitll"\n{text}\n' if not text.startswith("kind") else text + "\n")
    with pytest.raises(InputError) as err:
        model_from_name(path)
    message = str(err.value)
    assert message.startswith(f"{path}: {field}: "), message
    assert problem in message and "\n" not in message


def test_a_parameter_file_by_path_relative_to_the_settings(tmp_path: Path) -> None:
    shutil.copy(vendored_path("uncor_1200code_v2p1"), tmp_path / "standard.txt")
    path = tmp_path / "mine.toml"
    path.write_text(
        'kind = "mitll"\nname = "mine"\nparameter_file = "standard.txt"\n'
        "[intruder]\naltitude_layer = 1\n"
    )
    m = model_from_toml(path)
    assert isinstance(m, MitllEncounterModel)
    d = m.to_dict()
    assert d["name"] == "mine" and d["parameter_file"] == "standard.txt"
    assert d["parameter_shipped"] is False
    assert (
        d["sha256"] == hashlib.sha256(vendored_path("uncor_1200code_v2p1").read_bytes()).hexdigest()
    )
    enc = m.sample(np.random.default_rng(3))
    validate(enc)
    unknown = tmp_path / "k.toml"
    unknown.write_text('kind = "wave"\n')
    with pytest.raises(InputError, match=r"k.toml: kind: unknown model kind 'wave'"):
        model_from_name(unknown)


# -- sampled encounters ---------------------------------------------------------------------


def test_encounters_validate_and_the_geometry_is_what_the_tables_give(
    model: MitllEncounterModel,
) -> None:
    agree = 0
    n = 40
    s = model.settings
    for i in range(n):
        enc, draws = _draw(model, i)
        validate(enc, enc.id)
        assert enc.weight == pytest.approx(math.prod(d.weight for d in draws), rel=1e-12)
        wind = enc.environment.wind_ned
        for intr, d in zip(enc.intruders, draws, strict=True):
            assert intr.track is not None and not intr.maneuvers
            assert intr.intruder_class == s.intruder_class
            assert intr.track.times_s[-1] >= enc.duration_s
            # At the sampled t_cpa the flown table is where the draw put it: hmd beside the
            # ownship's nominal position, vmd above, the relative velocity perpendicular.
            po, vo = enc.ownship.nominal_states_at([d.t_cpa_s], wind)
            pi, vi = intr.states_at([d.t_cpa_s])
            rel, vrel = pi[0] - po[0], vi[0, :2] - vo[0, :2]
            assert math.hypot(rel[0], rel[1]) == pytest.approx(d.hmd_m, abs=1e-6)
            assert -rel[2] == pytest.approx(d.vmd_m, abs=1e-6)
            assert float(np.dot(rel[:2], vrel)) == pytest.approx(
                0.0, abs=1e-6 * np.linalg.norm(vrel) + 1e-9
            )
            cross = vrel[0] * rel[1] - vrel[1] * rel[0]  # > 0: left of the relative velocity
            assert cross * d.side >= 0 or d.hmd_m < 1e-9
            # The written geometry is the nominal closest pass of the flown table.
            found = closest_pass(
                enc.ownship,
                intr,
                wind,
                enc.duration_s,
                (NMAC_VOLUME.horizontal_m, NMAC_VOLUME.vertical_m),
            )
            g = intr.geometry
            assert g is not None
            assert (g.t_cpa_s, g.hmd_m, g.vmd_m, g.approach_angle_deg) == (
                found.t_cpa_s,
                found.hmd_m,
                found.vmd_m,
                found.approach_angle_deg,
            )
            if abs(g.t_cpa_s - d.t_cpa_s) < 2e-3:
                assert g.hmd_m == pytest.approx(d.hmd_m, abs=0.01)
                assert g.vmd_m == pytest.approx(d.vmd_m, abs=0.01)
                agree += 1
            # The floor and the start.
            t = np.arange(0.0, enc.duration_s, 0.05)
            pos, _ = intr.states_at(t)
            assert -pos[:, 2].max() >= s.min_altitude_ft * FT_M - 1e-6
            p0, _ = intr.states_at([0.0])
            h0 = math.hypot(*(p0[0, :2] - enc.ownship.position_ned[:2]))
            v0 = abs(p0[0, 2] - enc.ownship.position_ned[2])
            assert not (
                h0 < s.min_initial_horizontal_ft * FT_M and v0 < s.min_initial_vertical_ft * FT_M
            )
        assert enc.geometry == enc.intruders[0].geometry
    # Only a track that turns back passes closer at another time.
    assert agree >= 0.9 * n


def test_the_same_seed_gives_the_same_encounter_even_after_pickling(
    model: MitllEncounterModel,
) -> None:
    a, _ = _draw(model, 7)
    clone = pickle.loads(pickle.dumps(model))
    assert len(pickle.dumps(model)) < 10_000  # the tables are read again, not sent
    b, _ = _draw(clone, 7)
    assert a == b
    with pytest.raises(InputError, match="sha256"):
        MitllEncounterModel(expect_sha256="0" * 64)


def test_the_minimum_initial_vertical_separation_is_its_own_setting() -> None:
    # The published tool gives the vertical minimum the horizontal one's value. Here a start
    # is refused only within both: with every start within the horizontal minimum, the
    # vertical one decides alone (for the worst vmd the proposal could draw, so the tracks
    # kept climb or descend 150 ft more than vmd_max relative to the ownship by t_cpa).
    far = 1e6
    keep = MitllEncounterModel(
        replace(
            MitllSettings(),
            min_initial_horizontal_ft=far,
            min_initial_vertical_ft=150.0,
            vmd_max_ft=100.0,
        )
    )
    for i in range(6):
        enc, _ = _draw(keep, i)
        p0, _ = enc.intruders[0].states_at([0.0])
        assert abs(p0[0, 2] - enc.ownship.position_ned[2]) >= 150.0 * FT_M
    refuse_all = replace(
        MitllSettings(), min_initial_horizontal_ft=far, min_initial_vertical_ft=far
    )
    with pytest.raises(InputError, match="no valid intruder"):
        _draw(MitllEncounterModel(refuse_all), 0)


# -- exact weights ---------------------------------------------------------------------------


@pytest.mark.parametrize("low_ft", [-500.0, -60.0, 40.0, 300.0])
def test_the_weights_undo_the_proposal_exactly(model: MitllEncounterModel, low_ft: float) -> None:
    # Under the proposal, E[w g(hmd, vmd)] = E_p[g] for the target p: hmd uniform in
    # [0, hmd_max], vmd uniform in [low, vmd_max]. Checked on a grid of cells, the mean
    # weight and the core's share (mean +- 4 standard errors).
    s = model.settings
    low = low_ft * FT_M
    hmd_max, vmd_max = s.hmd_max_ft * FT_M, s.vmd_max_ft * FT_M
    rng = np.random.default_rng(17)
    n = 60_000
    draws = np.array([model._miss(rng, low)[:3] for _ in range(n)])
    h, v, w = draws.T
    assert np.all((h >= 0) & (h <= hmd_max) & (v >= low) & (v <= vmd_max))
    cells = [
        (0.0, s.core_hmd_ft * FT_M, max(low, -s.core_vmd_ft * FT_M), s.core_vmd_ft * FT_M)
    ]  # the core (the NMAC volume)
    edges_h = np.linspace(0.0, hmd_max, 4)
    edges_v = np.linspace(low, vmd_max, 4)
    cells += [
        (a, b, c, d)
        for a, b in zip(edges_h[:-1], edges_h[1:], strict=True)
        for c, d in zip(edges_v[:-1], edges_v[1:], strict=True)
    ]
    for h0, h1, v0, v1 in cells + [(0.0, hmd_max, low, vmd_max)]:
        if v1 <= v0:
            continue
        g = (h >= h0) & (h < h1) & (v >= v0) & (v < v1)
        want = (h1 - h0) / hmd_max * (v1 - v0) / (vmd_max - low)
        got = w * g
        se = got.std() / math.sqrt(n)
        assert abs(got.mean() - want) <= 4 * se + 1e-12, ((h0, h1, v0, v1), got.mean(), want)
    if low < s.core_vmd_ft * FT_M:  # the proposal does concentrate draws in the core
        core = (h < s.core_hmd_ft * FT_M) & (np.abs(v) < s.core_vmd_ft * FT_M)
        assert core.mean() > s.core_fraction
        assert w.max() == pytest.approx(1 / (1 - s.core_fraction))
    else:
        assert np.all(w == 1.0)


def test_heading_is_accepted_in_proportion_to_the_relative_speed(
    model: MitllEncounterModel,
) -> None:
    v_c = np.array([30.0, 0.0])  # the intruder at t_cpa in its track's frame
    vo = np.array([15.0, 15.0])
    bound = 30.0 + math.hypot(15.0, 15.0)
    rng = np.random.default_rng(4)
    psi = np.array([model._heading(rng, v_c, vo, bound)[0] for _ in range(20_000)])
    edges = np.linspace(0.0, 2.0 * math.pi, 13)
    counts, _ = np.histogram(psi, edges)

    def speed(a: float) -> float:
        return abs(complex(math.cos(a), math.sin(a)) * 30.0 - complex(15.0, 15.0))

    mass = np.array(
        [integrate.quad(speed, a, b)[0] for a, b in zip(edges[:-1], edges[1:], strict=True)]
    )
    expected = counts.sum() * mass / mass.sum()
    assert sps.chisquare(counts, expected).pvalue > 1e-3
    # a uniform heading (no acceptance) is far from it
    assert sps.chisquare(counts, np.full(12, counts.sum() / 12)).pvalue < 1e-20


def test_speed_pairs_are_kept_at_their_mean_relative_speed(model: MitllEncounterModel) -> None:
    # Encounters happen at the rate of the mean relative speed: a pair is kept with
    # probability gbar(v_i, v_o) / (v_o + the speed bound), the same constant for every pair.
    rng = np.random.default_rng(21)
    so, n = 22.0, 20_000
    bound = so + model.speed_bound_mps
    for si in (15.0, 22.0, 60.0, 120.0):
        kept = sum(model._keep_speeds(rng, si, so) for _ in range(n))
        p = mean_relative_speed(si, so) / bound
        assert abs(kept / n - p) <= 4 * math.sqrt(p * (1 - p) / n), (si, kept / n, p)
