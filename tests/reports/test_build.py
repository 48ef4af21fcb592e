"""reports.build_report on a real batch: the files it writes, and that its tables and figures show
the numbers of summary.json; `wellclear report`."""

from __future__ import annotations

import json
import math
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from reports import build_report, figures, tables
from reports.build import load_run, planning_budget_ms
from reports.stats import json_safe, summarize

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)

BATCH_N, BATCH_SEED = 4, 1  # the conftest's batch: --model default --n 4 --seed 1
OUTPUTS = ("encounters.csv", "summary.json", "summary.csv", "report.html")
GEOMETRY = (
    "geom_t_cpa_s",
    "geom_hmd_m",
    "geom_vmd_m",
    "geom_approach_deg",
    "intruder_class",
    "geom_vertical",
    "n_intruders",
    "weight",
)


def parts(run_dir: Path) -> pd.DataFrame:
    files = sorted((run_dir / "parts").glob("*.parquet"))
    frame = pd.concat([pd.read_parquet(f) for f in files], ignore_index=True)
    return frame.sort_values(["batch_index", "equipage"]).reset_index(drop=True)


def test_build_report_writes_every_output(run_copy: Path) -> None:
    for name in OUTPUTS:
        (run_copy / name).unlink(missing_ok=True)
    out = build_report(run_copy)
    assert out == run_copy / "report.html"
    for name in OUTPUTS:
        assert (run_copy / name).stat().st_size > 0, name
    assert not list(run_copy.rglob(".tmp-*")), "temporary files left behind"


def test_encounters_csv_is_the_parts_keyed_with_geometry(built_report: Path) -> None:
    run_dir = built_report.parent
    csv = pd.read_csv(run_dir / "encounters.csv")
    rows = parts(run_dir)
    assert len(csv) == len(rows) == 2 * BATCH_N
    assert list(csv.columns[:3]) == ["encounter_id", "equipage", "batch_index"]
    assert not csv.duplicated(["encounter_id", "equipage"]).any()
    assert set(GEOMETRY) <= set(csv.columns)
    assert set(rows.columns) == set(csv.columns)
    assert list(zip(csv["batch_index"], csv["equipage"], strict=True)) == sorted(
        zip(rows["batch_index"], rows["equipage"], strict=True)
    )
    for col in ("min_horizontal_m", "vertical_at_min_m", "path_ratio", "geom_hmd_m"):
        np.testing.assert_allclose(
            csv[col].to_numpy(float),
            rows[col].to_numpy(float),
            rtol=1e-12,
            equal_nan=True,
            err_msg=col,
        )
    assert csv["nmac"].astype(bool).tolist() == rows["nmac"].astype(bool).tolist()


def test_summary_json_is_summarize_of_the_parts(built_report: Path) -> None:
    run_dir = built_report.parent
    stored = json.loads((run_dir / "summary.json").read_text())
    assert stored == json.loads(json.dumps(json_safe(summarize(parts(run_dir)))))
    assert stored["n_encounters"] == BATCH_N


def test_summary_csv_holds_the_headline_figures(built_report: Path) -> None:
    run_dir = built_report.parent
    summary = json.loads((run_dir / "summary.json").read_text())
    csv = pd.read_csv(run_dir / "summary.csv").set_index("equipage")
    assert set(csv.index) == set(summary["equipages"])
    for eq, s in summary["equipages"].items():
        assert csv.loc[eq, "n_nmac"] == s["n_nmac"]
        assert csv.loc[eq, "p_nmac"] == pytest.approx(s["p_nmac"])
        assert csv.loc[eq, "p_nmac_lo95"] == pytest.approx(s["p_nmac_ci95"][0])
        assert csv.loc[eq, "n_encounters"] == BATCH_N
    eq = summary["equipped"]
    for col in ("risk_ratio", "lowc_ratio"):
        if summary[col] is None:
            assert math.isnan(csv.loc[eq, col])
        else:
            assert csv.loc[eq, col] == pytest.approx(summary[col])
    assert math.isnan(csv.loc["none", "risk_ratio"])


