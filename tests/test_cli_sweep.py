"""`wellclear sweep` flown for real (JSBSim, a process pool, short encounters): a point's rows
are a plain batch's with the point's config file (common random numbers, the shared unequipped
runs included); a sweep SIGKILLed mid-point and resumed gives the rows of one never stopped;
another grid or spec is refused naming the field; the other commands keep off a sweep's
directory; sweep.csv holds each point's summary.json figures with the Pareto front."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from harness.cli.main import main
from reports.rundir.manifest import read_manifest
from reports.rundir.parts import read_parts, read_tracks
from reports.sweep import pareto_front
from tests.harness.gate import Gate
from tests.short_model import VOLATILE, write_short_model

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)

N = 6
VALUES = "equipage.local-level.c_z=2,200"
POINTS = ("p000", "p001")


def sweep_argv(model: Path, out: Path, *extra: str) -> list[str]:
    return [
        "sweep",
        "--model",
        str(model),
        "--n",
        str(N),
        "--seed",
        "3",
        "--out",
        str(out),
        "--set",
        VALUES,
        "--workers",
        "2",
        "--chunk",
        "1",
        "--no-progress",
        *extra,
    ]


def stable(rows: pd.DataFrame) -> pd.DataFrame:
    return rows[[c for c in rows.columns if not c.startswith(VOLATILE)]].reset_index(drop=True)


@pytest.fixture(scope="module")
def flown(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """An uninterrupted sweep, and a plain batch of its point p001's config file."""
    root = tmp_path_factory.mktemp("sweep")
    model = write_short_model(root)
    out = root / "whole"
    assert main(sweep_argv(model, out)) == 0
    plain = root / "plain"
    assert (
        main(
            [
                "batch",
                "--model",
                str(model),
                "--n",
                str(N),
                "--seed",
                "3",
                "--out",
                str(plain),
                "--config",
                str(out / "configs" / "p001.toml"),
                "--workers",
                "2",
                "--no-progress",
            ]
        )
        == 0
    )
    return {"root": root, "model": model, "whole": out, "plain": plain}


def test_the_layout_and_a_point_is_a_plain_batch(flown: dict[str, Path]) -> None:
    out = flown["whole"]
    sweep = json.loads((out / "sweep.json").read_text())
    assert sweep["grid"] == {"equipage.local-level.c_z": [2, 200]}
    assert sweep["shared_baseline"] is True
    assert [p["name"] for p in sweep["points"]] == list(POINTS)
    assert read_manifest(out).kind == "sweep"
    assert sorted(read_parts(out / "baseline")["equipage"].unique()) == ["none"]
    # The point's rows and tracks are those of `wellclear batch` with its config file: the same
    # encounter ids, seeds and outcomes, the unequipped rows coming from the shared baseline.
    point, plain = out / "p001", flown["plain"]
    assert len(read_parts(point)) == 2 * N
    pd.testing.assert_frame_equal(stable(read_parts(point)), stable(read_parts(plain)))
    pd.testing.assert_frame_equal(read_tracks(point), read_tracks(plain))
    assert read_spec(point) == read_spec(plain)
    # The points differ only in their settings: another c_z flies other equipped paths.
    paths = {
        p: read_parts(out / p).query("equipage == 'local-level'")["path_length_m"] for p in POINTS
    }
    assert not np.allclose(paths["p000"].to_numpy(float), paths["p001"].to_numpy(float))
    # Each point is a batch run directory `wellclear report` rebuilds.
    before = (point / "summary.json").read_bytes()
    assert main(["report", str(point)]) == 0
    assert (point / "summary.json").read_bytes() == before


def read_spec(run_dir: Path) -> dict[str, object]:
    return read_manifest(run_dir).spec.to_dict()


