"""The run directory: the one contract between the commands that write it and the readers.

    manifest.json      what made the directory (`Manifest`): the command kind, the spec, the
                       versions, the re-run command templates, the resumes
    parts/part-I-J.parquet   the rows of encounters I..J, every equipage (`ROW_COLUMNS`)
    tracks/part-I-J.parquet  their 1 Hz tracks (`TRACK_COLUMNS`), and each planning cycle's
                       avoidance waypoints as rows of object `WAYPOINT_OBJECT`
    .lock              held (flock) by the one process writing the directory; it records who

Every file is written by `write_atomic`: a temporary file in the same folder, fsync, rename
(`os.replace`), fsync of the folder; permissions from the umask. A part's tracks are written
before the part: an encounter is stored exactly when a part holding it exists. Readers refuse
parts that hold one run twice.

No JSBSim and no flight code here: harness.batch and reports both read and write through it.
"""

from __future__ import annotations

import dataclasses
import fcntl
import io
import json
import os
import secrets
import shlex
import socket
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any, Self

import pandas as pd
import pyarrow.parquet as pq

from harness.batch.errors import (
    DuplicateRuns,
    ForeignRunDir,
    LockHolder,
    ManifestError,
    NotARunDir,
    PartError,
    RunDirLocked,
    RunDirUnwritable,
)

MANIFEST = "manifest.json"
PARTS = "parts"
TRACKS = "tracks"
LOCK = ".lock"
TMP_PREFIX = ".tmp-"
SCHEMA_VERSION = 2
KINDS = ("batch", "run", "sweep")  # the commands that write a run directory

# ---- the one file writer -------------------------------------------------------------------


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_atomic(path: str | os.PathLike[str], data: bytes | str) -> Path:
    """Write data (str as UTF-8) to path: readers see the old file or the whole new one.

    A temporary file beside it (created 0666 less the umask, like any new file), fsync,
    os.replace, fsync of the folder. On any error the temporary file is removed.
    """
    target = Path(path)
    raw = data.encode("utf-8") if isinstance(data, str) else data
    tmp = target.with_name(f"{TMP_PREFIX}{target.name}-{os.getpid()}-{secrets.token_hex(4)}")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(raw)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    _fsync_dir(target.parent)
    return target


def json_text(value: Any) -> str:
    return json.dumps(value, indent=2, allow_nan=False) + "\n"


def write_json(path: str | os.PathLike[str], value: Any) -> Path:
    return write_atomic(path, json_text(value))


def write_parquet(path: str | os.PathLike[str], frame: pd.DataFrame) -> Path:
    buffer = io.BytesIO()
    frame.to_parquet(buffer, index=False)
    return write_atomic(path, buffer.getvalue())


# ---- rows and tracks -----------------------------------------------------------------------

# The result row of one encounter under one equipage, in order, with its dtype. A failed
# run's nmac / lowc / n_nmac_intruders are <NA> (not measured), never False.
ROW_COLUMNS: dict[str, str] = {
    "encounter_id": "string", "equipage": "string", "batch_index": "Int64", "seed": "Int64",
    "status": "string", "error": "string", "nmac": "boolean", "lowc": "boolean",
    "n_nmac_intruders": "Int64", "min_horizontal_m": "float64", "vertical_at_min_m": "float64",
    "t_min_s": "float64", "worst_intruder": "string", "path_length_m": "float64",
    "nominal_path_length_m": "float64", "path_ratio": "float64", "extra_path_m": "float64",
    "max_deviation_m": "float64", "time_lost_s": "float64", "planner_cycles": "Int64",
    "avoid_time_s": "float64", "latency_p50_ms": "float64", "latency_p99_ms": "float64",
    "latency_max_ms": "float64", "wall_time_s": "float64", "sim_time_s": "float64",
    "geom_t_cpa_s": "float64", "geom_hmd_m": "float64", "geom_vmd_m": "float64",
    "geom_approach_deg": "float64", "intruder_class": "string", "geom_vertical": "string",
    "n_intruders": "Int64", "weight": "float64",
}  # fmt: skip
REQUIRED_COLUMNS = ("encounter_id", "equipage", "status")
# One run: an encounter (by its index, and by its id) under one equipage.
RUN_KEYS = (("batch_index", "equipage"), ("encounter_id", "equipage"))
SORT_KEYS = ["batch_index", "equipage"]
TRACK_COLUMNS = (
    "batch_index", "encounter_id", "equipage", "t_s", "object", "north_m", "east_m", "down_m",
)  # fmt: skip
TRACK_SORT_KEYS = ("batch_index", "equipage", "object", "t_s")
# The object of track rows that hold avoidance waypoints (t_s: the planning cycle's time).
WAYPOINT_OBJECT = "avoidance waypoint"
_DTYPE_ORDER = ("boolean", "Int64", "float64", "string")


