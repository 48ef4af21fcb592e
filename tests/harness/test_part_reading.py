"""Readers that take only what they need: the tracks of a few encounters open only the parts
that hold them; the rows can be read a few columns at a time."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from reports.build import read_tracks
from reports.rundir.errors import PartError
from reports.rundir.files import TRACKS
from reports.rundir.parts import read_parts, stored_nmac
from reports.rundir.store import RunStore
from tests.harness.test_store import manifest, ok_rows


def tracks_of(indices: list[int]) -> pd.DataFrame:
    return pd.DataFrame(
        [
            {
                "batch_index": i,
                "encounter_id": f"e-{i}",
                "equipage": eq,
                "t_s": t,
                "object": "ownship",
                "north_m": 1.0,
                "east_m": 2.0,
                "down_m": -3.0,
            }
            for i in indices
            for eq in ("local-level", "none")
            for t in (0.0, 1.0)
        ]
    )


@pytest.fixture
def store(tmp_path: Path) -> Path:
    with RunStore.open(tmp_path / "run", manifest(n=6), resume=False) as s:
        for piece in ([0, 1], [2, 3], [4, 5]):
            s.write_part(piece, ok_rows(piece), tracks_of(piece))
    return tmp_path / "run"


def test_the_tracks_of_a_few_encounters_open_only_their_parts(store: Path) -> None:
    # A part that cannot be read: a reader that opens it fails.
    (store / TRACKS / "part-00000002-00000003.parquet").write_bytes(b"not parquet")
    got = read_tracks(store, ["e-0", "e-5"], [0, 5])
    assert sorted(set(got["encounter_id"])) == ["e-0", "e-5"]
    assert len(got) == 2 * 2 * 2  # two encounters, two equipages, two samples
    with pytest.raises(PartError):  # without the indices every part is opened
        read_tracks(store, ["e-0", "e-5"])
    with pytest.raises(PartError):  # and an index in the damaged part's range opens it
        read_tracks(store, ["e-0", "e-3"], [0, 3])


def test_rows_can_be_read_a_few_columns_at_a_time(store: Path) -> None:
    few = read_parts(store, columns=["nmac"])
    assert set(few.columns) == {"encounter_id", "equipage", "status", "batch_index", "nmac"}
    full = read_parts(store)
    pd.testing.assert_frame_equal(few, full[few.columns])
    assert stored_nmac(store) == {"local-level": 3, "none": 3}