def test_the_table_is_each_points_summary(flown: dict[str, Path]) -> None:
    out = flown["whole"]
    table = pd.read_csv(out / "sweep.csv")
    assert list(table["point"]) == list(POINTS)
    assert list(table["equipage.local-level.c_z"]) == [2, 200]
    for _, row in table.iterrows():
        summary = json.loads((out / str(row["run_dir"]) / "summary.json").read_text())
        c = summary["comparison"]["against_none"]["local-level"]
        for metric in ("nmac", "lowc"):
            lo, hi = c[f"{metric}_ratio_ci95"]
            assert row[f"{metric}_ratio"] == pytest.approx(c[f"{metric}_ratio"], rel=1e-12)
            assert (row[f"{metric}_ratio_lo95"], row[f"{metric}_ratio_hi95"]) == pytest.approx(
                (lo, hi), rel=1e-12
            )
        assert row["extra_path_m_p50"] == pytest.approx(c["paired_extra_path_m"]["p50"])
        assert row["extra_path_pct_p50"] == pytest.approx(c["paired_extra_path_pct"]["p50"])
        assert row["extra_path_m_p50_lo95"] <= row["extra_path_m_p50"]
        assert row["extra_path_m_p50"] <= row["extra_path_m_p50_hi95"]
    assert table["pareto"].any()
    assert not [c for c in table.columns if "weighted" in c]  # equal weights: none
    page = (out / "sweep.html").read_text()
    assert page.count('<tr class="front">') == int(table["pareto"].sum())
    assert "http://" not in page and "https://" not in page
    assert 'src="data:image/png;base64,' in page
    assert "Aerosonde (Beard &amp; McLain (2012)" in page  # the aircraft flown
    for name in POINTS:
        assert f'href="{name}/report.html"' in page


def test_a_weighted_sweep_ranks_its_points_by_the_weighted_ratios(
    tmp_path: Path,
) -> None:
    """Importance-sampled encounters (half the intruders from the NMAC core): sweep.csv adds
    each point's weighted ratios, its summary.json's, and the Pareto front is theirs."""
    from tests.short_model import SHORT_MODEL

    model = tmp_path / "core.toml"
    model.write_text(
        SHORT_MODEL.replace('name = "short"', 'name = "short-core"')
        + "importance_core_fraction = 0.5\n"
    )
    out = tmp_path / "weighted"
    assert main(sweep_argv(model, out)) == 0
    table = pd.read_csv(out / "sweep.csv")
    for _, row in table.iterrows():
        summary = json.loads((out / str(row["run_dir"]) / "summary.json").read_text())
        assert summary["weighted"], "equal weights: the test proves nothing"
        c = summary["comparison"]["against_none"]["local-level"]
        assert row["lowc_ratio_weighted"] == pytest.approx(c["lowc_ratio_weighted"], rel=1e-12)
        want = tuple(np.inf if v is None else v for v in c["lowc_ratio_weighted_ci95"])
        assert (row["lowc_ratio_weighted_lo95"], row["lowc_ratio_weighted_hi95"]) == (
            pytest.approx(want, rel=1e-12)
        )  # summary.json writes an unbounded end as null
        assert row["lowc_ratio_weighted"] == pytest.approx(summary["lowc_ratio_weighted"])
    weighted = table[["lowc_ratio_weighted", "nmac_ratio_weighted", "extra_path_pct_p50"]]
    assert list(table["pareto"]) == list(pareto_front(weighted.to_numpy(dtype=float)))
    page = (out / "sweep.html").read_text()
    assert "LoWC ratio, importance-weighted [95 %]" in page
    assert "weighted ratios, which estimate the model's airspace" in page


def _parts(run_dir: Path) -> int:
    return len(list((run_dir / "parts").glob("part-*.parquet")))


