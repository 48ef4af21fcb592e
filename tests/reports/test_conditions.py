"""The conditions box and the caveats come from the manifest and summary.json: each changed
condition changes its words, each caveat appears exactly when its numbers call for it."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import pytest

from reports import caveats, conditions
from reports.build import load_run
from reports.rundir.manifest import Manifest

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)

EQUIPPED = "local-level"


@pytest.fixture(scope="module")
def manifest_dict(batch_dir: Path) -> dict[str, Any]:
    value: dict[str, Any] = json.loads((batch_dir / "manifest.json").read_text())
    return value


def manifest(base: dict[str, Any], **changes: Any) -> Manifest:
    """The batch's manifest with dotted fields replaced ("spec.loop.surveillance.latency_s")."""
    value = copy.deepcopy(base)
    for dotted, new in changes.items():
        *path, last = dotted.split("__")
        target = value
        for key in path:
            target = target[key]
        target[last] = new
    return Manifest.from_dict(value)


def summary(**changes: Any) -> dict[str, Any]:
    """A summary.json of 100 paired encounters: 30 unequipped NMACs, none equipped, 10
    equipped losses of well clear; changes replace top-level keys."""
    out: dict[str, Any] = {
        "n_encounters": 100,
        "n_analysed": 100,
        "failed": 0,
        "failed_encounters": 0,
        "failed_by_status": {},
        "weighted": False,
        "equipped": EQUIPPED,
        "equipages": {
            "none": {
                "n_runs": 100,
                "n_analysed": 100,
                "n_nmac": 30,
                "p_nmac": 0.3,
                "n_lowc": 100,
                "p_lowc": 1.0,
                "latency_ms": {"max": None},
            },
            EQUIPPED: {
                "n_runs": 100,
                "n_analysed": 100,
                "n_nmac": 0,
                "p_nmac": 0.0,
                "p_nmac_ci95": [0.0, 0.037],
                "n_lowc": 10,
                "p_lowc": 0.1,
                "latency_ms": {"max": 20.0},
            },
        },
        "risk_ratio": 0.0,
        "risk_ratio_ci95": [0.0, 0.12],
        "lowc_ratio": 0.1,
        "lowc_ratio_ci95": [0.05, 0.17],
        "induced_nmac": 0,
        "induced_lowc": 0,
    }
    out.update(changes)
    return out


def keys(m: Manifest, s: dict[str, Any], budget_ms: float = 1000.0) -> dict[str, str]:
    return {c.key: c.text for c in caveats.caveats(m, s, EQUIPPED, budget_ms)}


def test_the_model_box_names_a_parameter_file_and_its_sha256(manifest_dict: dict[str, Any]) -> None:
    plain = manifest(manifest_dict)
    assert "parameter file" not in conditions.model_text(plain)
    m = manifest(
        manifest_dict,
        spec__source__model__parameter_file="/data/uncor.txt",
        spec__source__model__sha256="ab12",
    )
    assert conditions.model_text(m) == (
        "'default' (random encounter model); parameter file /data/uncor.txt, sha256 ab12"
    )


def test_surveillance_truth_or_its_noise(manifest_dict: dict[str, Any]) -> None:
    loop = manifest_dict["spec"]["loop"]
    truth = conditions.surveillance_text(loop)
    assert truth.startswith("truth: exact intruder positions and velocities at 1 Hz")
    noisy = copy.deepcopy(loop)
    noisy["surveillance"].update(
        position_sigma_m=15.0,
        velocity_sigma_mps=1.5,
        latency_s=0.5,
        dropout_probability=0.1,
        range_m=2000.0,
    )
    assert conditions.surveillance_text(noisy) == (
        "noisy tracks at 1 Hz: position \u03c3 15 m and velocity \u03c3 1.5 m/s per axis, "
        "latency 0.5 s, dropout 10 %; detection range 2000 m"
    )
    m = manifest(manifest_dict, spec__loop__surveillance=noisy["surveillance"])
    assert "ideal" not in keys(m, summary())
    assert "ideal" in keys(manifest(manifest_dict), summary())


def test_wind_and_turbulence_of_the_model(manifest_dict: dict[str, Any]) -> None:
    calm = manifest(manifest_dict)
    assert conditions.air(calm) == ("no wind; no turbulence", True)
    m = manifest(
        manifest_dict,
        spec__source__model__config__wind_speed_mps=[0.0, 8.0],
        spec__source__model__config__turbulence_p={"none": 0.5, "light": 0.5},
    )
    text, is_calm = conditions.air(m)
    assert text == "wind speed 0\u20138 m/s, direction uniform; turbulence none 50 %, light 50 %"
    assert is_calm is False and "ideal" not in keys(m, summary())


