"""Monte Carlo batches, flown for real (JSBSim): seeds, executors, resume after SIGKILL,
failure rows, bad input. Short encounters (~25 s of flight) keep the batches small."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import psutil
import pytest

import encounters
from encounters.random_model import sample
from harness.batch.executors import DaskExecutor, LocalPool
from harness.batch.runner import (
    BatchSpec,
    encounter_seeds,
    fly_chunk,
    lost_chunk,
    sample_encounter,
)
from harness.cli.main import main as cli_main
from harness.flight.config import LoopConfig
from reports.rundir.store import RunStore
from tests.harness.gate import Gate
from tests.short_model import comparable

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)

N = 6
SEED = 11


def wellclear(*args: str, **kw: object) -> subprocess.CompletedProcess[str]:
    cmd = [sys.executable, "-m", "harness.cli", "batch", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300, **kw)  # type: ignore[call-overload]


@pytest.fixture(scope="module")
def reference(model_file: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An uninterrupted batch through the CLI on a 2-process local pool."""
    out = tmp_path_factory.mktemp("ref") / "run"
    args = ["--model", str(model_file), "--n", str(N), "--seed", str(SEED), "--out", str(out)]
    done = wellclear(*args, "--workers", "2", "--chunk", "2", "--no-progress")
    assert done.returncode == 0, done.stderr
    return out


def test_seeds_are_the_children_of_the_batch_seed(model_file: Path) -> None:
    children = np.random.SeedSequence(SEED).spawn(4)
    for i, child in enumerate(children):
        rng, run_seed = encounter_seeds(SEED, i)
        assert rng.random() == np.random.default_rng(child).random()
        (run,) = child.spawn(1)
        assert run_seed == int(run.generate_state(1, dtype=np.uint32)[0]) & 0x7FFFFFFF
    assert len({encounter_seeds(SEED, i)[1] for i in range(50)}) == 50
    # The same encounter as the encounters package's own "encounter i of seed S".
    model = encounters.model_from_name(str(model_file))
    planned, _ = sample_encounter(BatchSpec(seed=SEED, n=4, model=model), 2)
    assert planned == sample(SEED, 2, model)
    assert planned.id == f"rnd-{SEED}-2"


def test_batch_outputs_and_manifest(reference: Path, model_file: Path) -> None:
    rows = pd.read_csv(reference / "encounters.csv")
    assert len(rows) == 2 * N
    assert list(rows["batch_index"]) == [i for i in range(N) for _ in (0, 1)]
    assert set(rows["equipage"]) == {"none", "local-level"}
    assert rows["encounter_id"].nunique() == N
    # Common random numbers: both equipages of an encounter fly with one seed.
    assert (rows.groupby("batch_index")["seed"].nunique() == 1).all()
    for col in ("geom_hmd_m", "geom_t_cpa_s", "intruder_class", "n_intruders", "weight"):
        assert col in rows
    manifest = json.loads((reference / "manifest.json").read_text())
    assert manifest["spec"]["seed"] == SEED and manifest["spec"]["n"] == N
    assert manifest["spec"]["source"]["model"]["config"]["t_cpa_s"] == [14.0, 18.0]
    # Flown with the loop's defaults, every value of them (JSON turns tuples into lists).
    loop = manifest["spec"]["loop"]
    flown = loop.pop("equipages")  # each flown equipage's label and source (the registry's)
    assert loop == json.loads(json.dumps(LoopConfig().to_dict()))
    assert flown == {
        "none": {"label": "unequipped", "source": "built-in"},
        "local-level": {
            "label": "the local-level path planner of Sahawneh & Beard (2017)",
            "source": "built-in",
        },
    }
    assert set(manifest["versions"]) >= {"wellclear", "jsbsim", "numpy", "python"}
    summary = json.loads((reference / "summary.json").read_text())
    assert summary["n_encounters"] == N
    # The counts are the rows': failed runs, and NMACs over the encounters flown "ok" under
    # both equipages (the paired set the statistics use).
    assert summary["failed"] == int((rows["status"] != "ok").sum())
    paired = rows.groupby("batch_index")["status"].transform(lambda s: (s == "ok").all())
    assert summary["n_analysed"] == rows.loc[paired, "batch_index"].nunique()
    for equipage in ("none", "local-level"):
        flown = rows[paired & (rows["equipage"] == equipage)]
        assert summary["equipages"][equipage]["n_analysed"] == len(flown)
        assert summary["equipages"][equipage]["n_nmac"] == int(flown["nmac"].astype(bool).sum())
    assert (reference / "report.html").read_text().startswith("<!")
    assert (reference / "summary.csv").exists()
    tracks = RunStore(reference).read_tracks()
    assert set(tracks["equipage"]) == {"none", "local-level"}
    assert np.all(
        np.diff(
            tracks.query("batch_index == 0 and equipage == 'none' and object == 'ownship'")["t_s"]
        )
        >= 0.999
    )


