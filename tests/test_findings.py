"""docs/findings.py prints docs/findings.md's tables from a run directory's own files, and writes
them into the page."""

from __future__ import annotations

import importlib.util
import json
import re
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import pytest

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)

SCRIPT = Path(__file__).parents[1] / "docs" / "findings.py"
PAGE = Path(__file__).parents[1] / "docs" / "findings.md"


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
        "n_nmac": 1,
        "nmac_ratio": 0.011494,
        "nmac_ratio_ci95": [0.0, 0.037037],
        "lowc_ratio": 0.15,
        "lowc_ratio_ci95": [0.11, 0.19],
        "paired_extra_path_m": {"p50": 243.6006},
        "paired_extra_path_pct": {"p50": 14.49215},
        "latency_ms": {"p50": 0.2067625, "p99": 41.58057},
    }
    summary = {
        "n_encounters": 300,
        "n_analysed": 299,
        "failed": 2,
        "equipages": {"none": {"n_nmac": 87, "n_lowc": 300}, "bands": {}, "mvp": {}},
        "comparison": {"against_none": {"mvp": against, "bands": {**against, "n_nmac": 0}}},
    }
    (run / "summary.json").write_text(json.dumps(summary))
    (run / "manifest.json").write_text(
        json.dumps({"spec": {"equipages": ["none", "mvp", "bands"]}})
    )
    return run


def test_a_batch_table(tmp_path: Path) -> None:
    out = _findings().table(_batch_dir(tmp_path)).splitlines()
    assert out[0] == (
        '300 encounters, 299 analysed (flown "ok" under every equipage); '
        "unequipped: 87 NMACs, 300 losses of well clear; 2 failed runs"
    )
    assert out[2].startswith("| equipage | NMAC | NMAC ratio [95 %] |")
    # the batch's equipage order, not the summary's
    assert out[4] == (
        "| mvp | 1 | 0.0115 [0, 0.037] | 0.15 [0.11, 0.19] | 244 m (14.5 %) | 0.207 / 41.6 |"
    )
    assert out[5].startswith("| bands | 0 |")
    assert len(out) == 6


def _sweep_dir(tmp_path: Path) -> Path:
    run = tmp_path / "sweep"
    run.mkdir()
    (run / "sweep.json").write_text(json.dumps({"grid": {"equipage.local-level.d_s": [152.4]}}))
    cols = [
        "point",
        "equipage.local-level.d_s",
        "equipage",
        "nmac_ratio",
        "nmac_ratio_lo95",
        "nmac_ratio_hi95",
        "lowc_ratio",
        "lowc_ratio_lo95",
        "lowc_ratio_hi95",
        "extra_path_m_p50",
        "extra_path_m_p50_lo95",
        "extra_path_m_p50_hi95",
        "extra_path_pct_p50",
        "pareto",
    ]
    row = [
        "p000",
        "152.4",
        "local-level",
        "0.0",
        "0.0",
        "0.152",
        "0.8712",
        "0.8",
        "0.93",
        "12.31",
        "7.24",
        "",
        "0.7081",
        "True",
    ]
    (run / "sweep.csv").write_text(",".join(cols) + "\n" + ",".join(row) + "\n")
    return run


def test_a_sweep_table_and_the_command(tmp_path: Path) -> None:
    run = _sweep_dir(tmp_path)
    lines = _findings().table(run).splitlines()
    assert lines[0].startswith("| point | d_s | equipage |")
    assert lines[2] == (
        "| p000 | 152.4 | local-level | 0 [0, 0.152] | 0.871 [0.8, 0.93] "
        "| 12.3 [7.24, \u2013] | 0.708 | **yes** |"
    )
    proc = subprocess.run(
        [sys.executable, str(SCRIPT), str(run)], capture_output=True, text=True, check=True
    )
    assert proc.stdout.splitlines() == lines
    empty = tmp_path / "empty"
    empty.mkdir()
    bad = subprocess.run([sys.executable, str(SCRIPT), str(empty)], capture_output=True, text=True)
    assert bad.returncode == 2 and "not a finished batch or sweep" in bad.stderr


