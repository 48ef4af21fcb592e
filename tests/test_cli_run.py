"""`wellclear run`: the paper's scenario flown both ways, its files and table; bad input."""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import io
import json
import re
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

import encounters
from aircraft.data import load_aircraft
from harness.cli.common import versions
from harness.cli.main import main
from harness.cli.run import exit_code, trajectory_frame
from harness.flight.config import LoopConfig
from harness.flight.loop import run_encounter
from reports.rundir.manifest import Manifest
from reports.trajectory_plots import encounter_figure, separation_figure
from tests.harness.failing_planner import Failing

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)

PAPER = encounters.library_file("paper-three-intruders")


@pytest.fixture(scope="module")
def both(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, int, str]:
    out = tmp_path_factory.mktemp("run")
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(["run", str(PAPER), "--out", str(out), "--equipage", "both", "--seed", "3"])
    return out, code, buf.getvalue()


def test_both_writes_summary_per_equipage(both: tuple[Path, int, str]) -> None:
    out, code, _ = both
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary) == {"none", "local-level"}
    for eq, s in summary.items():
        assert s["equipage"] == eq and s["status"] == "ok"
        for key in (
            "nmac",
            "lowc",
            "path_length_m",
            "nominal_path_length_m",
            "intruders",
            "planner",
        ):
            assert key in s
        assert [i["id"] for i in s["intruders"]] == ["intruder-1", "intruder-2", "intruder-3"]
        assert {"p50", "p99", "max"} <= set(s["planner"]["latency_ms"])
    assert summary["none"]["nmac"] and not summary["local-level"]["nmac"]
    assert summary["none"]["planner"]["cycles"] == 0
    assert summary["local-level"]["planner"]["cycles"] > 0
    assert summary["local-level"]["planner"]["latency_ms"]["p50"] > 0


def test_trajectory_csv(both: tuple[Path, int, str]) -> None:
    out, _, _ = both
    traj = pd.read_csv(out / "trajectory.csv")
    assert list(traj.columns) == [
        "equipage",
        "t_s",
        "object",
        "north_m",
        "east_m",
        "down_m",
        "roll_rad",
        "pitch_rad",
        "heading_rad",
    ]
    assert set(traj.equipage) == {"none", "local-level"}
    own = traj[(traj.object == "ownship") & (traj.equipage == "none")]
    duration_s = encounters.load(PAPER).duration_s  # recorded at 10 Hz from t = 0
    assert own.t_s.iloc[-1] == pytest.approx(duration_s)
    assert len(own) == round(duration_s * 10) + 1


def test_figures_written(both: tuple[Path, int, str]) -> None:
    out, _, _ = both
    for name in ("encounter.png", "separation.png"):
        data = (out / name).read_bytes()
        assert data.startswith(b"\x89PNG") and len(data) > 20_000


def test_table_printed(both: tuple[Path, int, str]) -> None:
    _, _, text = both
    lines = text.splitlines()
    assert any(line.startswith("none") and "NMAC yes" in line for line in lines)
    assert any(line.startswith("local-level") and "NMAC no" in line for line in lines)
    assert sum("intruder intruder-" in line for line in lines) == 6


def test_single_equipage_summary_is_flat(tmp_path: Path) -> None:
    code = main(["run", str(PAPER), "--out", str(tmp_path), "--equipage", "none"])
    assert code == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["equipage"] == "none" and summary["nmac"] is True


