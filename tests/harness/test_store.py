"""The run store: atomic parts, resume keys, refusal of a different spec, one writer."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pandas as pd
import pytest

from reports.rundir.errors import (
    DuplicateRuns,
    ForeignRunDir,
    PartsWithoutManifest,
    RunDirExists,
    RunDirLocked,
    SpecMismatch,
)
from reports.rundir.manifest import Manifest, Source, Spec
from reports.rundir.schema import normalize_rows
from reports.rundir.store import RunStore


def manifest(seed: int = 1, n: int = 4, kind: str = "batch") -> Manifest:
    spec = Spec(
        seed=seed,
        n=n,
        first=0,
        equipages=("none",),
        source=Source("model", model={}),
        loop={"dt_s": 0.01},
        seeding="test",
    )
    return Manifest(
        kind=kind, command="wellclear batch", time="2026-01-01T00:00:00Z", spec=spec, versions={}
    )


def ok_rows(indices: list[int]) -> pd.DataFrame:
    return pd.DataFrame(
        [
            {
                "batch_index": i,
                "encounter_id": f"e-{i}",
                "equipage": eq,
                "seed": 7,
                "status": "ok",
                "error": "",
                "nmac": i % 2 == 0,
                "lowc": True,
                "min_horizontal_m": 100.0 + i,
                "wall_time_s": 0.5,
            }
            for i in indices
            for eq in ("local-level", "none")
        ]
    )


def failure_rows(index: int) -> pd.DataFrame:
    return pd.DataFrame(
        [
            {
                "batch_index": index,
                "encounter_id": f"e-{index}",
                "equipage": eq,
                "seed": 7,
                "status": "error",
                "error": "RuntimeError: boom",
                "nmac": pd.NA,
                "lowc": pd.NA,
            }
            for eq in ("none", "local-level")
        ]
    )


def tracks(indices: list[int]) -> pd.DataFrame:
    return pd.DataFrame(
        {"t_s": [0.0, 1.0] * len(indices), "batch_index": [i for i in indices for _ in (0, 1)]}
    )


def test_parts_round_trip_sorted_with_failures(tmp_path: Path) -> None:
    with RunStore.open(tmp_path / "run", manifest(), resume=False) as store:
        _round_trip(store, tmp_path)


def _round_trip(store: RunStore, tmp_path: Path) -> None:
    store.write_part([2, 3], ok_rows([3, 2]), tracks([2, 3]))
    store.write_part([1], failure_rows(1), pd.DataFrame())
    store.write_part([0], ok_rows([0]), tracks([0]))
    assert store.stored_indices() == {0, 1, 2, 3}
    rows = store.read_rows()
    assert list(zip(rows.batch_index, rows.equipage, strict=True)) == [
        (i, eq) for i in range(4) for eq in ("local-level", "none")
    ]
    assert str(rows["nmac"].dtype) == "boolean"
    assert rows.loc[rows.batch_index == 1, "nmac"].isna().all()
    assert rows.loc[rows.batch_index == 1, "status"].eq("error").all()
    assert math.isnan(rows.loc[2, "min_horizontal_m"])
    assert len(store.read_tracks()) == 6
    leftovers = [p.name for p in (tmp_path / "run").rglob(".tmp-*")]
    assert leftovers == []
    stored = json.loads((tmp_path / "run" / "manifest.json").read_text())
    assert stored["spec"]["equipages"] == ["none"] and stored["kind"] == "batch"
    assert Manifest.from_dict(stored) == manifest()


def test_a_part_is_never_stored_twice(tmp_path: Path) -> None:
    with RunStore.open(tmp_path, manifest(), resume=False) as store:
        store.write_part([0, 1], ok_rows([0, 1]), tracks([0, 1]))
        with pytest.raises(RuntimeError, match="stored twice"):
            store.write_part([1, 0], ok_rows([0, 1]), tracks([0, 1]))


def test_existing_batch_needs_resume(tmp_path: Path) -> None:
    RunStore.open(tmp_path, manifest(), resume=False).close()
    with pytest.raises(RunDirExists) as err:
        RunStore.open(tmp_path, manifest(), resume=False)
    assert err.value.path.endswith("manifest.json")


def test_resume_refuses_a_different_spec_naming_the_field(tmp_path: Path) -> None:
    with RunStore.open(tmp_path, manifest(seed=1), resume=False) as store:
        store.write_part([0], ok_rows([0]), tracks([0]))
    before = (tmp_path / "manifest.json").read_bytes()
    with pytest.raises(SpecMismatch) as err:
        RunStore.open(tmp_path, manifest(seed=2), resume=True)
    assert err.value.path.endswith("manifest.json")
    assert err.value.field == "spec.seed"
    assert (err.value.stored, err.value.wanted) == (1, 2)
    assert "stored 1" in str(err.value)
    assert (tmp_path / "manifest.json").read_bytes() == before  # nothing touched
    RunStore.open(tmp_path, manifest(seed=1), resume=True).close()  # the refusal kept no lock


def test_a_store_has_one_writer_at_a_time(tmp_path: Path) -> None:
    with RunStore.open(tmp_path, manifest(), resume=False):
        with pytest.raises(RunDirLocked) as err:
            RunStore.open(tmp_path, manifest(), resume=True)
    assert err.value.holder is not None and err.value.holder.command == "wellclear batch"
    with RunStore.open(tmp_path, manifest(), resume=True) as again:  # released at the end
        assert again.took_over is None  # a clean release leaves no holder behind


def test_a_directory_another_command_wrote_is_refused(tmp_path: Path) -> None:
    (tmp_path / "manifest.json").write_text(json.dumps(manifest(kind="run").to_dict()))
    before = (tmp_path / "manifest.json").read_bytes()
    for resume in (False, True):
        with pytest.raises(ForeignRunDir) as err:
            RunStore.open(tmp_path, manifest(), resume=resume)
        assert (err.value.written_by, err.value.wanted) == ("run", "batch")
    assert (tmp_path / "manifest.json").read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["manifest.json"]  # no lock, no dirs


def test_parts_without_a_manifest_are_refused(tmp_path: Path) -> None:
    (tmp_path / "parts").mkdir()
    ok_rows([0]).to_parquet(tmp_path / "parts" / "part-00000000-00000000.parquet")
    with pytest.raises(PartsWithoutManifest):
        RunStore.open(tmp_path, manifest(), resume=False)
    assert not (tmp_path / "manifest.json").exists()


def test_readers_refuse_a_run_stored_twice(tmp_path: Path) -> None:
    with RunStore.open(tmp_path, manifest(), resume=False) as store:
        store.write_part([0, 1], ok_rows([0, 1]), tracks([0, 1]))
        store.write_part([2], ok_rows([2]), tracks([2]))
    # What two writers at once left before the lock: encounter 1 in a second part too.
    ok_rows([1]).to_parquet(store.parts_dir / "part-00000001-00000001.parquet")
    with pytest.raises(DuplicateRuns) as err:
        store.read_rows()
    assert err.value.field == "batch_index, equipage"
    assert "batch_index 1 equipage local-level is stored twice" in err.value.problem
    assert "part-00000000-00000001.parquet" in err.value.problem
    assert "part-00000001-00000001.parquet" in err.value.problem
    with pytest.raises(DuplicateRuns, match="encounter 1 is stored twice"):
        store.stored_indices()
    before = (tmp_path / "manifest.json").read_bytes()
    with pytest.raises(DuplicateRuns):  # resuming it would count encounter 1 twice
        RunStore.open(tmp_path, manifest(), resume=True)
    assert (tmp_path / "manifest.json").read_bytes() == before


def test_one_encounter_id_under_two_indices_is_a_run_stored_twice(tmp_path: Path) -> None:
    with RunStore.open(tmp_path, manifest(), resume=False) as store:
        store.write_part([0], ok_rows([0]), tracks([0]))
        store.write_part([1], ok_rows([1]).assign(encounter_id="e-0"), tracks([1]))
    with pytest.raises(DuplicateRuns) as err:
        store.read_rows()
    assert err.value.field == "encounter_id, equipage"
    assert "encounter_id e-0 equipage local-level" in err.value.problem


def test_resume_cleans_temporaries_and_orphan_tracks(tmp_path: Path) -> None:
    with RunStore.open(tmp_path, manifest(), resume=False) as store:
        store.write_part([0], ok_rows([0]), tracks([0]))
    # What a kill between the two renames, or mid-write, leaves behind.
    (store.parts_dir / ".tmp-part-00000001-00000001.parquet-99").write_bytes(b"half")
    (tmp_path / ".tmp-summary.json-99-abcd").write_bytes(b"half")
    ok_rows([1]).to_parquet(store.tracks_dir / "part-00000001-00000001.parquet")
    again = RunStore.open(tmp_path, manifest(), resume=True)
    assert not (tmp_path / ".tmp-summary.json-99-abcd").exists()
    assert again.stored_indices() == {0}
    assert sorted(p.name for p in again.tracks_dir.iterdir()) == ["part-00000000-00000000.parquet"]
    assert [p.name for p in again.parts_dir.iterdir()] == ["part-00000000-00000000.parquet"]
    again.write_part([1], ok_rows([1]), tracks([1]))
    again.close()
    assert again.stored_indices() == {0, 1}
    assert len(json.loads((tmp_path / "manifest.json").read_text())["resumes"]) == 1


def test_normalize_rows_fixes_dtypes() -> None:
    mixed = pd.concat([ok_rows([0]), failure_rows(1)], ignore_index=True)
    out = normalize_rows(mixed)
    assert str(out["nmac"].dtype) == "boolean"
    assert str(out["batch_index"].dtype) == "Int64"
    assert out["status"].tolist() == ["ok", "ok", "error", "error"]


def test_a_part_of_failures_only_has_the_schema_of_a_part_of_ok_rows(tmp_path: Path) -> None:
    with RunStore.open(tmp_path, manifest(), resume=False) as store:
        store.write_part([0], failure_rows(0), tracks([0]))
        store.write_part([1], ok_rows([1]), tracks([1]))
    failed_part, ok_part = (pd.read_parquet(p) for p in store.part_files())
    assert failed_part.dtypes.to_dict() == ok_part.dtypes.to_dict()
    assert failed_part["nmac"].isna().all() and failed_part["lowc"].isna().all()
    assert failed_part["min_horizontal_m"].isna().all()  # nothing measured: NaN, not 0
    rows = store.read_rows()
    assert rows.dtypes.to_dict() == ok_part.dtypes.to_dict()
    assert rows["nmac"].tolist() == [pd.NA, pd.NA, False, False]
    assert int(rows["nmac"].sum()) == 0 and int(rows["lowc"].sum()) == 2
