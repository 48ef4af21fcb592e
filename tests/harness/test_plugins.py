"""Equipages from outside wellclear: the example plugin package (tests/data/plugin_pkg) by
module reference in this process, and installed into a throwaway virtual environment, where
its entry points register it and `wellclear batch` flies it beside the built-ins."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pandas as pd
import pytest

import encounters
from encounters.errors import InputError
from harness.cli.main import main
from harness.equipages import (
    EQUIPAGES,
    EquipageError,
    equipage_record,
    equipage_spec,
    module_files,
)
from harness.flight.configfile import load_loop_config
from harness.flight.contract import PlannerContractError, check_equipage
from harness.flight.loop import run_encounter

ROOT = Path(__file__).resolve().parents[2]
PLUGIN = ROOT / "tests" / "data" / "plugin_pkg"
HEAD_ON = ROOT / "encounters" / "library" / "head-on.toml"
TURN_RIGHT = "wellclear_example_plugin:turn_right"
BROKEN = "wellclear_example_plugin.broken"


@pytest.fixture
def on_path(monkeypatch: pytest.MonkeyPatch) -> None:
    """The plugin's package importable (not installed: module references only)."""
    monkeypatch.syspath_prepend(str(PLUGIN))


def test_a_module_reference_is_an_equipage_named_by_it(on_path: None) -> None:
    spec = equipage_spec(TURN_RIGHT)
    assert spec.name == TURN_RIGHT and spec.source.kind == "module"
    assert spec.label == "turn right from traffic within range_m"
    report = check_equipage(TURN_RIGHT)
    assert report.name == TURN_RIGHT and report.plans > 20 and report.threats == report.plans
    # A Planner class too: each flight a new instance, named by the reference.
    assert check_equipage(f"{BROKEN}:LateCrash").name == f"{BROKEN}:LateCrash"


@pytest.mark.parametrize(
    ("name", "problem"),
    [
        (f"{BROKEN}:Garbage", "at t = 0 s: returned a dict, not a planner.Decision"),
        (f"{BROKEN}:CoinFlip", "not deterministic: at t = "),
    ],
)
def test_the_check_refuses_a_broken_plugin(on_path: None, name: str, problem: str) -> None:
    with pytest.raises(PlannerContractError) as info:
        check_equipage(name)
    assert info.value.planner == name and info.value.problem.startswith(problem)


def test_a_reference_that_names_nothing_is_one_line(on_path: None) -> None:
    for ref, problem in (
        (f"{BROKEN}:Nothing", f"{BROKEN} has no Nothing"),
        ("no_such_plugin:X", "cannot import no_such_plugin: ModuleNotFound"),
        ("wellclear_example_plugin:TurnRightSettings", None),
    ):
        if problem is None:  # a dataclass is no factory of an EquipageSpec
            with pytest.raises(EquipageError, match="gave a TurnRightSettings, not an"):
                equipage_spec(ref)
            continue
        with pytest.raises(EquipageError) as info:
            equipage_spec(ref)
        assert info.value.problem.startswith(problem) and "\n" not in str(info.value)


def test_a_config_table_sets_a_plugins_settings(on_path: None, tmp_path: Path) -> None:
    f = tmp_path / "c.toml"
    f.write_text(f'[equipage."{TURN_RIGHT}"]\nrange_m = 900\nturn_deg = 45\n')
    cfg = load_loop_config(f)
    assert cfg.settings(TURN_RIGHT).range_m == 900.0 and cfg.settings(TURN_RIGHT).leg_m == 1500.0
    assert cfg.to_dict()["equipage_settings"][TURN_RIGHT]["turn_deg"] == 45.0
    for text, key, problem in (
        ("radius = 3", f"equipage.{TURN_RIGHT}.radius", "unknown key 'radius'"),
        ("range_m = 'far'", f"equipage.{TURN_RIGHT}.range_m", "must be a number"),
        ("range_m = -1", f"equipage.{TURN_RIGHT}", "range_m must be positive"),
    ):
        f.write_text(f'[equipage."{TURN_RIGHT}"]\n{text}\n')
        with pytest.raises(InputError) as info:
            load_loop_config(f)
        assert (info.value.source, info.value.field) == (str(f), key)
        assert problem in info.value.problem


