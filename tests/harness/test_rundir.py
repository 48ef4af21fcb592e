"""The run-directory contract (reports.rundir): the one atomic writer, the manifest, the
re-run templates, the row schema and the lock's record."""

from __future__ import annotations

import json
import os
import shlex
import stat
from collections.abc import Callable, Iterator
from pathlib import Path

import pandas as pd
import pytest

import encounters
from reports.rundir.errors import LockHolder, ManifestError, RunDirLocked
from reports.rundir.files import write_atomic, write_json, write_parquet
from reports.rundir.locks import RunDirLock
from reports.rundir.manifest import Manifest, Resume, Source, Spec, read_manifest, written_by
from reports.rundir.schema import ROW_COLUMNS, empty_rows, normalize_rows


@pytest.fixture()
def umask() -> Iterator[Callable[[int], None]]:
    previous = os.umask(0o022)
    os.umask(previous)

    def set_umask(mask: int) -> None:
        os.umask(mask)

    yield set_umask
    os.umask(previous)


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


def _write_encounter(path: Path) -> None:
    encounters.dump(encounters.load(encounters.library_file("head-on")), path)


def _write_samples(path: Path) -> None:
    (written,) = encounters.write_samples(path.parent, 1, 4)
    written.rename(path)


def _export_new(path: Path) -> None:
    from harness.cli.export import _write_new

    _write_new(path, b"exported\n")


WRITERS = {
    "write_atomic": lambda path: write_atomic(path, "text\n"),
    "write_atomic(replace=False)": lambda path: write_atomic(path, "text\n", replace=False),
    "export": _export_new,
    "write_json": lambda path: write_json(path, {"a": 1}),
    "write_parquet": lambda path: write_parquet(path, pd.DataFrame({"a": [1]})),
    "encounters.dump": _write_encounter,
    "encounters.write_samples": _write_samples,
}


@pytest.mark.parametrize("mask", [0o022, 0o027, 0o002, 0o077])
@pytest.mark.parametrize("writer", sorted(WRITERS))
def test_every_writer_takes_its_permissions_from_the_umask(
    writer: str, mask: int, tmp_path: Path, umask: Callable[[int], None]
) -> None:
    umask(mask)
    target = tmp_path / "out" / "file"
    target.parent.mkdir()
    WRITERS[writer](target)
    assert _mode(target) == 0o666 & ~mask, oct(_mode(target))
    assert [p.name for p in target.parent.iterdir()] == ["file"]  # no temporary file left


@pytest.mark.parametrize("writer", sorted(WRITERS))
def test_every_writer_fsyncs_the_file_and_its_folder(
    writer: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    synced: list[str] = []
    fsync = os.fsync

    def record(fd: int) -> None:
        synced.append("folder" if stat.S_ISDIR(os.fstat(fd).st_mode) else "file")
        fsync(fd)

    monkeypatch.setattr(os, "fsync", record)
    target = tmp_path / "out" / "file"
    target.parent.mkdir()
    WRITERS[writer](target)
    assert synced == ["file", "folder"]


def test_write_atomic_without_replace_never_replaces(tmp_path: Path) -> None:
    target = tmp_path / "f.txt"
    assert write_atomic(target, "first\n", replace=False) == target
    with pytest.raises(FileExistsError):
        write_atomic(target, "second\n", replace=False)
    assert target.read_text() == "first\n"
    assert [p.name for p in tmp_path.iterdir()] == ["f.txt"]  # no temporary file left


def test_write_atomic_replaces_the_whole_file(tmp_path: Path) -> None:
    target = tmp_path / "f.txt"
    target.write_text("old and longer\n")
    assert write_atomic(target, "new\n") == target
    assert target.read_text() == "new\n"
    write_atomic(target, b"\x00bytes")
    assert target.read_bytes() == b"\x00bytes"


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path: Path) -> None:
    # os.replace cannot put a file over a non-empty directory: the write fails at the rename.
    target = tmp_path / "taken"
    target.mkdir()
    (target / "keep").write_text("keep me\n")
    with pytest.raises(OSError):
        write_atomic(target, "new\n")
    assert (target / "keep").read_text() == "keep me\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["taken"]


def spec(**changes: object) -> Spec:
    values: dict[str, object] = dict(
        seed=3,
        n=2,
        first=5,
        equipages=("none", "local-level"),
        source=Source(
            "files",
            files=("/data/{odd} name.toml", "/data/b.toml"),
            sha256=("aa", "bb"),
            encounters=({"id": "x"}, {"id": "y"}),
        ),
        loop={"surveillance": {"rate_hz": 2.0}},
        seeding="how",
    )
    values.update(changes)
    return Spec(**values)  # type: ignore[arg-type]