def test_killed_mid_point_and_resumed_gives_the_same_rows(flown: dict[str, Path]) -> None:
    out = flown["root"] / "killed"
    argv = [sys.executable, "-m", "harness.cli", *sweep_argv(flown["model"], out)]
    proc = subprocess.Popen(
        argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True
    )
    deadline = time.monotonic() + 300
    try:
        while not 0 < _parts(out / "p001") < N:
            assert proc.poll() is None, "the sweep ended before p001 was half flown"
            assert time.monotonic() < deadline
            time.sleep(0.01)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the driver and its workers, no cleanup
        proc.communicate()
    assert _parts(out / "baseline") == N and _parts(out / "p000") == N  # flown before the kill
    assert 0 < _parts(out / "p001") < N
    finished = {
        p: p.stat().st_mtime_ns
        for p in (out / "p000").rglob("*")
        if p.is_file() and p.name != ".lock"
    }

    done = subprocess.run([*argv, "--resume"], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert "took over the run directory's lock" in done.stderr
    # The flown point is left as it was (its report added); the half one continued (its
    # resume recorded).
    assert {p: p.stat().st_mtime_ns for p in finished} == finished
    assert read_manifest(out / "p000").resumes == ()
    assert len(read_manifest(out / "p001").resumes) == 1
    assert len(read_manifest(out).resumes) == 1
    for name in ("baseline", *POINTS):
        pd.testing.assert_frame_equal(
            stable(read_parts(out / name)), stable(read_parts(flown["whole"] / name))
        )
    whole = pd.read_csv(flown["whole"] / "sweep.csv")
    again = pd.read_csv(out / "sweep.csv")
    pd.testing.assert_frame_equal(stable(again), stable(whole))


def test_sigterm_mid_point_stops_cleanly_and_the_resume_gives_the_same_rows(
    flown: dict[str, Path],
) -> None:
    """SIGTERM to the driver alone (what `kill` and a container's stop send) as it is about
    to store p001's third part, held there by the gate: it stores that part whole, then stops
    as Ctrl-C stops it, with exactly 3 of p001's parts stored; the resume gives the
    uninterrupted sweep's rows."""
    out = flown["root"] / "terminated"
    argv = [sys.executable, "-m", "harness.cli", *sweep_argv(flown["model"], out)]
    gate = Gate(flown["root"] / "gate-sigterm", 3, run="p001", before=True)
    proc = subprocess.Popen(
        argv,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        env=gate.env(),
    )
    try:
        pid, _ = gate.reached(proc)
        assert pid == proc.pid  # the driver stores a point's parts
        os.kill(proc.pid, signal.SIGTERM)
    finally:
        gate.go()
        _, err = proc.communicate(timeout=120)
        gate.close()
    assert proc.returncode == 143, err
    assert err.strip().splitlines() == [
        f"wellclear sweep: terminated (SIGTERM): 1 of 2 points flown in {out}; the same "
        "command with --resume continues"
    ]
    assert _parts(out / "baseline") == N and _parts(out / "p000") == N and _parts(out / "p001") == 3
    assert not list(out.rglob(".tmp-*"))
    assert all(lock.read_text() == "" for lock in out.rglob(".lock"))  # every lock released
    done = subprocess.run([*argv, "--resume"], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert "took over" not in done.stderr
    for name in ("baseline", *POINTS):
        pd.testing.assert_frame_equal(
            stable(read_parts(out / name)), stable(read_parts(flown["whole"] / name))
        )
    pd.testing.assert_frame_equal(
        stable(pd.read_csv(out / "sweep.csv")), stable(pd.read_csv(flown["whole"] / "sweep.csv"))
    )


def _snapshot(out: Path) -> dict[Path, bytes]:
    return {p: p.read_bytes() for p in out.rglob("*") if p.is_file() and p.name != ".lock"}


@pytest.mark.parametrize(
    ("change", "field"),
    [
        (["--set", "equipage.local-level.c_z=2,300"], "grid.equipage.local-level.c_z"),
        (
            ["--set", "equipage.local-level.c_z=2,200", "--set", "equipage.local-level.d_s=300"],
            "grid.equipage.local-level.d_s",
        ),
        (["--seed", "4"], "spec.seed"),
        (["--config", "noisy-adsb"], "spec.loop.surveillance"),
    ],
)
def test_a_resume_asking_for_another_sweep_is_refused(
    flown: dict[str, Path], capsys: pytest.CaptureFixture[str], change: list[str], field: str
) -> None:
    out = flown["whole"]
    before = _snapshot(out)
    argv = sweep_argv(flown["model"], out, "--resume")
    i = argv.index("--set")
    del argv[i : i + 2]
    if "--seed" in change:
        j = argv.index("--seed")
        del argv[j : j + 2]
    if "--set" not in change:
        argv += ["--set", VALUES]
    assert main([*argv, *change]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "resume needs the same spec" in err, err
    assert f": {field}" in err, err
    assert _snapshot(out) == before


def test_no_other_command_writes_into_a_sweep(
    flown: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    out, model = flown["whole"], flown["model"]
    before = _snapshot(out)
    assert main(sweep_argv(model, out)) == 2  # again, without --resume
    assert "already holds a sweep; pass --resume" in capsys.readouterr().err
    assert (
        main(["batch", "--model", str(model), "--n", "1", "--out", str(out), "--no-progress"]) == 2
    )
    assert "holds the output of `wellclear sweep`" in capsys.readouterr().err
    assert main(["report", str(out)]) == 2
    assert "written by `wellclear sweep`" in capsys.readouterr().err
    assert _snapshot(out) == before
    plain = flown["plain"]
    kept = _snapshot(plain)
    assert main(sweep_argv(model, plain, "--resume")) == 2
    assert "holds the output of `wellclear batch`" in capsys.readouterr().err
    assert _snapshot(plain) == kept