def test_dask_scheduler_gives_the_local_pool_rows(
    reference: Path, model_file: Path, tmp_path: Path
) -> None:
    """A real scheduler and 2 worker processes on loopback, reached by its tcp:// address."""
    from distributed import Client, LocalCluster

    out = tmp_path / "dask"
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tcp://127.0.0.1:")
        code = cli_main(
            [
                "batch",
                "--model",
                str(model_file),
                "--n",
                str(N),
                "--seed",
                str(SEED),
                "--out",
                str(out),
                "--scheduler",
                address,
                "--chunk",
                "1",
                "--no-progress",
            ]
        )
        assert code == 0
        with Client(address) as client:
            pids = set(client.run(os.getpid).values())
        assert len(pids) == 2 and os.getpid() not in pids  # two worker processes
    pd.testing.assert_frame_equal(
        comparable(RunStore(out).read_rows()), comparable(RunStore(reference).read_rows())
    )


def test_dask_local_cluster_gives_the_same_rows(reference: Path, model_file: Path) -> None:
    spec = BatchSpec(seed=SEED, n=2, first=2, model=encounters.model_from_name(str(model_file)))
    with DaskExecutor(address=None, workers=2) as executor:
        assert "2 worker processes" in executor.description
        results = list(executor.map_chunks(fly_chunk, spec, [[2], [3]]))
    rows = pd.concat([r.rows for r in results], ignore_index=True)
    full = comparable(RunStore(reference).read_rows())
    pd.testing.assert_frame_equal(
        comparable(rows), full[full.batch_index.isin([2, 3])].reset_index(drop=True)
    )


