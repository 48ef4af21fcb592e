"""The random encounter model: stated geometry holds, distributions match, same seed same draw."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

import encounters as E
from encounters.model_config import IntruderClassConfig
from tests.encounters.encounter_walk import walk_legs

MODELS_DIR = Path(E.__file__).parent / "models"


def test_model_follows_the_protocol() -> None:
    model = E.RandomEncounterModel()
    assert isinstance(model, E.EncounterModel)
    assert model.name == "default"
    json.dumps(model.to_dict())
    assert E.model_from_name("default").config == E.RandomModelConfig()


def test_default_model_file_is_the_default_config() -> None:
    assert E.RandomEncounterModel.from_toml(MODELS_DIR / "default.toml").config == (
        E.RandomModelConfig()
    )
    assert E.model_from_name(str(MODELS_DIR / "default.toml")).config == E.RandomModelConfig()


def test_bad_model_files_are_refused(tmp_path: Path) -> None:
    cases = {
        "hmd_m = [400.0, 0.0]": ("hmd_m", "lo > hi"),
        "t_cpa_s = [30.0, nan]": ("t_cpa_s[1]", "finite"),
        "n_intruders_p = [0.5, 0.4]": ("n_intruders_p", "sum to"),
        "p_maneuver = 1.5": ("p_maneuver", "probability"),
        "colour = 3": ("colour", "unknown key"),
        "turbulence_p = { bumpy = 1.0 }": ("turbulence_p.bumpy", "unknown turbulence"),
        '[[classes]]\nname = "jet"\nprobability = 1.0\nspeed_mps = [100.0, 200.0]\n'
        "vertical_rate_mps = [0.0, 1.0]": ("classes[0].name", "unknown class"),
        '[[classes]]\nname = "general-aviation"\nprobability = 1.0\nspeed_mps = [45.0, 400.0]\n'
        "vertical_rate_mps = [0.0, 1.0]": ("classes[0].speed_mps", "hi must be <= 300"),
        '[[classes]]\nname = "small-uas"\nprobability = 1.0\nspeed_mps = [15.0, 45.0]\n'
        "vertical_rate_mps = [0.0, 60.0]": ("classes[0].vertical_rate_mps", "hi must be <= 50"),
        "ownship_airspeed_mps = 60.0": ("ownship_airspeed_mps", "must lie in [14.0, 28.0]"),
        "ownship_airspeed_mps = 10.0": ("ownship_airspeed_mps", "must lie in [14.0, 28.0]"),
        "ownship_altitude_m = [2.0, 100.0]": ("ownship_altitude_m", "lo must be >= 5.0"),
        "t_cpa_s = [30.0, 4000.0]": ("duration_after_cpa_s", "3600.0 s duration limit"),
        "vertical_speed_mps = [1.0, 80.0]": ("vertical_speed_mps", "hi must be <= 50"),
        "turn_rate_deg_s = [1.0, 45.0]": ("turn_rate_deg_s", "hi must be <= 30"),
        "acceleration_mps2 = [0.5, 30.0]": ("acceleration_mps2", "hi must be <= 20"),
    }
    for k, (text, (field, problem)) in enumerate(cases.items()):
        path = tmp_path / f"m{k}.toml"
        path.write_text(text + "\n")
        with pytest.raises(E.InputError) as info:
            E.model_from_name(str(path))
        assert info.value.field == field and problem in info.value.problem, str(info.value)
    with pytest.raises(E.InputError, match="no such model"):
        E.model_from_name("nonexistent-model")


def own_states(enc: E.Encounter, t: float) -> tuple[np.ndarray, np.ndarray]:
    if enc.environment.wind_ned == (0.0, 0.0, 0.0):
        pos = walk_legs(enc.ownship, np.array([t - 1e-3, t, t + 1e-3]))
        return pos[1], (pos[2] - pos[0]) / 2e-3
    pos, vel = enc.ownship.nominal_states_at([t], enc.environment.wind_ned)
    return pos[0], vel[0]


@pytest.mark.parametrize(
    "config",
    [
        E.RandomModelConfig(),
        E.RandomModelConfig(p_maneuver=1.0, p_dogleg=1.0, n_intruders_p=(0.0, 0.5, 0.5)),
        E.RandomModelConfig(wind_speed_mps=(3.0, 10.0), p_maneuver=1.0),
    ],
    ids=["default", "maneuvers-doglegs", "wind"],
)
def test_stated_geometry_holds_within_a_metre(config: E.RandomModelConfig) -> None:
    model = E.RandomEncounterModel(config)
    rng = np.random.default_rng(2024)
    checked = 0
    for _ in range(150):
        enc = model.sample(rng)
        assert enc.geometry == enc.intruders[0].geometry
        for intr in enc.intruders:
            g = intr.geometry
            assert g is not None
            po, vo = own_states(enc, g.t_cpa_s)
            (pi,), (vi,) = intr.states_at([g.t_cpa_s])
            rel = pi - po
            assert math.hypot(rel[0], rel[1]) == pytest.approx(g.hmd_m, abs=1.0)
            assert -rel[2] == pytest.approx(g.vmd_m, abs=1.0)
            angle = math.degrees(math.atan2(vi[1], vi[0]) - math.atan2(vo[1], vo[0]))
            assert (angle - g.approach_angle_deg + 180.0) % 360.0 - 180.0 == pytest.approx(
                0.0, abs=1e-6
            )
            # t_cpa is the stationary point of horizontal range: r . v_rel = 0
            rv = vi[:2] - vo[:2]
            assert abs(rel[:2] @ rv) <= 1e-3 * max(1.0, g.hmd_m) * np.linalg.norm(rv) + 1e-6
            checked += 1
        # valid: starts well away, stays aloft, ownship above 100 m
        for intr in enc.intruders:
            start = np.subtract(intr.position_ned[:2], enc.ownship.position_ned[:2])
            assert np.hypot(*start) >= config.min_start_range_m
            pos, _ = intr.states_at(np.linspace(0.0, enc.duration_s, 200))
            assert np.all(-pos[:, 2] >= config.min_intruder_altitude_m - 1e-9)
        assert -enc.ownship.position_ned[2] > 100.0
        E.validate(enc)
    assert checked >= 150


def test_straight_encounters_have_their_cpa_at_t_cpa() -> None:
    cfg = E.RandomModelConfig(p_maneuver=0.0, p_dogleg=0.0, n_intruders_p=(1.0,), p_level=1.0)
    model = E.RandomEncounterModel(cfg)
    rng = np.random.default_rng(8)
    for _ in range(30):
        enc = model.sample(rng)
        p = E.nominal_pass(enc, 0)
        assert p.t_cpa_s == pytest.approx(enc.geometry.t_cpa_s, abs=0.01)
        assert p.hmd_m == pytest.approx(enc.geometry.hmd_m, abs=0.01)


def test_default_unequipped_nmac_rate_is_meaningful() -> None:
    encs = [E.sample(1, i) for i in range(300)]
    rate = np.mean([e.expect_nmac for e in encs])
    assert 0.2 <= rate <= 0.4
    assert len({e.id for e in encs}) == 300
    assert all(e.weight == 1.0 and e.environment == E.Environment() for e in encs)


def _draws(config: E.RandomModelConfig, n: int, seed: int) -> list[E.Encounter]:
    model = E.RandomEncounterModel(config)
    rng = np.random.default_rng(seed)
    return [model.sample(rng) for _ in range(n)]


def _ks_uniform(values: list[float], lo: float, hi: float) -> float:
    return float(stats.kstest(values, stats.uniform(lo, hi - lo).cdf).pvalue)


def test_distributions_match_the_configuration() -> None:
    # Validity redraws are mostly slow overtakes; the 60-180 deg angles exclude those, so the
    # sample has the configured distributions (test_redraws_are_rare counts them).
    sua = IntruderClassConfig("small-uas", 0.6, (15.0, 45.0), (0.5, 2.5))
    ga = IntruderClassConfig("general-aviation", 0.4, (45.0, 75.0), (1.0, 3.0))
    cfg = E.RandomModelConfig(
        approach_angle_deg=(60.0, 180.0), classes=(sua, ga), p_maneuver=0.25, p_level=0.4
    )
    encs = _draws(cfg, 1200, seed=99)
    intr = [i for e in encs for i in e.intruders]
    g = [i.geometry for i in intr]
    alpha = 1e-3
    assert _ks_uniform([x.t_cpa_s for x in g], *cfg.t_cpa_s) > alpha
    assert _ks_uniform([x.hmd_m for x in g], *cfg.hmd_m) > alpha
    assert _ks_uniform([x.vmd_m for x in g], *cfg.vmd_m) > alpha
    assert _ks_uniform([x.approach_angle_deg for x in g], *cfg.approach_angle_deg) > alpha
    assert _ks_uniform([-e.ownship.position_ned[2] for e in encs], *cfg.ownship_altitude_m) > alpha
    for c in (sua, ga):
        mine = [i for i in intr if i.intruder_class == c.name]
        assert _ks_uniform([i.speed_mps for i in mine], *c.speed_mps) > alpha
        rates = [abs(i.vertical_rate_mps) for i in mine if i.vertical_rate_mps != 0.0]
        assert _ks_uniform(rates, *c.vertical_rate_mps) > alpha
    counts = np.bincount([len(e.intruders) for e in encs], minlength=4)[1:]
    assert stats.chisquare(counts, np.array(cfg.n_intruders_p) * len(encs)).pvalue > alpha
    n_sua = sum(i.intruder_class == "small-uas" for i in intr)
    assert stats.binomtest(n_sua, len(intr), 0.6).pvalue > alpha
    n_level = sum(i.vertical_rate_mps == 0.0 for i in intr)
    assert stats.binomtest(n_level, len(intr), 0.4).pvalue > alpha
    n_man = sum(bool(i.maneuvers) for i in intr)
    assert stats.binomtest(n_man, len(intr), 0.25).pvalue > alpha
    n_dog = sum(len(e.ownship.waypoints_ned) == 2 for e in encs)
    assert stats.binomtest(n_dog, len(encs), cfg.p_dogleg).pvalue > alpha
    t_max = [max(i.geometry.t_cpa_s for i in e.intruders) for e in encs]
    np.testing.assert_allclose([e.duration_s for e in encs], np.array(t_max) + 40.0)


def test_importance_weights_undo_the_oversampling() -> None:
    base = E.RandomModelConfig(n_intruders_p=(1.0,), approach_angle_deg=(90.0, 180.0))
    cfg = E.RandomModelConfig(
        n_intruders_p=(1.0,), approach_angle_deg=(90.0, 180.0), importance_core_fraction=0.6
    )
    encs = _draws(cfg, 2000, seed=4)
    w = np.array([e.weight for e in encs])
    core = np.array([e.geometry.hmd_m < 152.4 and abs(e.geometry.vmd_m) < 30.48 for e in encs])
    p_true = (152.4 / 400.0) * (30.48 / 45.0)
    assert core.mean() > 0.6  # oversampled
    est = np.sum(w * core) / len(w)
    se = np.std(w * core) / math.sqrt(len(w))
    assert abs(est - p_true) < 4 * se
    assert abs(w.mean() - 1.0) < 4 * np.std(w) / math.sqrt(len(w))
    assert all(e.weight == 1.0 for e in _draws(base, 20, seed=4))


def test_sample_is_reproducible_and_order_free() -> None:
    a = [E.sample(7, i) for i in range(5)]
    b = [E.sample(7, i) for i in reversed(range(5))][::-1]
    assert a == b
    assert a[3].id == "rnd-7-3"
    assert E.sample(8, 3) != a[3]
    rng1, rng2 = np.random.default_rng(3), np.random.default_rng(3)
    model = E.RandomEncounterModel()
    e1 = model.sample(rng1)
    e2 = model.sample(rng2, encounter_id="custom")
    assert e1.id.startswith("rnd-") and e2.id == "custom"
    assert e1 == type(e1)(**{**e2.__dict__, "id": e1.id})


@pytest.mark.slow
def test_sample_is_the_same_in_another_process() -> None:
    code = (
        "import encounters as E\n"
        "print('\\x00'.join(E.dumps(E.sample(12345, i)) for i in (0, 17, 301)))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    here = "\x00".join(E.dumps(E.sample(12345, i)) for i in (0, 17, 301))
    assert out == here + "\n"


def test_write_samples_gives_the_batch_encounters(tmp_path: Path) -> None:
    import argparse

    from harness.cli import sample as cmd_sample

    parser = argparse.ArgumentParser()
    cmd_sample.configure(parser)
    args = parser.parse_args(["--n", "3", "--seed", "5", "--first", "10", "--out", str(tmp_path)])
    assert cmd_sample.main(args) == 0
    paths = sorted(tmp_path.glob("*.toml"))
    assert [p.name for p in paths] == ["rnd-5-10.toml", "rnd-5-11.toml", "rnd-5-12.toml"]
    for p, index in zip(paths, (10, 11, 12), strict=True):
        assert E.load(p) == E.sample(5, index)
    with pytest.raises(E.InputError, match="n: must be (>= 1|a positive integer)"):
        cmd_sample.main(parser.parse_args(["--n", "0", "--seed", "5", "--out", str(tmp_path)]))


@pytest.mark.parametrize("angles", [(-180.0, 180.0), (60.0, 180.0)])
def test_redraws_are_rare(angles: tuple[float, float], monkeypatch: pytest.MonkeyPatch) -> None:
    model = E.RandomEncounterModel(E.RandomModelConfig(approach_angle_deg=angles))
    verdicts: list[bool] = []
    usable = model._usable

    def counting(*args: object) -> bool:
        verdicts.append(usable(*args))  # type: ignore[arg-type]
        return verdicts[-1]

    monkeypatch.setattr(model, "_usable", counting)
    rng = np.random.default_rng(1)
    for _ in range(400):
        model.sample(rng)
    redrawn = verdicts.count(False) / len(verdicts)
    assert redrawn < (0.05 if angles[0] < 0 else 0.005)


def test_config_round_trips_through_its_dict() -> None:
    from encounters.model_config import config_from_dict

    cfg = E.RandomModelConfig(
        name="windy", wind_speed_mps=(1.0, 6.0), turbulence_p=(("none", 0.5), ("light", 0.5))
    )
    assert config_from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg
    model = E.RandomEncounterModel(cfg)
    assert model.to_dict()["config"]["turbulence_p"] == {"none": 0.5, "light": 0.5}


def test_numpy_floats_are_written_as_plain_floats(tmp_path: Path) -> None:
    enc = E.load(E.library_file("head-on"))
    from dataclasses import replace

    enc = replace(enc, duration_s=np.float64(130.0), nmac=E.Volume(np.float64(150.0), 30.0))
    assert E.load(E.dump(enc, tmp_path / "np.toml")) == enc


@pytest.mark.parametrize(
    ("content", "field", "problem"),
    [(b'ownship_airspeed_mps = "\xff"\n', "<toml>", "not UTF-8"), (b"n = [\n", "<toml>", "")],
)
def test_unreadable_model_file_is_one_line(
    tmp_path: Path, content: bytes, field: str, problem: str
) -> None:
    path = tmp_path / "model.toml"
    path.write_bytes(content)
    with pytest.raises(E.InputError) as info:
        E.RandomEncounterModel.from_toml(path)
    assert info.value.source == str(path) and info.value.field == field
    assert problem in info.value.problem and "\n" not in str(info.value).strip()