def test_tables_show_the_summary_numbers(built_report: Path) -> None:
    run = load_run(built_report.parent)
    summary = json.loads((run.run_dir / "summary.json").read_text())
    head = tables.headline_table(summary)
    s_eq = summary["equipages"][summary["equipped"]]
    assert head.loc["n_nmac_equipped", "value"] == s_eq["n_nmac"]
    assert head.loc["p_nmac_unequipped", "value"] == pytest.approx(
        summary["equipages"]["none"]["p_nmac"]
    )
    assert head.loc["induced_nmac", "value"] == summary["induced_nmac"]
    assert head.loc["failed", "value"] == summary["failed"]
    for label, eq in (("unequipped", "none"), ("equipped", summary["equipped"])):
        s = summary["equipages"][eq]
        assert head.loc[f"p_lowc_{label}", "value"] == pytest.approx(s["p_lowc"])
        assert [head.loc[f"p_lowc_{label}", c] for c in ("ci95_low", "ci95_high")] == (
            pytest.approx(s["p_lowc_ci95"])
        )
        assert head.loc[f"n_lowc_{label}", "value"] == s["n_lowc"]
    assert head.loc["resolved_lowc", "value"] == summary["resolved_lowc"]
    paths = tables.path_length_percentiles(run.rows).set_index(["equipage", "quantity"])
    for eq, s in summary["equipages"].items():
        for quantity in ("path_ratio", "extra_path_m"):
            for stat in ("p5", "p50", "p95", "mean", "max"):
                assert paths.loc[(eq, quantity), stat] == pytest.approx(s[quantity][stat]), (
                    eq,
                    quantity,
                    stat,
                )
    latency = tables.latency_summary(summary).set_index("equipage")
    assert list(latency.index) == [summary["equipped"]]  # the unequipped runs never plan
    for stat in ("p50", "p99", "max"):
        assert latency.loc[summary["equipped"], f"{stat}_ms"] == pytest.approx(
            s_eq["latency_ms"][stat]
        )
    geometry = tables.risk_by_geometry(run.rows)
    for factor, group in geometry.groupby("factor"):
        per_eq = group.groupby("equipage")[["n", "n_nmac"]].sum()
        for eq, s in summary["equipages"].items():
            assert per_eq.loc[eq, "n"] == s["n_analysed"], factor
            assert per_eq.loc[eq, "n_nmac"] == s["n_nmac"], factor
    assert (
        (geometry["ci95_low"] <= geometry["p_nmac"]) & (geometry["p_nmac"] <= geometry["ci95_high"])
    ).all()