def normalize_rows(frame: pd.DataFrame) -> pd.DataFrame:
    """Every row column present with its dtype (nullable bool/int, float, string), so a part of
    failure rows only and a part of ok rows have one schema; other columns left alone."""
    out = frame.copy()
    for dtype in _DTYPE_ORDER:  # missing columns are added dtype by dtype, in ROW_COLUMNS order
        for col in (c for c, d in ROW_COLUMNS.items() if d == dtype):
            if col not in out:
                out[col] = pd.NA
            if dtype == "float64":
                out[col] = pd.to_numeric(out[col], errors="coerce").astype("float64")
            elif dtype == "Int64":
                out[col] = pd.to_numeric(out[col], errors="coerce").astype("Int64")
            elif dtype == "boolean":
                out[col] = out[col].astype("boolean")
            else:
                out[col] = out[col].astype("string")
    return out


def empty_rows() -> pd.DataFrame:
    return pd.DataFrame({c: pd.Series(dtype=d) for c, d in ROW_COLUMNS.items()})


def part_name(indices: Iterable[int]) -> str:
    idx = sorted(indices)
    return f"part-{idx[0]:08d}-{idx[-1]:08d}.parquet"


def part_files(run_dir: str | os.PathLike[str]) -> list[Path]:
    return sorted((Path(run_dir) / PARTS).glob("part-*.parquet"))


def track_files(run_dir: str | os.PathLike[str]) -> list[Path]:
    return sorted((Path(run_dir) / TRACKS).glob("part-*.parquet"))


def write_part(
    run_dir: str | os.PathLike[str], indices: Iterable[int], rows: pd.DataFrame,
    tracks: pd.DataFrame,
) -> Path:  # fmt: skip
    """Store one chunk: its tracks, then its rows (the part is the commit)."""
    root = Path(run_dir)
    idx = sorted(indices)
    name = part_name(idx)
    path = root / PARTS / name
    if path.exists():
        raise RuntimeError(f"{path} exists: encounters {idx[0]}..{idx[-1]} stored twice")
    write_parquet(root / TRACKS / name, tracks)
    write_parquet(path, normalize_rows(rows))
    return path


def _read(path: Path, **kwargs: Any) -> pd.DataFrame:
    try:
        return pd.read_parquet(path, **kwargs)
    except Exception as exc:  # pyarrow raises several types for a damaged file
        raise PartError(path, "parquet", f"unreadable: {exc}") from None


def _refuse_duplicates(run_dir: Path, frames: Sequence[tuple[Path, pd.DataFrame]]) -> None:
    """DuplicateRuns naming the first run two parts (or one part) hold twice."""
    for key in RUN_KEYS:
        keyed = [f[list(key)].assign(_part=p.name) for p, f in frames if set(key) <= set(f)]
        if not keyed:
            continue
        keys = pd.concat(keyed, ignore_index=True)
        twice = keys[keys.duplicated(list(key), keep=False)]
        if twice.empty:
            continue
        first = twice.sort_values([*key, "_part"], kind="stable")
        value = first.iloc[0]
        same = (first[key[0]] == value[key[0]]) & (first[key[1]] == value[key[1]])
        where = sorted(set(first.loc[same, "_part"]))
        label = " ".join(f"{k} {value[k]}" for k in key)
        raise DuplicateRuns(
            run_dir / PARTS, ", ".join(key), f"{label} is stored twice (in {', '.join(where)})"
        )


def read_parts(run_dir: str | os.PathLike[str]) -> pd.DataFrame:
    """Every stored row, normalized, sorted by (batch_index, equipage); refuses a run stored
    twice and a part without the columns every row has."""
    root = Path(run_dir)
    frames = []
    for path in part_files(root):
        frame = _read(path)
        for col in REQUIRED_COLUMNS:
            if col not in frame:
                raise PartError(path, col, "column missing from the part")
        frames.append((path, frame))
    frames = [(p, f) for p, f in frames if not f.empty]
    if not frames:
        return empty_rows()
    _refuse_duplicates(root, frames)
    rows = normalize_rows(pd.concat([f for _, f in frames], ignore_index=True))
    return rows.sort_values(SORT_KEYS, kind="stable").reset_index(drop=True)