@pytest.mark.slow  # flies JSBSim
def test_a_plugin_flies_by_jsbsim_and_one_that_raises_is_a_planner_error(
    on_path: None, tmp_path: Path
) -> None:
    enc = encounters.load(HEAD_ON)
    none = run_encounter(enc, "none")
    flown = run_encounter(enc, TURN_RIGHT)
    assert flown.status == "ok" and flown.equipage == TURN_RIGHT
    assert none.nmac and not flown.nmac  # it turned away from the head-on intruder
    assert flown.planner_cycles > 0 and flown.max_deviation_m > 200.0
    crashed = run_encounter(enc, f"{BROKEN}:LateCrash")
    assert crashed.status == "planner_error" and crashed.equipage == f"{BROKEN}:LateCrash"
    assert crashed.error == "RuntimeError: late-crash gave up at t >= 70 s"


def test_the_record_holds_the_digest_of_the_plugins_file(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    copy = tmp_path / "pkg"
    shutil.copytree(PLUGIN / "wellclear_example_plugin", copy / "wellclear_example_plugin")
    monkeypatch.syspath_prepend(str(copy))
    for module in [m for m in sys.modules if m.startswith("wellclear_example_plugin")]:
        monkeypatch.delitem(sys.modules, module)  # imported from tests/data by another test
    spec = equipage_spec(f"{BROKEN}:LateCrash")
    assert module_files(spec) == [(copy / "wellclear_example_plugin" / "broken.py").resolve()]
    before = equipage_record(spec, None)
    assert before["source"] == "module" and before["distribution"] is None
    assert len(before["sha256"]) == 64
    with (copy / "wellclear_example_plugin" / "broken.py").open("a") as f:
        f.write("# changed\n")
    assert equipage_record(spec, None)["sha256"] != before["sha256"]


def test_batch_refuses_a_broken_plugin_before_writing(
    on_path: None, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    for name, problem in (
        (f"{BROKEN}:Garbage", "returned a dict, not a planner.Decision"),
        (f"{BROKEN}:CoinFlip", "not deterministic"),
    ):
        code = main(
            [
                "batch",
                "--n",
                "2",
                "--equipage",
                f"none,{name}",
                "--out",
                str(out),
                "--workers",
                "1",
                "--no-progress",
            ]
        )
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1, err
        assert err[0].startswith(f"wellclear: error: arguments: --equipage: {name}: ")
        assert problem in err[0]
        assert not out.exists()


def test_every_built_in_passes_check_equipage(capsys: pytest.CaptureFixture[str]) -> None:
    for name in EQUIPAGES:
        assert main(["check-equipage", name]) == 0
        line = capsys.readouterr().out.strip()
        assert line.startswith(f"wellclear check-equipage: {name}: contract kept ("), line


# --- installed into a virtual environment of its own ---


def _venv(tmp: Path) -> Path:
    """A throwaway environment seeing /work/venv's packages, the plugin installed in it."""
    venv = tmp / "venv"
    subprocess.run(
        [sys.executable, "-m", "venv", "--system-site-packages", "--without-pip", str(venv)],
        check=True,
    )
    python = venv / "bin" / "python"
    site = subprocess.run(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
        capture_output=True,
        text=True,
        check=True,
    )
    # The base interpreter's packages are not this one's: see them (pip, setuptools too).
    base = sysconfig.get_path("purelib")
    own = Path(site.stdout.strip())
    (own / "wellclear_base.pth").write_text(f"import site; site.addsitedir({base!r})\n")
    # JSBSim finds its data (aircraft, engines) only under a site directory of the
    # interpreter's own (site.getsitepackages()), as a user's single environment has it.
    (own / "jsbsim").symlink_to(Path(base) / "jsbsim")
    source = tmp / "plugin_pkg"  # built from a copy: the build leaves nothing in tests/data
    shutil.copytree(PLUGIN, source)
    subprocess.run(
        [
            str(python),
            "-m",
            "pip",
            "install",
            "--quiet",
            "--no-deps",
            "--no-build-isolation",
            "--no-index",
            str(source),
        ],
        check=True,
        capture_output=True,
    )
    return python


def _wellclear(python: Path, *args: str) -> subprocess.CompletedProcess[str]:
    env = {"PATH": "/usr/bin:/bin", "PYTHONPATH": str(ROOT), "HOME": str(Path.home())}
    return subprocess.run(
        [str(python), "-m", "harness.cli", *args],
        capture_output=True,
        text=True,
        timeout=1200,
        env=env,
    )


@pytest.mark.slow
def test_an_installed_plugin_is_listed_checked_flown_and_pinned(tmp_path: Path) -> None:
    python = _venv(tmp_path)
    listed = _wellclear(python, "equipages")
    assert listed.returncode == 0, listed.stderr
    lines = {line.split()[0]: line for line in listed.stdout.splitlines()[1:]}
    assert list(lines)[:5] == ["none", "local-level", "local-level-wc", "mvp", "bands"]
    assert (
        "plugin: wellclear-example-plugin 0.3.1 (wellclear_example_plugin:turn_right): "
        "turn right from traffic within range_m"
    ) in lines["turn-right"]
    assert "plugin: wellclear-example-plugin 0.3.1" in lines["late-crash"]

    config = tmp_path / "plugin.toml"
    config.write_text("[equipage.turn-right]\nrange_m = 1500\n")
    out = tmp_path / "run"
    argv = [
        "batch",
        "--n",
        "2",
        "--seed",
        "4",
        "--equipage",
        "none,turn-right,late-crash",
        "--config",
        str(config),
        "--out",
        str(out),
        "--workers",
        "1",
        "--no-progress",
    ]
    flown = _wellclear(python, *argv)
    assert flown.returncode == 0, flown.stderr
    rows = pd.read_csv(out / "encounters.csv")
    assert sorted(rows["equipage"]) == ["late-crash"] * 2 + ["none"] * 2 + ["turn-right"] * 2
    by = rows.set_index(["equipage", "batch_index"])
    assert (by.loc["turn-right", "status"] == "ok").all()
    assert (by.loc["none", "status"] == "ok").all()
    # The plugin that raises: planner_error rows naming its error; the batch went on.
    crashed = by.loc["late-crash"]
    assert (crashed["status"] == "planner_error").all()
    assert (crashed["error"] == "RuntimeError: late-crash gave up at t >= 70 s").all()
    manifest_text = (out / "manifest.json").read_text()
    record = json.loads(manifest_text)["spec"]["loop"]["equipages"]
    assert record["none"] == {"label": "unequipped", "source": "built-in"}
    mine = record["turn-right"]
    assert (mine["distribution"], mine["version"], mine["source"]) == (
        "wellclear-example-plugin",
        "0.3.1",
        "plugin",
    )
    assert mine["settings"]["range_m"] == 1500.0 and len(mine["sha256"]) == 64

    # The same spec resumes; the plugin's files changed, the resume is refused by the field.
    again = _wellclear(python, *argv, "--resume")
    assert again.returncode == 0, again.stderr
    manifest_text = (out / "manifest.json").read_text()
    site = Path(
        subprocess.run(
            [str(python), "-c", "import wellclear_example_plugin as m; print(m.__file__)"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    )
    with site.open("a") as f:
        f.write("# a changed plugin\n")
    refused = _wellclear(python, *argv, "--resume")
    err = refused.stderr.strip().splitlines()
    assert refused.returncode == 2 and len(err) == 1, refused.stderr
    # (one distribution's files: both its equipages changed; the first named)
    assert "manifest.json: spec.loop.equipages.late-crash.sha256: stored " in err[0], err[0]
    assert (out / "manifest.json").read_text() == manifest_text  # nothing stored changed

    # The broken ones are refused before anything is written.
    for name, problem in (
        ("garbage", "returned a dict, not a planner.Decision"),
        ("coin-flip", "not deterministic"),
    ):
        bad = _wellclear(
            python,
            "batch",
            "--n",
            "2",
            "--equipage",
            f"none,{name}",
            "--out",
            str(tmp_path / name),
            "--workers",
            "1",
            "--no-progress",
        )
        err = bad.stderr.strip().splitlines()
        assert bad.returncode == 2 and len(err) == 1, bad.stderr
        assert err[0].startswith(f"wellclear: error: arguments: --equipage: {name}: ")
        assert problem in err[0] and not (tmp_path / name).exists()
        checked = _wellclear(python, "check-equipage", name)
        assert checked.returncode == 2 and problem in checked.stderr
    assert _wellclear(python, "check-equipage", "turn-right").returncode == 0


@pytest.mark.slow  # flies a batch (JSBSim in a worker)
def test_a_run_directory_from_before_the_equipage_record_is_refused_on_resume(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "old"
    argv = [
        "batch",
        "--n",
        "1",
        "--equipage",
        "none",
        "--out",
        str(out),
        "--workers",
        "1",
        "--no-progress",
    ]
    assert main(argv) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["spec"]["loop"].pop("equipages") == {
        "none": {"label": "unequipped", "source": "built-in"}
    }
    old = json.dumps(manifest, indent=2) + "\n"  # as a manifest written before it
    (out / "manifest.json").write_text(old)
    capsys.readouterr()
    assert main([*argv, "--resume"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "manifest.json: spec.loop.equipages: stored None" in err[0], err
    assert (out / "manifest.json").read_text() == old