def test_sigkill_then_resume_equals_uninterrupted(
    reference: Path, model_file: Path, tmp_path: Path
) -> None:
    out = tmp_path / "killed"
    args = [
        "--model",
        str(model_file),
        "--n",
        str(N),
        "--seed",
        str(SEED),
        "--out",
        str(out),
        "--no-progress",
    ]
    cmd = [sys.executable, "-m", "harness.cli", "batch", *args, "--workers", "1", "--chunk", "1"]
    # Killed while its one worker waits at the gate after the second part: exactly 2 stored,
    # whatever the load (the gate the lock tests ran 50 times in a row under two busy loops;
    # this test itself was run twice: docs/faults.md).
    gate = Gate(tmp_path / "gate", 2)
    proc = subprocess.Popen(cmd, start_new_session=True, stderr=subprocess.DEVNULL, env=gate.env())
    gate.reached(proc)
    workers = psutil.Process(proc.pid).children(recursive=True)
    os.kill(proc.pid, signal.SIGKILL)  # the driver, mid-batch
    proc.wait()
    _, alive = psutil.wait_procs(workers, timeout=15)
    gate.close()
    assert not alive, "the workers outlived their driver"
    assert RunStore(out).stored_indices() == {0, 1}
    assert not (out / "summary.json").exists()
    again = wellclear(*args, "--resume", "--workers", "2")
    assert again.returncode == 0, again.stderr
    resumed = RunStore(out).read_rows()
    assert not resumed.duplicated(["batch_index", "equipage"]).any()
    pd.testing.assert_frame_equal(comparable(resumed), comparable(RunStore(reference).read_rows()))
    assert len(RunStore(out).read_tracks()) == len(RunStore(reference).read_tracks())
    manifest = json.loads((out / "manifest.json").read_text())
    assert len(manifest["resumes"]) == 1


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_ctrl_c_or_sigterm_stops_cleanly_keeps_what_is_done_and_resumes(
    reference: Path, model_file: Path, tmp_path: Path, sig: signal.Signals
) -> None:
    """Ctrl-C, and SIGTERM (a cluster preempting the job: sent, as Slurm does, to the driver
    and its workers alike), while the one worker waits at the gate after its first part:
    exactly 1 stored, the same one line, nothing half-written, the lock released; the resume
    gives the uninterrupted batch's rows."""
    out = tmp_path / "interrupted"
    args = [
        "batch",
        "--model",
        str(model_file),
        "--n",
        str(N),
        "--seed",
        str(SEED),
        "--out",
        str(out),
        "--no-progress",
        "--workers",
        "1",
        "--chunk",
        "1",
    ]
    gate = Gate(tmp_path / "gate", 1)
    proc = subprocess.Popen(
        [sys.executable, "-m", "harness.cli", *args],
        env=gate.env(),
        start_new_session=True,
        stderr=subprocess.PIPE,
        text=True,
    )
    gate.reached(proc)
    os.killpg(proc.pid, sig)  # what Ctrl-C in a terminal does: the whole group
    _, err = proc.communicate(timeout=60)
    gate.close()
    words, code = ("interrupted", 130) if sig == signal.SIGINT else ("terminated (SIGTERM)", 143)
    assert proc.returncode == code, err
    store = RunStore(out)
    assert store.stored_indices() == {0}
    assert err.strip().splitlines() == [
        f"wellclear batch: {words}: 1 of {N} encounters stored in {out}; "
        "the same command with --resume continues"
    ]
    assert not list(out.rglob(".tmp-*"))
    assert (out / ".lock").read_text() == ""  # released
    assert store.read_rows()["status"].notna().all()
    again = wellclear(*args[1:], "--resume")
    assert again.returncode == 0, again.stderr
    pd.testing.assert_frame_equal(
        comparable(RunStore(out).read_rows()), comparable(RunStore(reference).read_rows())
    )
    assert len(RunStore(out).read_tracks()) == len(RunStore(reference).read_tracks())


def test_one_encounter_rerun_alone_matches_its_batch_row(
    reference: Path, model_file: Path, tmp_path: Path
) -> None:
    i = 3
    out = tmp_path / "one"
    code = cli_main(
        [
            "batch",
            "--model",
            str(model_file),
            "--seed",
            str(SEED),
            "--first",
            str(i),
            "--n",
            "1",
            "--out",
            str(out),
            "--workers",
            "1",
            "--no-progress",
        ]
    )
    assert code == 0
    alone = comparable(RunStore(out).read_rows())
    full = comparable(RunStore(reference).read_rows())
    pd.testing.assert_frame_equal(alone, full[full.batch_index == i].reset_index(drop=True))


def test_same_seed_same_batch_and_another_seed_differs(model_file: Path) -> None:
    model = encounters.model_from_name(str(model_file))
    a = fly_chunk(BatchSpec(seed=5, n=1, equipages=("none",), model=model), [0]).rows
    b = fly_chunk(BatchSpec(seed=5, n=1, equipages=("none",), model=model), [0]).rows
    pd.testing.assert_frame_equal(comparable(a), comparable(b))
    other, _ = sample_encounter(BatchSpec(seed=6, n=1, model=model), 0)
    same, _ = sample_encounter(BatchSpec(seed=5, n=1, model=model), 0)
    assert other != same