def _indices(part: Path) -> set[int]:
    try:
        col = pq.read_table(part, columns=["batch_index"]).column("batch_index")
    except Exception as exc:  # noqa: BLE001 - pyarrow raises several types
        raise PartError(part, "batch_index", f"unreadable: {exc}") from None
    return {int(i) for i in col.to_pylist()}


def stored_indices(run_dir: str | os.PathLike[str]) -> set[int]:
    """batch_index values of every stored encounter (refuses one stored in two parts)."""
    parts = part_files(run_dir)
    done: set[int] = set()
    for k, part in enumerate(parts):
        here = _indices(part)
        again = here & done
        if again:
            index = min(again)
            earlier = next(p for p in parts[:k] if index in _indices(p))
            raise DuplicateRuns(Path(run_dir) / PARTS, "batch_index",
                                f"encounter {index} is stored twice (in {earlier.name}, "
                                f"{part.name})")  # fmt: skip
        done |= here
    return done


def read_tracks(
    run_dir: str | os.PathLike[str], encounter_ids: Sequence[str] | None = None
) -> pd.DataFrame:
    """The stored 1 Hz tracks (of these encounters only, if given), long format, sorted."""
    if encounter_ids is not None and not encounter_ids:
        return pd.DataFrame({c: pd.Series(dtype=object) for c in TRACK_COLUMNS})
    frames = []
    for path in track_files(run_dir):
        if encounter_ids is None:
            frames.append(_read(path))
            continue
        try:
            names = pq.read_schema(path).names
        except Exception as exc:  # noqa: BLE001 - pyarrow raises several types
            raise PartError(path, "parquet", f"unreadable: {exc}") from None
        if "encounter_id" in names:  # a chunk of failures only has no tracks
            frames.append(_read(path, filters=[("encounter_id", "in", list(encounter_ids))]))
    frames = [f for f in frames if not f.empty]
    if not frames:
        return pd.DataFrame({c: pd.Series(dtype=object) for c in TRACK_COLUMNS})
    tracks = pd.concat(frames, ignore_index=True)
    keys = [k for k in TRACK_SORT_KEYS if k in tracks]
    return tracks.sort_values(keys, kind="stable").reset_index(drop=True)


def clean(run_dir: str | os.PathLike[str]) -> None:
    """Delete what an interrupted write leaves: temporary files, tracks without their part.
    Only the lock holder may call it."""
    root = Path(run_dir)
    for folder in (root, root / PARTS, root / TRACKS):
        if folder.is_dir():
            for tmp in folder.glob(f"{TMP_PREFIX}*"):
                tmp.unlink()
    parts = {p.name for p in part_files(root)}
    for track in track_files(root):
        if track.name not in parts:
            track.unlink()


# ---- the manifest --------------------------------------------------------------------------


class _Fields:
    """Typed access to one JSON object of manifest.json; errors name the dotted field."""

    def __init__(self, path: str, value: Any, where: str) -> None:
        if not isinstance(value, dict):
            raise ManifestError(path, where or "manifest", "is not an object")
        self.path, self.value, self.where = path, value, where

    def _name(self, key: str) -> str:
        return f"{self.where}.{key}" if self.where else key

    def get(self, key: str, kind: type | tuple[type, ...], default: Any = ...) -> Any:
        if key not in self.value:
            if default is ...:
                raise ManifestError(self.path, self._name(key), "missing")
            return default
        value = self.value[key]
        bad_int = kind is int and isinstance(value, bool)
        if not isinstance(value, kind) or bad_int:
            names = kind.__name__ if isinstance(kind, type) else "/".join(k.__name__ for k in kind)
            raise ManifestError(self.path, self._name(key), f"expected {names}, got {value!r}")
        return value

    def sub(self, key: str) -> _Fields:
        return _Fields(self.path, self.get(key, dict), self._name(key))

    def strings(self, key: str, default: Any = ...) -> tuple[str, ...]:
        items = self.get(key, list, default)
        if not all(isinstance(s, str) for s in items):
            raise ManifestError(self.path, self._name(key), "expected a list of strings")
        return tuple(items)

    def refuse_unknown(self, known: Iterable[str]) -> None:
        extra = sorted(set(self.value) - set(known))
        if extra:
            raise ManifestError(self.path, self._name(extra[0]), "unknown field")


