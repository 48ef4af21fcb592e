"""An equipage in another process, defined by a config file alone, flies `wellclear batch`:
the reference external planner (tests/data/external/reference.py, planner.mvp behind the
JSON-lines protocol) gives the in-process mvp's rows, its manifest records it, and the report
shows it beside the built-ins."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

pytestmark = pytest.mark.slow

REFERENCE = Path(__file__).parents[1] / "data" / "external" / "reference.py"
TIMING = ("wall_time_s", "latency_p50_ms", "latency_p99_ms", "latency_max_ms")


def test_an_external_equipage_flies_a_batch_with_the_in_process_rows(tmp_path: Path) -> None:
    config = tmp_path / "external.toml"
    # The in-process mvp's defaults (LoopConfig's mvp settings and its surveillance range),
    # handed to the process as its options.
    config.write_text(
        "[equipage.ext-mvp]\n"
        f"command = [{json.dumps(sys.executable)}, {json.dumps(str(REFERENCE))}]\n"
        "sensor_range_m = 4000.0\n"
        'options = { logic = "mvp", config = { protected_horizontal_m = 759.6 } }\n'
    )
    out = tmp_path / "run"
    cmd = [
        sys.executable,
        "-m",
        "harness.cli",
        "batch",
        "--n",
        "3",
        "--seed",
        "1",
        "--equipage",
        "none,mvp,ext-mvp",
        "--config",
        str(config),
        "--out",
        str(out),
        "--workers",
        "1",
        "--no-progress",
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    rows = pd.read_csv(out / "encounters.csv")
    assert rows["status"].eq("ok").all()
    mvp = rows[rows["equipage"] == "mvp"].drop(columns=["equipage", *TIMING]).reset_index(drop=True)
    ext = rows[rows["equipage"] == "ext-mvp"].drop(columns=["equipage", *TIMING])
    assert len(mvp) == 3 and (mvp["planner_cycles"] > 0).any()
    pd.testing.assert_frame_equal(mvp, ext.reset_index(drop=True))
    record = json.loads((out / "manifest.json").read_text())["spec"]["loop"]["equipages"]
    assert record["ext-mvp"]["source"] == "config"
    assert record["ext-mvp"]["settings"]["command"] == [sys.executable, str(REFERENCE)]
    assert "ext-mvp" in (out / "report.html").read_text()


def test_a_bad_key_of_an_external_table_is_one_line(tmp_path: Path) -> None:
    config = tmp_path / "external.toml"
    config.write_text('[equipage.ext]\ncommand = ["true"]\ntimeout = 3\n')
    cmd = [
        sys.executable,
        "-m",
        "harness.cli",
        "batch",
        "--n",
        "1",
        "--equipage",
        "none,ext",
        "--config",
        str(config),
        "--out",
        str(tmp_path / "run"),
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2, proc.stderr
    (line,) = proc.stderr.strip().splitlines()
    assert str(config) in line and "equipage.ext.timeout" in line
    assert not (tmp_path / "run").exists()