def test_the_planner_configuration_is_named_or_its_changes_listed(
    manifest_dict: dict[str, Any],
) -> None:
    assert manifest_dict["config"]["kind"] == "defaults"  # as `wellclear batch` names it
    assert "flight-tuned defaults" in conditions.planner_text(manifest(manifest_dict))
    flown = manifest_dict["spec"]["loop"]["aircraft"]["name"]
    assert (
        f"defaults (harness.flight.config.LoopConfig), flying the {flown} within its own "
        "limits." in conditions.planner_text(manifest(manifest_dict))
    )
    m = manifest(manifest_dict, spec__loop__planner__k1=5.0)
    assert "the loop's defaults changed in k1 = 5" in conditions.planner_text(m)
    unnamed = copy.deepcopy(manifest_dict)  # written before the writer named its config
    del unnamed["config"]
    text = conditions.planner_text(manifest(unnamed, spec__loop__planner__k1=5.0))
    assert text.startswith("configuration: not named in the manifest")
    assert "defaults changed" not in text  # nothing recorded to compare with
    m = manifest(manifest_dict, spec__loop__planner__name="paper")
    assert "configuration 'paper'" in conditions.planner_text(m)
    m = manifest(manifest_dict, spec__equipages=["none"])
    assert conditions.planner_text(m) == "none: every run flew unequipped"


def test_caveats_appear_when_the_numbers_call_for_them(manifest_dict: dict[str, Any]) -> None:
    m = manifest(manifest_dict)
    base = keys(m, summary())
    # 10 of 100 equipped losses of well clear is no caveat; every unequipped one is
    assert "equipped_lowc" not in base and "unequipped_lowc" in base
    assert (
        "horizontal miss (0\u2013400 m) lies inside the well-clear distance (609.6 m)"
        in base["unequipped_lowc"]
    )
    assert base["no_equipped_nmac"].startswith(
        "No equipped NMAC in 100 encounters: the NMAC ratio's 95 % upper bound 0.12 is the "
        "statement"
    )
    most = summary()
    most["equipages"][EQUIPPED].update(n_lowc=60, p_lowc=0.6)
    assert keys(m, most)["equipped_lowc"].startswith(
        "The equipped ownship lost well clear in 60 of 100 encounters"
    )
    weighted = keys(m, summary(weighted=True, n_effective=37.25))
    assert weighted["weighted"].startswith(
        "Importance-weighted batch: the effective sample size is 37.25 (of 100"
    )
    failed = keys(m, summary(failed=3, failed_encounters=2, failed_by_status={"diverged": 3}))
    assert failed["failed"].startswith(
        "3 run(s) failed (diverged 3) and are excluded with their 2 encounter(s)"
    )
    induced = keys(m, summary(induced_nmac=2))
    assert induced["induced_nmac"].startswith("The equipage induced 2 NMACs")
    assert "latency" in keys(m, summary(), budget_ms=10.0)
    assert not {"weighted", "failed", "induced_nmac", "latency"} & set(base)


def test_the_files_batch_box(hostile_batch: Path) -> None:
    run = load_run(hostile_batch)
    assert conditions.air(run.manifest) == (
        "no wind; no turbulence (from the encounter files)",
        True,
    )
    assert conditions.volumes(run.manifest) == ((152.4, 30.48), (609.6, 76.2))
    text = conditions.encounter_text(run.manifest, {})
    assert text.startswith("One flight of a scripted encounter file")


def test_a_shipped_loop_configuration_is_named(manifest_dict: dict[str, Any]) -> None:
    from harness.flight.configfile import load_loop_config

    noisy = json.loads(json.dumps(load_loop_config("noisy-adsb").to_dict()))
    m = manifest(manifest_dict, spec__loop=noisy, config__kind="shipped", config__name="noisy-adsb")
    text = conditions.planner_text(m)
    assert text.startswith("configuration: the shipped configuration 'noisy-adsb'")
    assert conditions.surveillance_text(m.spec.loop).startswith("noisy tracks at 1 Hz")
    assert "a configuration of its own" in conditions.planner_text(
        manifest(manifest_dict, spec__loop=noisy, config__kind="own")
    )


def test_a_bad_config_record_is_refused_naming_its_field(manifest_dict: dict[str, Any]) -> None:
    from reports.rundir.errors import ManifestError

    with pytest.raises(ManifestError, match="config.kind"):
        manifest(manifest_dict, config__kind="tuned")
    with pytest.raises(ManifestError, match="config.name"):
        manifest(manifest_dict, config__kind="shipped", config__name="")


