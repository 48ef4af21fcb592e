"""The parts of an object store (moto's S3 server) read a few columns at a time: the committed
parts only, the same columns and statistics as the local copy, the spool folder removed."""

from __future__ import annotations

import gc
from pathlib import Path

import pandas as pd
import pytest

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)

pytest.importorskip("moto")
s3fs = pytest.importorskip("s3fs")

from reports.rundir.files import parquet_bytes  # noqa: E402
from reports.rundir.manifest import read_manifest  # noqa: E402
from reports.rundir.parts import read_parts, read_tracks  # noqa: E402
from reports.rundir.scan import KEY_COLUMNS, PartScan  # noqa: E402
from reports.rundir.store import RunStore  # noqa: E402
from reports.stats import summarize  # noqa: E402
from tests.harness.test_object_store import BUCKET, fs, s3_env  # noqa: E402, F401


def test_a_scan_of_s3_reads_the_committed_parts_as_the_local_copy(
    batch_dir: Path,
    s3_env: dict[str, str],  # noqa: F811
) -> None:
    # An S3 filesystem cached by an earlier module reaches that module's server, now stopped.
    s3fs.S3FileSystem.clear_instance_cache()
    url = f"s3://{BUCKET}/scanned"
    rows = read_parts(batch_dir)
    tracks = read_tracks(batch_dir)
    with RunStore.open(url, read_manifest(batch_dir), resume=False) as store:
        for piece in ([0, 1], [2, 3]):
            store.write_part(
                piece,
                rows[rows["batch_index"].isin(piece)],
                tracks[tracks["batch_index"].isin(piece)],
            )
    # A part without its commit record (a worker killed before it): it counts not.
    fs().pipe_file(
        f"{BUCKET}/scanned/parts/part-00000004-00000004.parquet",  # type: ignore[attr-defined]
        parquet_bytes(rows[rows["batch_index"] == 0].assign(batch_index=4)),
    )
    scan = PartScan(url)
    assert scan.names == ["part-00000000-00000001.parquet", "part-00000002-00000003.parquet"]
    columns = [c for c in rows.columns if c not in KEY_COLUMNS]
    pd.testing.assert_frame_equal(scan.frame(columns), rows[[*KEY_COLUMNS, *columns]])
    assert summarize(scan) == summarize(PartScan(batch_dir)) == summarize(rows)
    spool = Path(scan._paths[0]).parent
    assert spool.is_dir() and not str(spool).startswith(str(batch_dir))
    del scan
    gc.collect()
    assert not spool.exists()  # the copies go with the scan
