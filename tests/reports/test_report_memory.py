"""The report's Arrow allocations come from the C allocator (reports.rundir.scan.system_memory),
not Arrow's default pool, which keeps what it frees for Arrow alone."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pyarrow as pa
import pytest

from reports import build
from reports.rundir.scan import PartScan, system_memory

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)


def test_system_memory_switches_the_pool_and_restores_it() -> None:
    before = pa.default_memory_pool().backend_name
    with system_memory():
        assert pa.default_memory_pool().backend_name == "system"
    assert pa.default_memory_pool().backend_name == before
    with pytest.raises(RuntimeError), system_memory():
        raise RuntimeError("inside")
    assert pa.default_memory_pool().backend_name == before


def test_a_scan_inside_it_holds_its_strings_in_the_system_pool(batch_dir: Path) -> None:
    system = pa.system_memory_pool()
    held = system.bytes_allocated()
    with system_memory():
        frame = PartScan(batch_dir).frame(["intruder_class", "geom_vertical", "error"])
        assert system.bytes_allocated() > held  # pandas' arrow-backed strings, and the keys
    assert len(frame) > 0


def test_build_report_reads_and_computes_in_the_system_pool(
    run_copy: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    seen: list[str] = []
    summarize = build.summarize

    def recording(rows: Any, **kwargs: Any) -> dict[str, Any]:
        seen.append(pa.default_memory_pool().backend_name)
        return summarize(rows, **kwargs)

    before = pa.default_memory_pool().backend_name
    monkeypatch.setattr(build, "summarize", recording)
    build.build_report(run_copy)
    assert seen == ["system"]
    assert pa.default_memory_pool().backend_name == before


def test_a_sweep_point_reads_only_its_columns_and_gives_the_whole_tables_rows(
    batch_dir: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from reports import sweep
    from reports.rundir import scan as scan_module
    from reports.rundir.parts import read_parts

    read: set[str] = set()
    table = scan_module.PartScan._table

    def spying(self: scan_module.PartScan, k: int, columns: list[str], *rest: Any) -> pa.Table:
        read.update(columns)
        return table(self, k, columns, *rest)

    monkeypatch.setattr(scan_module.PartScan, "_table", spying)
    got = sweep.point_rows(batch_dir, "p", {"k": 1})
    assert read == {*scan_module.KEY_COLUMNS, *sweep.POINT_COLUMNS}
    assert len(read) < len(read_parts(batch_dir).columns)

    class Whole:  # the whole table, as point_rows read it before
        def __init__(self, run_dir: Path) -> None:
            self.run_dir = run_dir

        def frame(self, columns: Any) -> Any:
            return read_parts(self.run_dir)

    monkeypatch.setattr(sweep, "PartScan", Whole)
    expected = sweep.point_rows(batch_dir, "p", {"k": 1})
    assert got and got == expected