def test_failing_runs_become_failure_rows_and_the_batch_goes_on(model_file: Path) -> None:
    model = encounters.model_from_name(str(model_file))
    # An equipage the loop does not know raises inside run_encounter: an "error" row.
    spec = BatchSpec(seed=2, n=1, equipages=("bogus", "none"), model=model)
    rows = fly_chunk(spec, [0]).rows.set_index("equipage")
    assert rows.loc["bogus", "status"] == "error"
    assert rows.loc["bogus", "nmac"] is pd.NA and rows.loc["bogus", "lowc"] is pd.NA
    assert rows.loc["none", "nmac"] in (True, False)
    assert "bogus" in rows.loc["bogus", "error"]
    assert rows.loc["bogus", "geom_hmd_m"] == rows.loc["none", "geom_hmd_m"]
    assert rows.loc["none", "status"] == "ok"
    # A wall-time budget too small for any flight: "timeout".
    tight = BatchSpec(
        seed=2,
        n=1,
        equipages=("none",),
        model=model,
        loop_config=LoopConfig(wall_time_budget_s=1e-3),
    )
    timed_out = fly_chunk(tight, [0]).rows
    assert timed_out["status"].tolist() == ["timeout"]
    assert timed_out[["nmac", "lowc", "n_nmac_intruders"]].isna().all(axis=None)


def test_ownship_flown_into_the_ground_is_a_failure_row(tmp_path: Path) -> None:
    good = encounters.library_files()[0]
    enc = encounters.load(good)
    import dataclasses

    # 30 m up, its mission at the 5 m floor, in a 10 m/s downdraft: it meets the terrain
    # (a mission underground is refused as input now, so the air takes it there).
    low_start = (enc.ownship.position_ned[0], enc.ownship.position_ned[1], -30.0)
    low = dataclasses.replace(
        enc,
        id="into-the-ground",
        ownship=dataclasses.replace(
            enc.ownship,
            position_ned=low_start,
            waypoints_ned=tuple((n, e, -5.0) for n, e, _ in enc.ownship.waypoints_ned),
        ),
        environment=dataclasses.replace(enc.environment, wind_ned=(0.0, 0.0, 10.0)),
    )
    bad = tmp_path / "ground.toml"
    encounters.dump(low, bad)
    out = tmp_path / "run"
    code = cli_main(
        [
            "batch",
            "--encounters",
            str(bad),
            str(good),
            "--out",
            str(out),
            "--equipage",
            "none",
            "--workers",
            "1",
            "--no-progress",
        ]
    )
    assert code == 0
    rows = RunStore(out).read_rows().set_index("batch_index")
    assert rows.loc[0, "status"] == "diverged"
    assert "ground" in rows.loc[0, "error"]
    assert rows.loc[1, "status"] == "ok"
    # Not flown to its end: the outcome is missing, not "no NMAC"; the flown part is measured.
    for col in ("nmac", "lowc", "n_nmac_intruders"):
        assert rows.loc[0, col] is pd.NA, col
    assert np.isfinite(rows.loc[0, "min_horizontal_m"]) and rows.loc[0, "sim_time_s"] > 0
    assert rows.loc[1, "nmac"] in (True, False) and rows.loc[1, "lowc"] in (True, False)
    assert str(rows["nmac"].dtype) == "boolean" and str(rows["n_nmac_intruders"].dtype) == "Int64"
    # Each part alone has the one schema (a diverged row has every column, typed alike).
    schemas = {str(pd.read_parquet(p).dtypes.to_dict()) for p in RunStore(out).part_files()}
    assert len(schemas) == 1
    with (out / "encounters.csv").open(newline="") as fh:
        by_index = {r["batch_index"]: r for r in csv.DictReader(fh)}
    assert (by_index["0"]["nmac"], by_index["0"]["lowc"]) == ("", "")
    assert by_index["1"]["nmac"] in ("True", "False")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["failed"] == 1
    ok = rows[rows["status"] == "ok"]
    assert summary["equipages"]["none"]["n_nmac"] == int(ok["nmac"].sum())
    assert summary["equipages"]["none"]["n_lowc"] == int(ok["lowc"].sum())
    assert summary["equipages"]["none"]["n_analysed"] == 1