@dataclass(frozen=True)
class Source:
    """Where a spec's encounters come from: a model, or files flown in turn."""

    kind: str  # "model" or "files"
    model: dict[str, Any] | None = None  # the model's to_dict()
    files: tuple[str, ...] = ()  # absolute paths
    sha256: tuple[str, ...] = ()  # of each file
    encounters: tuple[dict[str, Any], ...] = ()  # each file's encounter (encounter_to_dict)

    def to_dict(self) -> dict[str, Any]:
        if self.kind == "model":
            return {"kind": "model", "model": self.model}
        out: dict[str, Any] = {"kind": "files", "files": list(self.files),
                               "sha256": list(self.sha256)}  # fmt: skip
        if self.encounters:
            out["encounters"] = list(self.encounters)
        return out

    @classmethod
    def _from(cls, f: _Fields) -> Source:
        kind = f.get("kind", str)
        if kind == "model":
            f.refuse_unknown(("kind", "model"))
            return cls("model", model=f.get("model", dict))
        if kind != "files":
            raise ManifestError(f.path, f._name("kind"), f"expected model or files, got {kind!r}")
        f.refuse_unknown(("kind", "files", "sha256", "encounters"))
        encounters = f.get("encounters", list, [])
        if not all(isinstance(e, dict) for e in encounters):
            raise ManifestError(f.path, f._name("encounters"), "expected a list of objects")
        return cls("files", files=f.strings("files"), sha256=f.strings("sha256"),
                   encounters=tuple(encounters))  # fmt: skip


@dataclass(frozen=True)
class Spec:
    """What was flown: encounters [first, first + n) of the source, each once per equipage,
    with the loop config; seed is the batch seed (a `run`'s run seed); seeding says how the
    seeds of encounter i derive from it. A resumed batch must ask for the same spec."""

    seed: int
    n: int
    first: int
    equipages: tuple[str, ...]
    source: Source
    loop: dict[str, Any]
    seeding: str

    def to_dict(self) -> dict[str, Any]:
        return {
            "seed": self.seed, "n": self.n, "first": self.first,
            "equipages": list(self.equipages), "source": self.source.to_dict(),
            "loop": self.loop, "seeding": self.seeding,
        }  # fmt: skip

    @classmethod
    def _from(cls, f: _Fields) -> Spec:
        f.refuse_unknown(("seed", "n", "first", "equipages", "source", "loop", "seeding"))
        return cls(
            seed=f.get("seed", int), n=f.get("n", int), first=f.get("first", int),
            equipages=f.strings("equipages"), source=Source._from(f.sub("source")),
            loop=f.get("loop", dict), seeding=f.get("seeding", str),
        )  # fmt: skip

    def file_of(self, index: int) -> str | None:
        """The file encounter `index` comes from (files flown in turn), or None for a model."""
        files = self.source.files
        return files[index % len(files)] if files else None


@dataclass(frozen=True)
class Resume:
    """A later command that continued the directory."""

    command: str
    time: str