def _page(*names: str) -> str:
    stale = "stale\n| a |"
    tables = "".join(
        f"before {n}\n\n<!-- findings.py {n} -->\n{stale}\n<!-- /findings.py -->\n\n" for n in names
    )
    return "# Findings\n\n" + tables + "after\n"


def test_the_page_is_written_from_its_run_dirs(tmp_path: Path) -> None:
    findings = _findings()
    batch, sweep = _batch_dir(tmp_path), _sweep_dir(tmp_path)
    page = tmp_path / "findings.md"
    page.write_text(_page("batch", "sweep"))
    proc = subprocess.run(
        [sys.executable, str(SCRIPT), "--page", str(page)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr
    text = page.read_text()
    assert findings.blocks(text) == [
        ("batch", findings.table(batch)),
        ("sweep", findings.table(sweep)),
    ]
    # the prose about the tables is kept as it was
    assert text.startswith("# Findings\n\nbefore batch\n\n<!-- findings.py batch -->\n300 ")
    assert "before sweep\n\n<!-- findings.py sweep -->\n| point |" in text
    assert text.endswith("<!-- /findings.py -->\n\nafter\n") and "stale" not in text


def test_a_page_naming_an_unfinished_run_is_left_as_it_was(tmp_path: Path) -> None:
    _batch_dir(tmp_path)
    (tmp_path / "empty").mkdir()
    page = tmp_path / "findings.md"
    page.write_text(_page("batch", "empty"))
    before = page.read_bytes()
    proc = subprocess.run(
        [sys.executable, str(SCRIPT), "--page", str(page)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip() == (
        f"findings: {tmp_path / 'empty'}: neither summary.json nor "
        "sweep.csv: not a finished batch or sweep"
    )
    assert page.read_bytes() == before


NUMBER = r"(-?[0-9.]+(e[+-]?\d+)?|\u2013|inf)"
INTERVAL = rf"{NUMBER} \[{NUMBER}, {NUMBER}\]"
# the cells findings.py prints, from the first equipage column on
BATCH_CELLS = [
    r"[\w-]+",
    r"\d+",
    INTERVAL,
    INTERVAL,
    rf"{NUMBER} m \({NUMBER} %\)",
    rf"{NUMBER} / {NUMBER}",
]
SWEEP_CELLS = [r"[\w-]+", INTERVAL, INTERVAL, INTERVAL, NUMBER, r"\*\*yes\*\*|no"]


def test_the_findings_page_holds_the_scripts_tables() -> None:
    """Each table of docs/findings.md is in the form the script prints, below the command that
    made its run directory, so that `--page` can write it again."""
    findings = _findings()
    text = PAGE.read_text(encoding="utf-8")
    found = findings.blocks(text)
    assert [name for name, _ in found] == [
        "runs/eq300",
        "runs/eq300-noisy",
        "runs/eq300-turb",
        "runs/sweep",
    ]
    batch_header = findings.markdown(findings.BATCH_HEADER, []).splitlines()
    for name, body in found:
        assert re.search(
            rf"^    wellclear (batch|sweep) .*--out {re.escape(name)}$", text, re.MULTILINE
        ), f"no command writes {name}"
        assert f"    python docs/findings.py {name}\n" in text
        lines = body.splitlines()
        if name == "runs/sweep":
            header = lines[0]
            assert header.startswith("| point | c_z | d_s | h_s | equipage | NMAC ratio [95 %] |")
            rows = lines[2:]
        else:
            assert re.fullmatch(
                r'300 encounters, 300 analysed \(flown "ok" under every '
                r"equipage\); unequipped: \d+ NMACs, \d+ losses of well clear; "
                r"\d+ failed runs",
                lines[0],
            ), lines[0]
            assert lines[1] == "" and lines[2:4] == batch_header
            header, rows = lines[2], lines[4:]
        assert rows, f"{name}: no rows"
        cells = SWEEP_CELLS if name == "runs/sweep" else BATCH_CELLS
        for row in rows:
            assert row.count("|") == header.count("|"), f"{name}: {row}"
            tail = [c.strip() for c in row.strip("|").split("|")][-len(cells) :]
            bad = [c for c, p in zip(tail, cells, strict=True) if not re.fullmatch(p, c)]
            assert not bad, f"{name}: {row}: not in the script's form: {bad}"