def die_on_3(spec: BatchSpec, indices: list[int]) -> object:
    """A workload whose process dies for real (SIGKILL) when it reaches encounter 3."""
    if 3 in indices:
        os.kill(os.getpid(), signal.SIGKILL)
    return fly_chunk(spec, indices)


def only_encounter_3_lost(results: list[Any], reference: Path) -> pd.DataFrame:
    """Every index came back; encounter 3 (its worker killed) is an error row per equipage;
    every other row equals the uninterrupted reference batch. Returns encounter 3's rows."""
    rows = comparable(pd.concat([r.rows for r in results], ignore_index=True))
    assert sorted(i for r in results for i in r.indices) == list(range(N))
    full = comparable(RunStore(reference).read_rows())
    dead = rows[rows.batch_index == 3]
    assert dead["status"].tolist() == ["error", "error"]
    pd.testing.assert_frame_equal(
        rows[rows.batch_index != 3].reset_index(drop=True),
        full[full.batch_index != 3].reset_index(drop=True),
    )
    return dead


def test_a_worker_that_dies_costs_only_its_encounter(reference: Path, model_file: Path) -> None:
    spec = BatchSpec(seed=SEED, n=N, model=encounters.model_from_name(str(model_file)))
    with LocalPool(2) as pool:
        results = list(
            pool.map_chunks(
                die_on_3, spec, [[0, 1], [2, 3], [4, 5]], lost=partial(lost_chunk, spec)
            )
        )
    dead = only_encounter_3_lost(results, reference)
    assert dead["error"].str.startswith("WorkerLost: the worker process died").all()
    assert (dead["encounter_id"] == f"rnd-{SEED}-3").all()


def test_dask_worker_deaths_cost_only_the_encounter(reference: Path, model_file: Path) -> None:
    import dask

    spec = BatchSpec(seed=SEED, n=N, model=encounters.model_from_name(str(model_file)))
    # No retries by Dask itself, so that the test is short: KilledWorker at the first death;
    # one task at a time on a worker, so that a death takes no innocent task with it.
    config = {
        "distributed.scheduler.allowed-failures": 0,
        "distributed.scheduler.worker-saturation": 1.0,
    }
    with dask.config.set(config):
        with DaskExecutor(address=None, workers=2) as executor:
            results = list(
                executor.map_chunks(
                    die_on_3, spec, [[0, 1], [2, 3], [4, 5]], lost=partial(lost_chunk, spec)
                )
            )
    only_encounter_3_lost(results, reference)


def test_encounter_files_are_flown_in_turn(tmp_path: Path) -> None:
    good = encounters.library_files()[0]
    out = tmp_path / "files"
    args = ["--encounters", str(good), "--n", "3", "--seed", "4", "--out", str(out)]
    code = cli_main(["batch", *args, "--equipage", "none", "--workers", "1", "--no-progress"])
    assert code == 0
    rows = RunStore(out).read_rows()
    base = encounters.load(good).id
    assert rows["encounter_id"].tolist() == [f"{base}-{i}" for i in range(3)]
    assert rows["seed"].nunique() == 3  # the same file, three run seeds
    assert (rows["status"] == "ok").all()
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["spec"]["source"]["files"] == [str(good.resolve())]