@dataclass(frozen=True)
class Manifest:
    """manifest.json: what made a run directory.

    kind: the command that wrote it ("batch" or "run"); command: its command line; time: when
    it started (UTC, ISO 8601); spec: what was flown; versions: the packages the rows depend on;
    resumes: the commands that continued it.

    rerun and rerun_file are command-line templates (argv, str.format fields, literal braces
    doubled) that the writing command fills in from its spec: rerun flies encounter {index}
    alone with the same rows; rerun_file flies the file of encounter {index} ({file}) with the
    run seed {seed}; export writes encounter {encounter} flown under {equipage} from the run
    directory {run_dir} as a {format} file ({stem}: a file name of the two). Empty when there is
    none (export: a manifest written before it had one).
    """

    kind: str
    command: str
    time: str
    spec: Spec
    versions: dict[str, str | None]
    rerun: tuple[str, ...] = ()
    rerun_file: tuple[str, ...] = ()
    export: tuple[str, ...] = ()
    resumes: tuple[Resume, ...] = ()
    schema_version: int = SCHEMA_VERSION

    def to_dict(self) -> dict[str, Any]:
        return {
            "schema_version": self.schema_version,
            "kind": self.kind,
            "command": self.command,
            "time": self.time,
            "spec": self.spec.to_dict(),
            "versions": dict(self.versions),
            "rerun": list(self.rerun),
            "rerun_file": list(self.rerun_file),
            "export": list(self.export),
            "resumes": [dataclasses.asdict(r) for r in self.resumes],
        }

    @classmethod
    def from_dict(cls, value: Any, path: str = MANIFEST) -> Manifest:
        """The manifest of a JSON object; ManifestError naming the field when it is not one.
        Reads the first format too (written before schema_version, by `batch` and `run`)."""
        f = _Fields(path, value, "")
        if "schema_version" not in f.value and f.value.get("format") == 1:
            return _from_format_1(f)
        version = f.get("schema_version", int)
        if version != SCHEMA_VERSION:
            raise ManifestError(path, "schema_version", f"{version} is not {SCHEMA_VERSION}: "
                                "written by another version of wellclear")  # fmt: skip
        f.refuse_unknown(d.name for d in dataclasses.fields(cls))
        kind = f.get("kind", str)
        if kind not in KINDS:
            raise ManifestError(path, "kind", f"expected one of {KINDS}, got {kind!r}")
        versions = f.get("versions", dict)
        if not all(isinstance(v, str | None) for v in versions.values()):
            raise ManifestError(path, "versions", "expected strings or null")
        resumes = []
        for i, item in enumerate(f.get("resumes", list, [])):
            r = _Fields(path, item, f"resumes[{i}]")
            r.refuse_unknown(("command", "time"))
            resumes.append(Resume(r.get("command", str), r.get("time", str)))
        manifest = cls(
            kind=kind, command=f.get("command", str), time=f.get("time", str),
            spec=Spec._from(f.sub("spec")), versions=versions, rerun=f.strings("rerun", []),
            rerun_file=f.strings("rerun_file", []), export=f.strings("export", []),
            resumes=tuple(resumes),
        )  # fmt: skip
        for name in ("rerun", "rerun_file", "export"):
            try:
                fields = _EXPORT_FIELDS if name == "export" else {}
                manifest._fill(getattr(manifest, name), 0, 0, **fields)
            except (KeyError, IndexError, ValueError) as exc:
                raise ManifestError(path, name, f"not a command template: {exc}") from None
        return manifest

    def resumed(self, command: str, at: str) -> Manifest:
        return dataclasses.replace(self, resumes=(*self.resumes, Resume(command, at)))

    def _fill(self, template: Sequence[str], index: int, seed: int, **fields: str) -> str:
        if not template:
            return ""
        file = self.spec.file_of(index) or ""
        return shlex.join(t.format(index=index, file=file, seed=seed, **fields) for t in template)

    def rerun_command(self, index: int) -> str:
        """The command that flies encounter `index` alone, its rows identical; "" if none."""
        return self._fill(self.rerun, index, 0)

    def rerun_file_command(self, index: int, seed: int) -> str:
        """The command that flies encounter `index`'s file with run seed `seed`; "" if none."""
        if self.spec.file_of(index) is None:
            return ""
        return self._fill(self.rerun_file, index, seed)

    def export_command(
        self, run_dir: str, index: int, encounter_id: str, equipage: str, fmt: str
    ) -> str:
        """The command that writes encounter `index` (`encounter_id`) flown under `equipage`
        from `run_dir` as a `fmt` file; "" if the manifest has no export template."""
        safe = "".join(c if c.isalnum() or c in "-_." else "-" for c in
                       f"{encounter_id}-{equipage}")  # fmt: skip
        stem = safe.strip("-.") or "encounter"  # no option-like or hidden file name
        if run_dir.startswith("-"):
            run_dir = f"./{run_dir}"
        return self._fill(self.export, index, 0, run_dir=run_dir, encounter=encounter_id,
                          equipage=equipage, format=fmt, stem=stem)  # fmt: skip


_EXPORT_FIELDS = {"run_dir": "run", "encounter": "e", "equipage": "none", "format": "daa",
                  "stem": "e-none"}  # fmt: skip