def test_the_stated_planning_volume_is_the_one_the_planner_flies(
    manifest_dict: dict[str, Any],
) -> None:
    # The writer recorded the volume from planner.volumes; the planner's own threat test
    # (detect_threats) flags an intruder just inside that half-height plus its buffer and
    # not one just outside: the page's "±50 m" is the cylinder flown, not h_s.
    import math

    from harness.flight.config import LoopConfig
    from planner.detection import detect_threats
    from planner.state import OwnshipState, Track

    flown = LoopConfig().planner
    recorded = manifest_dict["volumes"]["local-level"]
    own = {k: v for k, v in recorded.items() if k != "fallbacks"}  # those: the test below
    assert own == {"volume": "planning", "radius_m": flown.d_s, "half_height_m": flown.h_s / 2}
    m = manifest(manifest_dict)
    half = recorded["half_height_m"]
    assert (
        f"planning volume radius {flown.d_s:g} m, \u00b1{half:g} m vertically"
        in conditions.planner_text(m)
    )
    edge = half + flown.threat_buffer_vertical_m
    own = OwnshipState((0.0, 0.0, -100.0), math.pi / 2, 20.0)
    tracks = [
        Track((0.0, 300.0, -100.0 - edge + 0.5), (0.0, -20.0, 0.0), id="inside"),
        Track((0.0, 300.0, -100.0 - edge - 0.5), (0.0, -20.0, 0.0), id="outside"),
    ]
    report = detect_threats(own, tracks, flown)
    assert list(report.is_threat) == [True, False]
    # An old manifest (no volumes recorded) states the same, from the same function.
    old = copy.deepcopy(manifest_dict)
    del old["volumes"]
    assert conditions.planner_text(Manifest.from_dict(old)) == conditions.planner_text(m)
    # A planner smaller than well clear is a caveat naming both volumes.
    text = keys(m, summary())["volume/local-level"]
    assert (
        f"\u00b1{half:g} m vertically, smaller than the well-clear volume (radius 609.6 m, "
        "\u00b176.2 m) in radius and height: it does not try to keep well clear." in text
    )


@pytest.mark.parametrize("equipage", ["local-level", "local-level-wc"])
def test_the_stated_fallback_volumes_are_the_ones_the_planner_flies(
    manifest_dict: dict[str, Any], equipage: str
) -> None:
    # The planner the loop builds for the equipage: its fallback planners' own configs,
    # through planner.volumes' planning_cylinder, are what the manifest records and the page
    # states, in the order they are tried.
    from harness.cli.batch import flown_volumes
    from harness.flight.config import LoopConfig
    from harness.flight.planners import planner_for
    from planner.volumes import planning_cylinder

    avoidance = planner_for(equipage, LoopConfig()).avoidance  # type: ignore[attr-defined]
    flown = [planning_cylinder(p.config) for p in avoidance.fallbacks]
    assert len(flown) >= 2 and flown[0].radius_m > flown[-1].radius_m
    value = copy.deepcopy(manifest_dict)
    value["spec"]["equipages"] = ["none", equipage]
    value["volumes"] = flown_volumes(None, ("none", equipage))
    if equipage == EQUIPPED:
        assert value["volumes"] == manifest_dict["volumes"]  # as the batch's writer recorded
    assert value["volumes"][equipage]["fallbacks"] == [c.to_dict() for c in flown]
    m = Manifest.from_dict(value)
    want = ", then ".join(
        f"radius {c.radius_m:g} m, \u00b1{c.half_height_m:g} m vertically" for c in flown
    )
    assert (
        f"when no plan clears it, the fallback planning volumes in turn: {want}"
        in conditions.planner_text(m)
    )
    # An old manifest (no volumes recorded) states the same, from the same function.
    del value["volumes"]
    assert conditions.planner_text(Manifest.from_dict(value)) == conditions.planner_text(m)
    # No fallback volume configured: said so, not left out.
    none = copy.deepcopy(value)
    none["spec"]["loop"][conditions.FALLBACK_KEYS[equipage]] = []
    assert "no fallback volume" in conditions.planner_text(Manifest.from_dict(none))


def test_an_incomplete_batch_is_a_caveat(manifest_dict: dict[str, Any]) -> None:
    m = manifest(manifest_dict, spec__n=30)
    got = keys(m, summary(n_encounters=4))
    assert got["incomplete"] == (
        "Incomplete batch: 4 of the 30 encounters asked for were flown (the batch stopped "
        "early; resumed in the same folder with the same arguments, it flies the rest): every "
        "figure is over those flown only."
    )
    assert "incomplete" not in keys(m, summary(n_encounters=30))


def test_an_equipage_the_loop_has_no_key_of_is_named_by_its_record() -> None:
    """daidalus, a plugin or an external process: the label and source the writer recorded
    (spec.loop.equipages), never a generic phrase."""
    from reports.conditions import equipage_text

    loop = {
        "equipages": {
            "daidalus": {
                "label": "NASA DAIDALUS v2.0.4",
                "source": "built-in",
                "settings": {"configuration": "sUAS"},
            },
            "turn-right": {
                "label": "turn right from traffic",
                "source": "plugin",
                "distribution": "wellclear-example-plugin",
                "version": "0.3.1",
            },
        }
    }
    assert equipage_text(loop, "daidalus", None) == (
        "'daidalus': NASA DAIDALUS v2.0.4 (configuration 'sUAS')"
    )
    assert equipage_text(loop, "turn-right", None) == (
        "'turn-right': turn right from traffic, plugin wellclear-example-plugin 0.3.1"
    )
    assert "does not describe" in equipage_text({}, "unknown", None)
    # with the loop's defaults at hand (as a report has them): the record's settings still
    ext = {
        "equipages": {
            "ext": {
                "label": "ext (an external process)",
                "source": "config",
                "where": "x.toml",
                "settings": {"timeout_s": 2.0},
            }
        }
    }
    assert equipage_text(ext, "ext", {"planner": {"d_s": 250.0}}) == (
        "'ext': ext (an external process), config x.toml"
    )
