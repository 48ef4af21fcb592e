"""The run-store benchmark runs: `wellclear bench --only store_scaling` flies a tiny batch into
a folder and into moto's S3 server, keeps both runs, and `--report-only` measures the report
on them again (a fresh S3 server holding the kept objects). No timing is asserted: the
figures are checked for being measured at all, and for agreeing with what was stored."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from harness.cli.bench import benchmarks_dir

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)

pytest.importorskip("moto")

N = 3


def run(*argv: str) -> dict[str, object]:
    proc = subprocess.run([*argv, "--json"], capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert isinstance(out, dict)
    return out


def test_store_scaling_keeps_its_runs_and_measures_their_report(tmp_path: Path) -> None:
    keep = tmp_path / "kept"
    bench = run(
        sys.executable,
        "-m",
        "harness.cli",
        "bench",
        "--only",
        "store_scaling",
        "--n",
        str(N),
        "--keep",
        str(keep),
    )
    figures = bench["store_scaling"]
    assert isinstance(figures, dict)
    for target in ("local", "s3"):
        f = figures[target]
        assert f["target"] == target and f["n"] == N and f["model"] == "short"
        for name in (
            "encounters_per_s",
            "driver_cpu_ms_per_encounter",
            "worker_cpu_s_per_encounter",
            "driver_peak_rss_mb",
            "worker_peak_rss_mb",
            "store_bytes_per_encounter",
            "report_s",
            "report_peak_rss_mb",
        ):
            assert f[name] > 0, (target, name)
        assert json.loads((keep / f"{target}.json").read_text()) == f
        # The kept run holds every encounter of both equipages, in the parts it counted.
        parts = sorted((keep / target / "parts").glob("*.parquet"))
        assert len(parts) == f["parts"]
        rows = pq.read_table(parts).to_pandas()
        runs = sorted(zip(rows["batch_index"], rows["equipage"], strict=True))
        assert runs == sorted((i, e) for i in range(N) for e in ("none", "local-level"))
        kept = sum(
            p.stat().st_size
            for d in ("parts", "tracks", "commits")
            if (keep / target / d).is_dir()
            for p in (keep / target / d).iterdir()
        )
        assert kept == pytest.approx(f["store_bytes_per_encounter"] * N)
    assert (keep / "s3" / "commits").is_dir() and (keep / "s3" / "report.html").is_file()
    # The server's log counted the requests: each part is three PUTs (tracks, rows, commit
    # record), and the report reads what the batch wrote.
    s3 = figures["s3"]
    assert s3["s3_requests_batch"]["PUT"] >= 3 * s3["parts"]
    assert s3["s3_requests_report"]["GET"] >= s3["parts"]
    assert "s3_requests_batch" not in figures["local"]

    (keep / "local" / "report.html").unlink()
    again = run(
        sys.executable, str(benchmarks_dir() / "store_scaling.py"), "--report-only", str(keep)
    )
    measured = again[str(keep)]
    assert isinstance(measured, dict)
    assert set(measured) == {"local", "s3"}
    for target in ("local", "s3"):
        assert measured[target]["n"] == N
        assert measured[target]["report_s"] > 0 and measured[target]["report_peak_rss_mb"] > 0
    assert measured["s3"]["s3_requests_report"]["GET"] >= figures["s3"]["parts"]
    assert (keep / "local" / "report.html").is_file()  # the report ran on the kept folder


def test_report_only_refuses_a_folder_without_a_kept_run(tmp_path: Path) -> None:
    proc = subprocess.run(
        [
            sys.executable,
            str(benchmarks_dir() / "store_scaling.py"),
            "--report-only",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode != 0
    assert "no kept run" in proc.stderr