def _from_format_1(f: _Fields) -> Manifest:
    """A manifest of the first format: a batch's (with "spec") or a run's."""
    common = {"command": f.get("command", str), "time": f.get("time", str),
              "versions": f.get("versions", dict)}  # fmt: skip
    resumes = tuple(
        Resume(str(r.get("command")), str(r.get("time")))
        for r in f.get("resumes", list, [])
        if isinstance(r, dict)
    )
    if "spec" in f.value:
        return Manifest(kind="batch", spec=Spec._from(f.sub("spec")), resumes=resumes, **common)
    source = Source("files", files=(f.get("encounter_file", str),),
                    sha256=(f.get("encounter_sha256", str),),
                    encounters=(f.get("encounter", dict),))  # fmt: skip
    spec = Spec(seed=f.get("seed", int), n=1, first=0, equipages=f.strings("equipages"),
                source=source, loop=f.get("loop", dict), seeding="run seed: the seed given")
    return Manifest(kind="run", spec=spec, **common)


def utc_now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


def read_manifest(run_dir: str | os.PathLike[str]) -> Manifest:
    """The directory's manifest; NotARunDir when it has none, ManifestError when it is bad."""
    root = Path(run_dir)
    if not root.is_dir():
        raise NotARunDir(root, "run directory", "does not exist or is not a directory")
    path = root / MANIFEST
    if not path.is_file():
        raise NotARunDir(root, MANIFEST, "not a run directory (no manifest.json)")
    try:
        value = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ManifestError(path, "json", f"unreadable: {exc}") from None
    return Manifest.from_dict(value, str(path))


def written_by(run_dir: str | os.PathLike[str]) -> str | None:
    """The kind of command that wrote the directory, None when it holds no manifest."""
    if not (Path(run_dir) / MANIFEST).exists():
        return None
    return read_manifest(run_dir).kind


def refuse_foreign(run_dir: str | os.PathLike[str], kind: str) -> None:
    """ForeignRunDir unless the directory is new to a `kind` command or written by one."""
    writer = written_by(run_dir)
    if writer is not None and writer != kind:
        raise ForeignRunDir(Path(run_dir) / MANIFEST, writer, kind)


# ---- one writer at a time ------------------------------------------------------------------


def _holder(fd: int) -> LockHolder | None:
    try:
        value = json.loads(os.pread(fd, 65536, 0).decode("utf-8"))
        return LockHolder(int(value["pid"]), str(value["host"]), str(value["started_utc"]),
                          str(value["command"]))  # fmt: skip
    except (OSError, ValueError, KeyError, TypeError):
        return None


@dataclass
class RunDirLock:
    """The run directory's lock: an exclusive flock on DIR/.lock, which records the holder.

    The kernel drops a flock when its process dies, however it dies: a lock file naming a
    holder whose lock is free was left by a killed process, and is taken over (`stale`).
    """

    run_dir: Path
    fd: int
    stale: LockHolder | None = None
    _open: bool = field(default=True, repr=False)

    @classmethod
    def acquire(cls, run_dir: str | os.PathLike[str], command: str) -> RunDirLock:
        """Take the lock now, or RunDirLocked naming its holder (no waiting)."""
        root = Path(run_dir)
        path = root / LOCK
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
        except OSError as exc:
            raise RunDirUnwritable(path, "lock", f"cannot create: {exc.strerror or exc}") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _holder(fd)
            os.close(fd)
            raise RunDirLocked(root, holder) from None
        except OSError as exc:
            os.close(fd)
            raise RunDirUnwritable(path, "lock", f"cannot lock it: {exc.strerror or exc}") from None
        stale = _holder(fd)
        me = {"pid": os.getpid(), "host": socket.gethostname(), "started_utc": utc_now(),
              "command": command}  # fmt: skip
        data = json_text(me).encode("utf-8")
        os.ftruncate(fd, 0)
        os.pwrite(fd, data, 0)
        os.fsync(fd)
        return cls(root, fd, stale)

    def release(self) -> None:
        """Clear the record and drop the lock (also done when the process ends)."""
        if not self._open:
            return
        self._open = False
        try:
            os.ftruncate(self.fd, 0)
        finally:
            os.close(self.fd)  # closing the last descriptor drops the flock

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.release()


def claim(run_dir: str | os.PathLike[str], kind: str, command: str) -> RunDirLock:
    """The lock of a directory for a `kind` command: refuses a directory another kind of
    command wrote (before and again after locking) and one another process writes now."""
    refuse_foreign(run_dir, kind)
    lock = RunDirLock.acquire(run_dir, command)
    try:
        refuse_foreign(run_dir, kind)
    except BaseException:
        lock.release()
        raise
    return lock