def test_figures_show_the_numbers(built_report: Path) -> None:
    run = load_run(built_report.parent)
    summary = json.loads((run.run_dir / "summary.json").read_text())
    rows = tables.analysed_rows(run.rows)
    equipped = rows[rows["equipage"] == summary["equipped"]]

    hist = figures.path_length_histogram(run.rows)
    ax = hist.axes[0]
    assert sum(p.get_height() for p in ax.patches) == len(equipped)  # one pair an encounter
    marks = [line.get_xdata()[0] for line in ax.get_lines()]
    assert marks == [pytest.approx(1955 / 1500)]
    paired = tables.paired_paths(run.rows).set_index("encounter_id")
    for _, eq_row in equipped.iterrows():
        base = rows[(rows["encounter_id"] == eq_row["encounter_id"]) & (rows["equipage"] == "none")]
        ratio = eq_row["path_length_m"] / base["path_length_m"].iloc[0]
        assert paired.loc[eq_row["encounter_id"], "path_ratio"] == pytest.approx(ratio)
        assert paired.loc[eq_row["encounter_id"], "extra_path_m"] == pytest.approx(
            eq_row["path_length_m"] - base["path_length_m"].iloc[0]
        )
    heights = np.concatenate([[p.get_height()] * 1 for p in ax.patches])
    edges = [(p.get_x(), p.get_x() + p.get_width()) for p in ax.patches]
    for value in paired["path_ratio"]:  # each ratio counted in its bin
        assert any(lo <= value <= hi and h > 0 for (lo, hi), h in zip(edges, heights, strict=True))
    cost = tables.paired_path_percentiles(run.rows).set_index("quantity")
    assert cost.iloc[0]["p50"] == pytest.approx(float(np.percentile(paired["path_ratio"], 50)))
    assert cost.iloc[1]["max"] == pytest.approx(float(paired["extra_path_m"].max()))

    budget_ms, source = planning_budget_ms(run.manifest)
    rate_hz = run.manifest.spec.loop["surveillance"]["rate_hz"]
    assert budget_ms == pytest.approx(1000.0 / rate_hz) and "manifest" in source
    lat = figures.latency_histogram(run.rows, budget_ms).axes[0]
    assert [line.get_xdata()[0] for line in lat.get_lines()] == [pytest.approx(budget_ms)]
    assert sum(p.get_height() for p in lat.patches) == 2 * equipped["latency_max_ms"].notna().sum()

    scatter = figures.miss_scatter(run.rows)
    for ax, eq in zip(scatter.axes, ("none", summary["equipped"]), strict=True):
        sub = rows[rows["equipage"] == eq]
        points = np.concatenate([c.get_offsets() for c in ax.collections])
        assert len(points) == len(sub)
        np.testing.assert_allclose(np.sort(points[:, 0]), np.sort(sub["min_horizontal_m"]))
        clear, lowc, nmac = (c.get_offsets() for c in ax.collections)
        assert len(nmac) == summary["equipages"][eq]["n_nmac"]
        assert len(lowc) + len(nmac) == summary["equipages"][eq]["n_lowc"]  # NMAC is LoWC too
        well_clear, nmac_box = ax.patches
        assert (nmac_box.get_width(), nmac_box.get_height()) == (152.4, 30.48)
        assert (well_clear.get_width(), well_clear.get_height()) == (609.6, 76.2)
        labels = [t.get_text() for t in ax.get_legend().get_texts()]
        assert (
            labels[:2] == ["well-clear volume (609.6 m, 76.2 m)", "NMAC volume (152.4 m, 30.48 m)"]
            and len(labels) == 5
        )

    cdf = figures.separation_cdf(run.rows)
    for line in cdf.axes[0].get_lines()[:-2]:
        y = line.get_ydata()
        assert y[-1] == 1.0 and len(y) == summary["n_analysed"]
    limits = [line.get_xdata()[0] for line in cdf.axes[1].get_lines()[-2:]]
    assert limits == [30.48, 76.2]