@pytest.mark.parametrize(
    ("extra", "field"),
    [
        (["--n", "0"], "--n"),
        (["--n", "-3"], "--n"),
        (["--n", "2", "--model", "no/such/model.toml"], "no/such/model.toml"),
        (["--n", "2", "--equipage", "none,warp-drive"], "--equipage"),
        (["--n", "2", "--chunk", "0"], "--chunk"),
        (["--n", "1", "--seed", "-5"], "--seed"),
        (["--n", str(10**10)], "--n"),
        (["--n", "10000001"], "--n"),
        (["--n", "1", "--first", str(10**20)], "--first"),
        (["--n", "1", "--first", "-1"], "--first"),
    ],
)
def test_bad_arguments_exit_2_with_one_line(
    extra: list[str], field: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    assert cli_main(["batch", "--out", str(out), "--no-progress", *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and field in err
    assert err.count(field) == 1, err  # named once: "arguments: --n: ...", not "--n: --n: ..."
    assert not out.exists()


def test_argument_error_line_reads_cleanly(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = str(tmp_path / "unused")
    assert cli_main(["batch", "--out", out, "--n", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "wellclear: error: arguments: --n: must be a positive integer, got 0"
    assert cli_main(["batch", "--out", out, "--n", "1", "--seed", "-5"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "wellclear: error: arguments: --seed: must be >= 0, got -5"
    assert not Path(out).exists()


@pytest.mark.parametrize("kind", ["file", "under-a-file", "proc"])
def test_out_that_cannot_be_created_exits_2(
    kind: str, model_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    taken = tmp_path / "taken"
    taken.write_text("keep me\n")
    out = {"file": taken, "under-a-file": taken / "run", "proc": Path("/proc/wellclear-x")}[kind]
    args = ["batch", "--model", str(model_file), "--n", "1", "--out", str(out), "--no-progress"]
    assert cli_main([*args, "--workers", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"{out}: --out: " in err, err
    assert taken.read_text() == "keep me\n"
    assert list(tmp_path.iterdir()) == [taken]


def test_bad_model_toml_exits_2_without_traceback(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\nt_cpa_s = [10.0, "soon"]\n')
    broken = tmp_path / "broken.toml"
    broken.write_text("name = [[[\n")
    for path in (bad, broken):
        done = wellclear("--model", str(path), "--n", "2", "--out", str(tmp_path / "run"))
        assert done.returncode == 2
        assert len(done.stderr.strip().splitlines()) == 1, done.stderr
        assert "Traceback" not in done.stderr and str(path) in done.stderr
    assert not (tmp_path / "run").exists()


def test_resume_into_a_different_spec_is_refused(
    reference: Path, model_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    before = {p: p.read_bytes() for p in reference.rglob("*") if p.is_file()}
    code = cli_main(
        [
            "batch",
            "--model",
            str(model_file),
            "--n",
            str(N),
            "--seed",
            "12",
            "--out",
            str(reference),
            "--resume",
            "--no-progress",
        ]
    )
    assert code == 2
    err = capsys.readouterr().err
    assert "manifest.json" in err and "spec.seed" in err
    assert {p: p.read_bytes() for p in reference.rglob("*") if p.is_file()} == before
    assert (
        cli_main(
            [
                "batch",
                "--model",
                str(model_file),
                "--n",
                str(N),
                "--seed",
                str(SEED),
                "--out",
                str(reference),
                "--no-progress",
            ]
        )
        == 2
    )


def test_progress_nmac_counter_counts_only_measured_nmacs() -> None:
    from reports.rundir.parts import nmac_by_equipage
    from reports.rundir.schema import normalize_rows

    rows = normalize_rows(
        pd.DataFrame(
            {
                "equipage": ["none", "none", "none", "local-level"],
                "status": ["ok", "diverged", "ok", "timeout"],
                "nmac": [True, pd.NA, False, pd.NA],
            }
        )
    )
    assert nmac_by_equipage(pd.concat([rows, rows.iloc[:1]])) == {"none": 2, "local-level": 0}