def manifest(**changes: object) -> Manifest:
    values: dict[str, object] = dict(
        kind="batch",
        command="wellclear batch ...",
        time="2026-01-02T03:04:05Z",
        spec=spec(),
        versions={"wellclear": "0.1.0", "distributed": None},
        rerun=("wellclear", "batch", "{{odd}}", "--first", "{index}", "--out", "runs/r-{index}"),
        rerun_file=("wellclear", "run", "{file}", "--seed", "{seed}"),
        resumes=(Resume("wellclear batch --resume", "2026-01-03T00:00:00Z"),),
    )
    values.update(changes)
    return Manifest(**values)  # type: ignore[arg-type]


def test_the_manifest_round_trips_through_json(tmp_path: Path) -> None:
    m = manifest()
    write_json(tmp_path / "manifest.json", m.to_dict())
    back = read_manifest(tmp_path)
    assert back == m
    assert json.loads((tmp_path / "manifest.json").read_text())["schema_version"] == 2
    model = manifest(spec=spec(source=Source("model", model={"name": "default"})))
    assert Manifest.from_dict(json.loads(json.dumps(model.to_dict()))) == model
    assert written_by(tmp_path) == "batch" and written_by(tmp_path / "x") is None


@pytest.mark.parametrize(
    ("change", "field"),
    [
        (lambda d: d.pop("kind"), "kind"),
        (lambda d: d.update(kind="sample"), "kind"),
        (lambda d: d.update(schema_version=3), "schema_version"),
        (lambda d: d.update(started_utc="x"), "started_utc"),
        (lambda d: d["spec"].update(seed="3"), "spec.seed"),
        (lambda d: d["spec"].update(n=True), "spec.n"),
        (lambda d: d["spec"]["source"].update(kind="web"), "spec.source.kind"),
        (lambda d: d["spec"]["source"].update(files=[1]), "spec.source.files"),
        (lambda d: d["spec"].pop("loop"), "spec.loop"),
        (lambda d: d["resumes"][0].pop("time"), "resumes[0].time"),
        (lambda d: d.update(rerun=["--first", "{where}"]), "rerun"),
        (lambda d: d.update(versions={"numpy": 2}), "versions"),
    ],
)
def test_a_bad_manifest_names_its_field(change: Callable[[dict], object], field: str) -> None:
    value = manifest().to_dict()
    change(value)
    with pytest.raises(ManifestError) as err:
        Manifest.from_dict(value, "DIR/manifest.json")
    assert err.value.field == field and err.value.path == "DIR/manifest.json"


def test_an_unreadable_manifest_is_a_manifest_error(tmp_path: Path) -> None:
    (tmp_path / "manifest.json").write_text("{not json")
    with pytest.raises(ManifestError, match="manifest.json: json: unreadable"):
        read_manifest(tmp_path)


def test_manifests_of_the_first_format_are_read() -> None:
    batch_v1 = {
        "format": 1,
        "command": "wellclear batch --n 2",
        "argv": ["wellclear"],
        "time": "2025-01-01T00:00:00Z",
        "spec": spec().to_dict(),
        "seeds": {"batch_seed": 3},
        "versions": {"numpy": "2"},
        "resumes": [{"command": "again", "time": "2025-01-02T00:00:00Z"}],
    }
    m = Manifest.from_dict(batch_v1)
    assert (m.kind, m.spec, m.versions) == ("batch", spec(), {"numpy": "2"})
    assert m.resumes == (Resume("again", "2025-01-02T00:00:00Z"),)
    assert m.rerun_command(1) == ""  # no template was written then
    run_v1 = {
        "format": 1,
        "command": "wellclear run f.toml",
        "argv": [],
        "time": "t",
        "encounter_file": "/f.toml",
        "encounter_sha256": "cc",
        "encounter": {"id": "f"},
        "equipages": ["none"],
        "seed": 4,
        "loop": {"dt_s": 0.01},
        "versions": {},
    }
    r = Manifest.from_dict(run_v1)
    assert r.kind == "run" and r.spec.seed == 4 and r.spec.source.files == ("/f.toml",)
    assert r.spec.source.encounters == ({"id": "f"},)


