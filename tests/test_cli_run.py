"""`wellclear run`: the paper's scenario flown both ways, its files and table; bad input."""

from __future__ import annotations

import contextlib
import io
import json
import re
from pathlib import Path

import pandas as pd
import pytest

import encounters
from harness.cli import main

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
    assert list(traj.columns) == ["equipage", "t_s", "object", "north_m", "east_m", "down_m"]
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