def test_worst_encounter_command_reruns_it_alone(built_report: Path, tmp_path: Path) -> None:
    run = load_run(built_report.parent)
    worst = tables.worst_encounters(run.rows, run.manifest)
    equipped = run.rows[(run.rows["equipage"] == "local-level") & (run.rows["status"] == "ok")]
    assert len(worst) == len(equipped)
    nmac_first = worst["nmac"].tolist()
    assert nmac_first == sorted(nmac_first, reverse=True)
    top = worst.iloc[0]
    argv = shlex.split(top["command"])
    index = int(top["batch_index"])
    assert argv[:2] == ["wellclear", "batch"]
    for flag, value in (("--seed", BATCH_SEED), ("--first", index), ("--n", 1)):
        assert argv[argv.index(flag) + 1] == str(value)
    assert argv.count("--out") == 1 and "--resume" not in argv
    argv[argv.index("--out") + 1] = str(tmp_path / "again")
    proc = subprocess.run(
        [sys.executable, "-m", "harness.cli", *argv[1:], "--no-progress"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    again = parts(tmp_path / "again")
    before = run.rows[run.rows["batch_index"] == index].sort_values("equipage")
    again = again.sort_values("equipage")
    stable = [c for c in before.columns if not c.startswith(("wall_", "latency_"))]
    pd.testing.assert_frame_equal(
        again[stable].reset_index(drop=True).astype(str),
        before[stable].reset_index(drop=True).astype(str),
    )


def test_cli_report_rebuilds(run_copy: Path) -> None:
    for name in OUTPUTS:
        (run_copy / name).unlink()
    proc = subprocess.run(
        [sys.executable, "-m", "harness.cli", "report", str(run_copy)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == str(run_copy / "report.html")
    for name in OUTPUTS:
        assert (run_copy / name).is_file(), name


@pytest.mark.parametrize("kind", ["missing", "not-a-run"])
def test_cli_report_refuses_a_non_run_dir(tmp_path: Path, kind: str) -> None:
    target = tmp_path / "nothing-here"
    if kind == "not-a-run":
        target.mkdir()
        (target / "notes.txt").write_text("not a batch")
    proc = subprocess.run(
        [sys.executable, "-m", "harness.cli", "report", str(target)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and str(target) in lines[0] and "Traceback" not in proc.stderr


def test_damaged_run_dir_is_bad_input(run_copy: Path) -> None:
    from reports.rundir.errors import ManifestError, PartError

    part = sorted((run_copy / "parts").glob("*.parquet"))[0]
    part.write_bytes(b"not parquet")
    with pytest.raises(PartError, match="parquet"):
        build_report(run_copy)
    (run_copy / "manifest.json").write_text("{not json")
    with pytest.raises(ManifestError, match="manifest.json"):
        build_report(run_copy)


def test_a_files_batch_names_the_run_command_of_each_file(
    hostile_batch: Path, tmp_path: Path
) -> None:
    run = load_run(hostile_batch)
    (path,) = run.manifest.spec.source.files
    worst = tables.worst_encounters(run.rows, run.manifest)
    row = run.rows[(run.rows["equipage"] == "local-level")].iloc[0]
    argv = shlex.split(worst.iloc[0]["run_command"])
    assert argv[:3] == ["wellclear", "run", path]  # the file, quoted as the shell needs
    assert argv[argv.index("--seed") + 1] == str(int(row["seed"]))  # the run seed of the row
    argv[argv.index("--out") + 1] = str(tmp_path / "flown")
    proc = subprocess.run(
        [sys.executable, "-m", "harness.cli", *argv[1:]],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    flown = json.loads((tmp_path / "flown" / "summary.json").read_text())
    assert flown["local-level"]["nmac"] == bool(row["nmac"])
    # the same flight: the separation as summary.json rounds it (micrometres)
    assert flown["local-level"]["intruders"][0]["min_horizontal_m"] == pytest.approx(
        row["min_horizontal_m"], abs=1e-6
    )


def test_build_report_refuses_what_a_batch_did_not_write(run_copy: Path) -> None:
    from reports.rundir.errors import ForeignRunDir

    manifest = json.loads((run_copy / "manifest.json").read_text())
    manifest["kind"] = "run"  # as `wellclear run` marks its directory
    (run_copy / "manifest.json").write_text(json.dumps(manifest))
    before = {p: p.read_bytes() for p in run_copy.rglob("*") if p.is_file()}
    with pytest.raises(ForeignRunDir) as err:
        build_report(run_copy)
    assert (err.value.written_by, err.value.field) == ("run", "kind")
    assert {p: p.read_bytes() for p in run_copy.rglob("*") if p.is_file()} == before


def test_a_batch_stores_the_avoidance_waypoints_its_figures_draw(built_report: Path) -> None:
    from reports.rundir.schema import WAYPOINT_OBJECT
    from reports.trajectory_plots import stored_waypoints

    run = load_run(built_report.parent)
    waypoints = run.tracks[run.tracks["object"] == WAYPOINT_OBJECT]
    assert set(waypoints["equipage"]) == {"local-level"}  # the unequipped runs never plan
    planned = run.rows[(run.rows["equipage"] == "local-level") & (run.rows["planner_cycles"] > 0)]
    assert len(planned) > 0
    assert set(waypoints["encounter_id"]) == set(planned["encounter_id"])
    for eid, group in waypoints.groupby("encounter_id"):
        cycles = int(planned.loc[planned["encounter_id"] == eid, "planner_cycles"].iloc[0])
        assert group["t_s"].nunique() == cycles  # each planning cycle's waypoints, at its time
    one = run.tracks[run.tracks["encounter_id"] == planned["encounter_id"].iloc[0]]
    assert list(stored_waypoints(one)) == ["local-level"]


def test_the_batch_command_is_handed_the_summary_it_wrote(run_copy: Path) -> None:
    # `wellclear batch` prints its line from the summary build_report wrote, not a re-read.
    from harness.cli.batch import finish

    summary = finish(run_copy)
    assert summary == json.loads((run_copy / "summary.json").read_text())
    assert summary["n_encounters"] == BATCH_N
