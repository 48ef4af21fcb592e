"""The report's Arrow allocations come from the C allocator (harness.batch.scan.system_memory),
not Arrow's default pool, which keeps what it frees for Arrow alone."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pyarrow as pa
import pytest

from harness.batch.scan import PartScan, system_memory
from reports import build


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

    def recording(rows: Any) -> dict[str, Any]:
        seen.append(pa.default_memory_pool().backend_name)
        return summarize(rows)

    before = pa.default_memory_pool().backend_name
    monkeypatch.setattr(build, "summarize", recording)
    build.build_report(run_copy)
    assert seen == ["system"]
    assert pa.default_memory_pool().backend_name == before
