"""--config FILE.toml: the loop's settings from a file, every key checked, the shipped
examples by name, the whole config in the manifest."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from aircraft.data import load_aircraft
from encounters.errors import InputError
from harness.equipages import SHIPPED_CONFIGS
from harness.flight.config import LoopConfig
from harness.flight.configfile import load_loop_config, shipped_configs

LIBRARY = Path(__file__).resolve().parents[2] / "encounters" / "library"


def test_shipped_examples_by_name() -> None:
    assert shipped_configs() == tuple(sorted(SHIPPED_CONFIGS))
    assert load_loop_config("truth") == LoopConfig()
    noisy = load_loop_config("noisy-adsb").surveillance
    assert (
        noisy.position_sigma_m,
        noisy.velocity_sigma_mps,
        noisy.latency_s,
        noisy.dropout_probability,
    ) == (15.0, 1.5, 0.5, 0.1)
    radar = load_loop_config("radar-short-range").surveillance
    assert radar.range_m == 1500.0 and radar.rate_hz == 2.0


def test_every_section_sets_its_fields(tmp_path: Path) -> None:
    f = tmp_path / "c.toml"
    f.write_text("""
threat_hold_s = 5
wall_time_budget_s = 60.0
[surveillance]
latency_s = 0.25
[equipage.local-level]
d_s = 300.0
m = 4
collision_check = "samples"
fallback_volumes_m = [[250, 90]]
[equipage.local-level-wc]
d_s = 700.0
[equipage.mvp]
mode = "vertical"
look_ahead_s = 45
[equipage.bands]
heading_step_rad = 0.1
""")
    cfg = load_loop_config(f)
    assert cfg.threat_hold_s == 5.0 and cfg.wall_time_budget_s == 60.0
    assert cfg.surveillance.latency_s == 0.25
    assert (cfg.planner.d_s, cfg.planner.m, cfg.planner.collision_check) == (300.0, 4, "samples")
    assert cfg.planner.k1 == LoopConfig().planner.k1  # the rest as the loop flies it
    assert cfg.fallback_volumes_m == ((250.0, 90.0),)
    assert cfg.planner_wc.d_s == 700.0 and cfg.planner_wc.r == LoopConfig().planner_wc.r
    assert cfg.mvp_mode == "vertical" and cfg.mvp.look_ahead_s == 45.0
    assert cfg.bands.heading_step_rad == 0.1 and cfg.bands.look_ahead_s == 60.0
    assert cfg.mvp.protected_horizontal_m == LoopConfig().mvp.protected_horizontal_m == 759.6


@pytest.mark.parametrize(
    ("text", "key", "problem"),
    [
        ("speed = 3", "speed", "unknown key 'speed'"),
        ("[surveillance]\nsigma = 3", "surveillance.sigma", "unknown key 'sigma'"),
        ("[surveillance]\nrate_hz = 3.0", "surveillance.rate_hz", "must divide 10 Hz"),
        ("[surveillance]\nlatency_s = -1", "surveillance.latency_s", "must be >= 0"),
        ("[surveillance]\nlatency_s = 'soon'", "surveillance.latency_s", "must be a number"),
        ("[surveillance]\nrange_m = true", "surveillance.range_m", "must be a number"),
        ("[equipage.tcas]\nx = 1", "equipage.tcas", "unknown key 'tcas'"),
        ("[equipage.local-level]\nd_s = 0", "equipage.local-level.d_s", "must be"),
        ("[equipage.local-level]\nm = 2.5", "equipage.local-level.m", "must be an integer"),
        ("[equipage.local-level]\nk = 4", "equipage.local-level.k", "must be odd"),
        ("[equipage.local-level]\nsearch = 'bfs'", "equipage.local-level.search", "must be"),
        ("[equipage.local-level]\nradius = 1", "equipage.local-level.radius", "unknown key"),
        (
            "[equipage.local-level]\nfallback_volumes_m = [1, 2]",
            "equipage.local-level.fallback_volumes_m",
            "pairs",
        ),
        ("[equipage.mvp]\nmode = 'sideways'", "equipage.mvp.mode", "must be one of"),
        ("[equipage.bands]\nmode = 'both'", "equipage.bands.mode", "unknown key"),
        ("[equipage.bands]\nlook_ahead_s = -5", "equipage.bands.look_ahead_s", "must be"),
        ("surveillance = 3", "surveillance", "must be a table"),
        ("dt_s = nan", "dt_s", "must be finite"),
        ("this is not toml", "file", "not TOML"),
    ],
)
def test_a_bad_key_is_one_line_naming_file_and_key(
    tmp_path: Path, text: str, key: str, problem: str
) -> None:
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(InputError) as info:
        load_loop_config(f)
    assert info.value.source == str(f) and info.value.field == key
    assert problem in info.value.problem
    assert str(info.value).startswith(f"{f}: {key}: ")


def _wellclear(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "harness.cli", *args], capture_output=True, text=True, timeout=600
    )


@pytest.mark.slow
def test_cli_refuses_a_bad_file_with_exit_2_and_writes_nothing(tmp_path: Path) -> None:
    f = tmp_path / "bad.toml"
    f.write_text("[surveillance]\nsigma = 3\n")
    out = tmp_path / "out"
    for argv in (
        ["batch", "--n", "1", "--out", str(out)],
        ["run", str(LIBRARY / "head-on.toml"), "--out", str(out)],
    ):
        p = _wellclear(*argv, "--config", str(f))
        assert p.returncode == 2, p.stderr
        lines = p.stderr.strip().splitlines()
        assert len(lines) == 1 and f"{f}: surveillance.sigma: unknown key" in lines[0]
        assert "Traceback" not in p.stderr
        assert not out.exists() or not any(out.iterdir())
    p = _wellclear("batch", "--n", "1", "--out", str(out), "--config", "no-such-config")
    assert p.returncode == 2 and "no such file or shipped config" in p.stderr


@pytest.mark.slow
def test_batch_and_run_record_the_config(tmp_path: Path) -> None:
    out = tmp_path / "b"
    p = _wellclear(
        "batch",
        "--encounters",
        str(LIBRARY / "head-on.toml"),
        "--out",
        str(out),
        "--equipage",
        "none,mvp",
        "--config",
        "noisy-adsb",
        "--workers",
        "1",
        "--no-progress",
    )
    assert p.returncode == 0, p.stderr
    manifest = json.loads((out / "manifest.json").read_text())
    loop = manifest["spec"]["loop"]
    assert loop["surveillance"]["position_sigma_m"] == 15.0
    # mvp's settings as flown: its climb rate and bank limit the Aerosonde's
    assert loop["mvp"] == LoopConfig().flying(load_aircraft("aerosonde")).mvp.to_dict()
    assert "--config noisy-adsb" in " ".join(manifest["rerun"])
    out = tmp_path / "r"
    p = _wellclear(
        "run",
        str(LIBRARY / "head-on.toml"),
        "--out",
        str(out),
        "--equipage",
        "bands",
        "--config",
        "radar-short-range",
    )
    assert p.returncode == 0, p.stderr
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["spec"]["loop"]["surveillance"]["range_m"] == 1500.0
    assert "--config radar-short-range" in manifest["command"]