def test_rerun_templates_fill_in_index_file_and_seed() -> None:
    m = manifest()
    assert m.rerun_command(7) == (
        "wellclear batch '{odd}' --first 7 --out runs/r-7"  # doubled braces are literal
    )
    # Encounter i of a batch of files is files[i % len(files)].
    assert m.rerun_file_command(6, 99) == "wellclear run '/data/{odd} name.toml' --seed 99"
    assert m.rerun_file_command(7, 1) == "wellclear run /data/b.toml --seed 1"
    sampled = manifest(spec=spec(source=Source("model", model={})))
    assert sampled.rerun_file_command(7, 1) == ""


def test_normalize_rows_gives_every_column_its_dtype() -> None:
    rows = normalize_rows(pd.DataFrame({"encounter_id": ["a"], "nmac": [None], "extra": ["kept"]}))
    for col, dtype in ROW_COLUMNS.items():
        assert str(rows[col].dtype) == dtype, col
    assert rows["nmac"].isna().all() and rows["extra"].tolist() == ["kept"]
    empty = empty_rows()
    assert list(empty.columns) == list(ROW_COLUMNS)
    assert empty.dtypes.astype(str).to_dict() == ROW_COLUMNS


def test_the_lock_records_its_holder_and_clears_it_on_release(tmp_path: Path) -> None:
    with RunDirLock.acquire(tmp_path, "wellclear batch A") as lock:
        assert lock.stale is None
        record = json.loads((tmp_path / ".lock").read_text())
        assert record["pid"] == os.getpid() and record["command"] == "wellclear batch A"
        with pytest.raises(RunDirLocked) as err:
            RunDirLock.acquire(tmp_path, "wellclear batch B")
        assert err.value.holder == LockHolder(
            os.getpid(), record["host"], record["started_utc"], "wellclear batch A"
        )
        assert f"pid {os.getpid()}" in str(err.value)
    assert (tmp_path / ".lock").read_text() == ""
    RunDirLock.acquire(tmp_path, "C").release()


def test_a_record_without_its_lock_is_stale_and_taken_over(tmp_path: Path) -> None:
    # What a killed holder leaves: its record, and no flock (the kernel dropped it).
    dead = {"pid": 999999, "host": "elsewhere", "started_utc": "then", "command": "old"}
    (tmp_path / ".lock").write_text(json.dumps(dead))
    with RunDirLock.acquire(tmp_path, "new") as lock:
        assert lock.stale == LockHolder(999999, "elsewhere", "then", "old")
        assert json.loads((tmp_path / ".lock").read_text())["command"] == "new"


def test_the_batch_command_writes_templates_that_keep_odd_file_names(tmp_path: Path) -> None:
    from harness.batch.runner import BatchSpec
    from harness.cli.batch import manifest as batch_manifest
    from harness.cli.main import build_parser

    folder = tmp_path / "odd {dir}"
    folder.mkdir()
    path = folder / "it's {a} file.toml"
    path.write_text(encounters.library_file("head-on").read_text())
    out = tmp_path / "out"
    args = build_parser().parse_args(["batch", "--encounters", str(path), "--out", str(out)])
    spec = BatchSpec(
        seed=2, n=3, encounters=(encounters.load(path),), sources=(str(path.resolve()),)
    )
    m = Manifest.from_dict(json.loads(json.dumps(batch_manifest(spec, args).to_dict())))
    rerun = m.rerun_command(2)
    assert rerun.startswith("wellclear batch --encounters ")
    assert str(path.resolve()) in shlex.split(rerun)
    assert rerun.endswith("--seed 2 --first 2 --n 1 --out runs/rerun-2")
    assert m.rerun_file_command(2, 77).split()[-2:] == ["--seed", "77"]


def test_the_manifest_reads_the_fallback_volumes_and_refuses_a_bad_one(tmp_path: Path) -> None:
    volumes = {
        "local-level": {
            "volume": "planning",
            "radius_m": 250.0,
            "half_height_m": 50.0,
            "fallbacks": [{"radius_m": 200.0, "half_height_m": 40.0}],
        }
    }
    m = manifest(volumes=volumes)
    write_json(tmp_path / "manifest.json", m.to_dict())
    assert read_manifest(tmp_path).volumes == volumes
    bad = json.loads(json.dumps(m.to_dict()))
    bad["volumes"]["local-level"]["fallbacks"][0]["h_s"] = 80.0
    write_json(tmp_path / "manifest.json", bad)
    with pytest.raises(ManifestError, match=r"volumes\.local-level\.fallbacks\[0\]\.h_s"):
        read_manifest(tmp_path)
