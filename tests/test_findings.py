"""docs/findings.py prints the README's tables from a run directory's own files."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import pytest

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)

SCRIPT = Path(__file__).parents[1] / "docs" / "findings.py"


def _findings() -> ModuleType:
    spec = importlib.util.spec_from_file_location("findings", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _batch_dir(tmp_path: Path) -> Path:
    run = tmp_path / "batch"
    run.mkdir()
    against = {
        "n_nmac": 1, "nmac_ratio": 0.011494, "nmac_ratio_ci95": [0.0, 0.037037],
        "lowc_ratio": 0.15, "lowc_ratio_ci95": [0.11, 0.19],
        "paired_extra_path_m": {"p50": 243.6006}, "paired_extra_path_pct": {"p50": 14.49215},
        "latency_ms": {"p50": 0.2067625, "p99": 41.58057},
    }  # fmt: skip
    summary = {
        "n_encounters": 300, "n_analysed": 299, "failed": 2,
        "equipages": {"none": {"n_nmac": 87, "n_lowc": 300}, "bands": {}, "mvp": {}},
        "comparison": {"against_none": {"mvp": against, "bands": {**against, "n_nmac": 0}}},
    }  # fmt: skip
    (run / "summary.json").write_text(json.dumps(summary))
    (run / "manifest.json").write_text(json.dumps({"spec": {"equipages": ["none", "mvp",
                                                                          "bands"]}}))
    return run


def test_a_batch_table(tmp_path: Path) -> None:
    out = _findings().table(_batch_dir(tmp_path)).splitlines()
    assert out[0] == ("300 encounters, 299 analysed (flown \"ok\" under every equipage); "
                      "unequipped: 87 NMACs, 300 losses of well clear; 2 failed runs")
    assert out[2].startswith("| equipage | NMAC | NMAC ratio [95 %] |")
    # the batch's equipage order, not the summary's
    assert out[4] == ("| mvp | 1 | 0.0115 [0, 0.037] | 0.15 [0.11, 0.19] | 244 m (14.5 %) "
                      "| 0.207 / 41.6 |")
    assert out[5].startswith("| bands | 0 |")
    assert len(out) == 6


def test_a_sweep_table_and_the_command(tmp_path: Path) -> None:
    run = tmp_path / "sweep"
    run.mkdir()
    (run / "sweep.json").write_text(json.dumps({"grid": {"equipage.local-level.d_s": [152.4]}}))
    cols = ["point", "equipage.local-level.d_s", "equipage", "nmac_ratio", "nmac_ratio_lo95",
            "nmac_ratio_hi95", "lowc_ratio", "lowc_ratio_lo95", "lowc_ratio_hi95",
            "extra_path_m_p50", "extra_path_m_p50_lo95", "extra_path_m_p50_hi95",
            "extra_path_pct_p50", "pareto"]  # fmt: skip
    row = ["p000", "152.4", "local-level", "0.0", "0.0", "0.152", "0.8712", "0.8", "0.93",
           "12.31", "7.24", "", "0.7081", "True"]  # fmt: skip
    (run / "sweep.csv").write_text(",".join(cols) + "\n" + ",".join(row) + "\n")
    lines = _findings().table(run).splitlines()
    assert lines[0].startswith("| point | d_s | equipage |")
    assert lines[2] == ("| p000 | 152.4 | local-level | 0 [0, 0.152] | 0.871 [0.8, 0.93] "
                        "| 12.3 [7.24, \u2013] | 0.708 | **yes** |")
    proc = subprocess.run([sys.executable, str(SCRIPT), str(run)], capture_output=True,
                          text=True, check=True)  # fmt: skip
    assert proc.stdout.splitlines() == lines
    empty = tmp_path / "empty"
    empty.mkdir()
    bad = subprocess.run([sys.executable, str(SCRIPT), str(empty)], capture_output=True,
                         text=True)  # fmt: skip
    assert bad.returncode == 2 and "not a finished batch or sweep" in bad.stderr
