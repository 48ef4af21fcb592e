"""The run directory: atomic parts, resume keys, refusal of a different spec."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pandas as pd
import pytest

from encounters.errors import InputError
from harness.batch.store import RunStore, normalize_rows


def manifest(seed: int = 1, n: int = 4) -> dict[str, object]:
    return {"command": "wellclear batch", "spec": {"seed": seed, "n": n, "eq": ("none",)}}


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
    store = RunStore.open(tmp_path / "run", manifest(), resume=False)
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
    assert json.loads((tmp_path / "run" / "manifest.json").read_text())["spec"]["eq"] == ["none"]


def test_a_part_is_never_stored_twice(tmp_path: Path) -> None:
    store = RunStore.open(tmp_path, manifest(), resume=False)
    store.write_part([0, 1], ok_rows([0, 1]), tracks([0, 1]))
    with pytest.raises(RuntimeError, match="stored twice"):
        store.write_part([1, 0], ok_rows([0, 1]), tracks([0, 1]))


def test_existing_batch_needs_resume(tmp_path: Path) -> None:
    RunStore.open(tmp_path, manifest(), resume=False)
    with pytest.raises(InputError, match="manifest.json.*--resume"):
        RunStore.open(tmp_path, manifest(), resume=False)


def test_resume_refuses_a_different_spec_naming_the_field(tmp_path: Path) -> None:
    RunStore.open(tmp_path, manifest(seed=1), resume=False).write_part(
        [0], ok_rows([0]), tracks([0])
    )
    before = (tmp_path / "manifest.json").read_bytes()
    with pytest.raises(InputError) as err:
        RunStore.open(tmp_path, manifest(seed=2), resume=True)
    assert err.value.source.endswith("manifest.json")
    assert err.value.field == "spec.seed"
    assert "stored 1" in str(err.value) and "2" in err.value.problem
    assert (tmp_path / "manifest.json").read_bytes() == before  # nothing touched


def test_resume_cleans_temporaries_and_orphan_tracks(tmp_path: Path) -> None:
    store = RunStore.open(tmp_path, manifest(), resume=False)
    store.write_part([0], ok_rows([0]), tracks([0]))
    # What a kill between the two renames, or mid-write, leaves behind.
    (store.parts_dir / ".tmp-part-00000001-00000001.parquet-99").write_bytes(b"half")
    ok_rows([1]).to_parquet(store.tracks_dir / "part-00000001-00000001.parquet")
    again = RunStore.open(tmp_path, manifest(), resume=True)
    assert again.stored_indices() == {0}
    assert sorted(p.name for p in again.tracks_dir.iterdir()) == ["part-00000000-00000000.parquet"]
    assert [p.name for p in again.parts_dir.iterdir()] == ["part-00000000-00000000.parquet"]
    again.write_part([1], ok_rows([1]), tracks([1]))
    assert again.stored_indices() == {0, 1}
    assert len(json.loads((tmp_path / "manifest.json").read_text())["resumes"]) == 1


def test_normalize_rows_fixes_dtypes() -> None:
    mixed = pd.concat([ok_rows([0]), failure_rows(1)], ignore_index=True)
    out = normalize_rows(mixed)
    assert str(out["nmac"].dtype) == "boolean"
    assert str(out["batch_index"].dtype) == "Int64"
    assert out["status"].tolist() == ["ok", "ok", "error", "error"]


def test_a_part_of_failures_only_has_the_schema_of_a_part_of_ok_rows(tmp_path: Path) -> None:
    store = RunStore.open(tmp_path, manifest(), resume=False)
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