def test_bad_file_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.toml"
    text = re.sub(r"(?m)^duration_s = .*$", "duration_s = -1.0", PAPER.read_text())
    assert "duration_s = -1.0" in text
    bad.write_text(text)
    assert main(["run", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "duration_s" in err


def test_manifest_names_what_made_the_results(both: tuple[Path, int, str]) -> None:
    out, _, _ = both
    raw = json.loads((out / "manifest.json").read_text())
    m = Manifest.from_dict(raw)  # the run directory's one manifest, as a batch writes it
    assert m.kind == "run" and raw["schema_version"] == m.schema_version
    assert m.spec.source.files == (str(PAPER.resolve()),)
    assert m.spec.source.sha256 == (hashlib.sha256(PAPER.read_bytes()).hexdigest(),)
    as_json = json.loads(json.dumps(encounters.encounter_to_dict(encounters.load(PAPER))))
    assert m.spec.source.encounters == (as_json,)
    assert m.spec.seed == 3 and m.spec.equipages == ("none", "local-level")
    assert (m.spec.n, m.spec.first) == (1, 0)
    flown = load_aircraft("aerosonde")  # the aircraft the file names by default
    assert m.spec.loop == json.loads(json.dumps(LoopConfig().flying(flown).to_dict()))
    assert m.spec.loop["aircraft"] == {
        "source": "aerosonde",
        "name": "Aerosonde",
        "reference": flown.reference,
        "sha256": flown.sha256,
        "flight": flown.flight.record(),  # the rate and integrators flown (aircraft.toml)
    }
    assert m.versions == versions() and m.versions["jsbsim"]
    assert m.command.startswith("wellclear run ") and "--seed 3" in m.command


def test_run_and_batch_write_manifests_of_one_shape(
    both: tuple[Path, int, str], tmp_path: Path
) -> None:
    run_dir, _, _ = both
    batch_dir = tmp_path / "batch"
    code = main(
        [
            "batch",
            "--encounters",
            str(PAPER),
            "--n",
            "1",
            "--equipage",
            "none",
            "--out",
            str(batch_dir),
            "--workers",
            "1",
            "--no-progress",
        ]
    )
    assert code == 0

    def shape(value: object) -> object:
        """The keys of a manifest, down to the spec's source (the loop: LoopConfig's)."""
        if isinstance(value, dict):
            return {k: shape(v) for k, v in value.items() if k not in ("loop", "model")}
        return type(value).__name__

    run_m, batch_m = (json.loads((d / "manifest.json").read_text()) for d in (run_dir, batch_dir))
    assert shape(run_m) == shape(batch_m)
    assert (run_m["kind"], batch_m["kind"]) == ("run", "batch")
    assert run_m["spec"]["source"]["files"] == batch_m["spec"]["source"]["files"]


def test_run_prints_nothing_on_stderr(tmp_path: Path) -> None:
    cmd = [sys.executable, "-m", "harness.cli", "run", str(PAPER), "--out", str(tmp_path)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0
    assert done.stderr == ""


@pytest.mark.parametrize("seed", ["-1", "-5"])
def test_negative_seed_exits_2_before_writing(
    seed: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "o"
    assert main(["run", str(PAPER), "--out", str(out), "--seed", seed]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"wellclear: error: arguments: --seed: must be >= 0, got {seed}"
    assert not out.exists()


@pytest.mark.parametrize("kind", ["file", "proc", "under-a-file"])
def test_out_that_cannot_be_created_exits_2_before_flying(
    kind: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    taken = tmp_path / "taken"
    taken.write_text("keep me\n")
    out = {"file": taken, "proc": Path("/proc/wellclear-x"), "under-a-file": taken / "o"}[kind]
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["run", str(PAPER), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"{out}: --out: " in err
    assert buf.getvalue() == ""  # nothing flown, no table
    assert taken.read_text() == "keep me\n"
    assert list(tmp_path.iterdir()) == [taken]


def test_internal_errors_exit_1_outcomes_exit_0() -> None:
    paper = encounters.load(PAPER)
    short = dataclasses.replace(paper, duration_s=3.0)
    ok = run_encounter(short, "none")
    broken = run_encounter(short, Failing())
    timeout = run_encounter(
        short, "none", dataclasses.replace(LoopConfig(), wall_time_budget_s=1e-6)
    )
    assert (ok.status, broken.status, timeout.status) == ("ok", "planner_error", "timeout")
    assert exit_code([ok]) == 0 and exit_code([ok, timeout]) == 0
    assert exit_code([ok, broken]) == 1


def test_a_run_that_failed_before_recording_still_gets_figures() -> None:
    paper = encounters.load(PAPER)
    gone = dataclasses.replace(load_aircraft(), folder=Path("/nonexistent/no-such"))
    failed = run_encounter(paper, "none", LoopConfig(aircraft=gone))
    assert failed.status == "error" and exit_code([failed]) == 1
    frame = trajectory_frame([failed])
    assert frame.empty
    for fig in (encounter_figure(frame, None), separation_figure(frame)):
        (ax,) = fig.axes
        assert any("no data" in t.get_text() for t in ax.texts)
        buf = io.BytesIO()
        fig.savefig(buf, format="png")
        assert buf.getvalue().startswith(b"\x89PNG")


def test_a_failed_run_has_nmac_and_lowc_null_in_summary_json(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # 30 m up in a 10 m/s downdraft, its mission at the 5 m floor: the air takes it into the
    # ground, so the encounter is not flown to its end and its outcome is unknown.
    paper = encounters.load(PAPER)
    own = paper.ownship
    low = dataclasses.replace(
        paper,
        ownship=dataclasses.replace(
            own,
            position_ned=(own.position_ned[0], own.position_ned[1], -30.0),
            waypoints_ned=tuple((n, e, -5.0) for n, e, _ in own.waypoints_ned),
        ),
        environment=dataclasses.replace(paper.environment, wind_ned=(0.0, 0.0, 10.0)),
    )
    path = tmp_path / "ground.toml"
    encounters.dump(low, path)
    out = tmp_path / "run"
    assert main(["run", str(path), "--out", str(out), "--equipage", "none"]) == 0
    text = (out / "summary.json").read_text()
    summary = json.loads(text)
    assert summary["status"] == "diverged" and "ground" in summary["error"]
    assert summary["nmac"] is None and summary["lowc"] is None
    assert '"nmac": null' in text and "false" not in text.split('"planner"')[0]
    assert [i["nmac"] for i in summary["intruders"]] == [None, None, None]
    assert all(isinstance(i["min_horizontal_m"], float) for i in summary["intruders"])
    (line,) = [x for x in capsys.readouterr().out.splitlines() if x.startswith("none")]
    assert "NMAC -" in line and "LoWC -" in line
