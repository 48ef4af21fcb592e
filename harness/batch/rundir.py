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

The same directory can live in an object store (`Location`: an fsspec URL such as
s3://bucket/prefix). There an object is written whole by one PUT, and nothing is renamed, so
a part commits by a record of its own, written last:

    commits/part-I-J.json    {"part", "indices", "rows", "nmac", "writer"}: the part counts
                       only once this exists (and the part too); parts and tracks without it,
                       and records without their part, are ignored by every reader and deleted
                       by the next lock holder
    lock.json          the holder record (`ObjectLock`), created only if absent (S3's
                       If-None-Match), renewed every HEARTBEAT_S seconds while held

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
import threading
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
    LockLost,
    ManifestError,
    NotARunDir,
    PartError,
    RunDirLocked,
    RunDirUnwritable,
    StoreUnreachable,
    StoreURLError,
)

MANIFEST = "manifest.json"
PARTS = "parts"
TRACKS = "tracks"
LOCK = ".lock"
COMMITS = "commits"
OBJECT_LOCK = "lock.json"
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


# ---- where a run directory lives -----------------------------------------------------------

LOCAL_PROTOCOLS = ("file", "local")


class Location:
    """A run directory: a local folder (`path`), or a prefix (`root`) of an fsspec filesystem
    (`fs`), named by `url` as it was given.

    It pickles as its URL alone, so a worker that gets one opens the store itself, with the
    credentials of its own environment (for s3://, the AWS_* variables): no secret travels in
    a task, and none is in the URL (`of` refuses one that holds credentials).
    """

    def __init__(self, url: str, path: Path | None, fs: Any = None, root: str = "") -> None:
        self.url, self.path, self.fs, self.root = url, path, fs, root

    @classmethod
    def of(cls, where: str | os.PathLike[str] | Location) -> Location:
        """The location a path or URL names; StoreURLError when no store can be opened."""
        if isinstance(where, Location):
            return where
        if not isinstance(where, str):
            return cls(os.fspath(where), Path(where))
        protocol, sep, rest = where.partition("://")
        if not sep:
            return cls(where, Path(where))
        if protocol in LOCAL_PROTOCOLS:
            return cls(where, Path(rest))
        netloc = rest.split("/", 1)[0]
        if "@" in netloc:  # never echo what stands before the @
            shown = f"{protocol}://...@{rest.split('@', 1)[1]}"
            raise StoreURLError(shown, "url", "holds credentials: give them in the environment "
                                "(for s3://: AWS_ACCESS_KEY_ID, AWS_SECRET_ACCESS_KEY), never in "
                                "the URL")  # fmt: skip
        if not protocol.isidentifier() or not netloc:
            raise StoreURLError(where, "url", "expected PROTOCOL://BUCKET/PREFIX or a path")
        try:
            import fsspec

            fs, root = fsspec.core.url_to_fs(where)
        except ImportError as exc:
            raise StoreURLError(where, "url", f"protocol {protocol!r} needs a package that is "
                                f"not installed ({exc})") from None  # fmt: skip
        except (ValueError, TypeError) as exc:
            raise StoreURLError(where, "url", f"unknown protocol {protocol!r} ({exc})") from None
        return cls(where, None, fs, str(root).rstrip("/"))

    @property
    def remote(self) -> bool:
        return self.fs is not None

    @property
    def name(self) -> str:
        """The run directory's own name (its last path component)."""
        if self.path is not None:
            return self.path.resolve().name
        return self.root.rsplit("/", 1)[-1]

    def local(self) -> Path:
        assert self.path is not None, "a local run directory"
        return self.path

    def key(self, *names: str) -> str:
        return "/".join([self.root, *names])

    def child(self, *names: str) -> str:
        """The URL (or path) of a file of the directory, as a user would name it."""
        if self.path is not None:
            return str(self.path.joinpath(*names))
        return "/".join([self.url.rstrip("/"), *names])

    def __str__(self) -> str:
        return self.url

    def __repr__(self) -> str:
        return f"Location({self.url!r})"

    def __reduce__(self) -> tuple[Any, tuple[str]]:
        return (Location.of, (self.url,))

    # The object store's operations: its errors in the batch's terms.
    def _call(self, what: str, fn: Any, *args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except (FileNotFoundError, FileExistsError):
            raise
        except Exception as exc:  # noqa: BLE001 - botocore, aiohttp and fsspec raise many
            raise StoreUnreachable(self.url, what, f"{type(exc).__name__}: {exc}") from None

    def read(self, *names: str) -> bytes:
        data: bytes = self._call("/".join(names), self.fs.cat_file, self.key(*names))
        return data

    def write(self, data: bytes | str, *names: str, create: bool = False) -> None:
        """One whole object (one PUT); create: only if it does not exist (FileExistsError),
        atomically where the store has conditional writes (S3), else checked first."""
        raw = data.encode("utf-8") if isinstance(data, str) else data
        key = self.key(*names)
        kwargs: dict[str, Any] = {}
        if create and "s3" in _protocols(self.fs):
            kwargs["mode"] = "create"  # If-None-Match: *
        elif create and self.exists(*names):
            raise FileExistsError(key)
        try:
            self._call("/".join(names), self.fs.pipe_file, key, raw, **kwargs)
        except FileNotFoundError:
            raise StoreUnreachable(self.url, "/".join(names), "no such bucket") from None

    def exists(self, *names: str) -> bool:
        """Asked of the store now (another process may have written it since a listing)."""
        self.fs.invalidate_cache(self.key(*names))
        return bool(self._call("/".join(names), self.fs.exists, self.key(*names)))

    def listing(self, folder: str) -> dict[str, dict[str, Any]]:
        """The objects in a folder of the directory, by name (listed afresh, not cached)."""
        try:
            items = self._call(folder, self.fs.ls, self.key(folder), detail=True, refresh=True)
        except FileNotFoundError:
            return {}
        finally:  # a cached listing would hide what other processes write later
            self.fs.invalidate_cache(self.key(folder))
        out = {}
        for info in items:
            if info.get("type", "file") == "file":
                out[str(info["name"]).rstrip("/").rsplit("/", 1)[-1]] = dict(info)
        return out

    def delete(self, *names: str) -> None:
        try:
            self._call("/".join(names), self.fs.rm_file, self.key(*names))
        except FileNotFoundError:
            pass


def _protocols(fs: Any) -> tuple[str, ...]:
    protocol = fs.protocol
    return (protocol,) if isinstance(protocol, str) else tuple(protocol)


Where = str | os.PathLike[str] | Location


def store_file(where: Where, name: str, data: bytes | str) -> str:
    """Write a file of the run directory whole (locally: `write_atomic`); its path or URL."""
    loc = Location.of(where)
    if loc.remote:
        loc.write(data, name)
    else:
        write_atomic(loc.local() / name, data)
    return loc.child(name)


def load_file(where: Where, name: str) -> bytes:
    loc = Location.of(where)
    return loc.read(name) if loc.remote else (loc.local() / name).read_bytes()


# ---- rows and tracks -----------------------------------------------------------------------

# The result row of one encounter under one equipage, in order, with its dtype. A failed
# run's nmac / lowc / n_nmac_intruders are <NA> (not measured), never False.
ROW_COLUMNS: dict[str, str] = {
    "encounter_id": "string", "equipage": "string", "batch_index": "Int64", "seed": "Int64",
    "status": "string", "error": "string", "nmac": "boolean", "lowc": "boolean",
    "n_nmac_intruders": "Int64", "min_horizontal_m": "float64", "vertical_at_min_m": "float64",
    "t_min_s": "float64", "worst_intruder": "string", "path_length_m": "float64",
    "nominal_path_length_m": "float64", "path_ratio": "float64", "extra_path_m": "float64",
    "max_deviation_m": "float64", "time_lost_s": "float64", "mission_complete": "boolean",
    "planner_cycles": "Int64",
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


def commit_name(part: str) -> str:
    return part.removesuffix(".parquet") + ".json"


def part_files(run_dir: str | os.PathLike[str]) -> list[Path]:
    return sorted((Path(run_dir) / PARTS).glob("part-*.parquet"))


def track_files(run_dir: str | os.PathLike[str]) -> list[Path]:
    return sorted((Path(run_dir) / TRACKS).glob("part-*.parquet"))


@dataclass(frozen=True)
class Commit:
    """An object store's commit record of one part: the part counts once this exists.

    indices: the batch_index values it holds; rows: its row count; nmac: NMACs per equipage
    (the progress of a resumed batch, without reading the parts); writer: the lock token of
    the batch that wrote it; mtime: when the record was stored (s since the epoch)."""

    part: str
    indices: tuple[int, ...]
    rows: int
    nmac: dict[str, int]
    writer: str
    mtime: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return {"part": self.part, "indices": list(self.indices), "rows": self.rows,
                "nmac": dict(self.nmac), "writer": self.writer}  # fmt: skip


def _commit_of(loc: Location, name: str, raw: bytes, mtime: float) -> Commit:
    where = loc.child(COMMITS, name)
    try:
        value = json.loads(raw.decode("utf-8"))
        commit = Commit(str(value["part"]), tuple(int(i) for i in value["indices"]),
                        int(value["rows"]), {str(k): int(v) for k, v in value["nmac"].items()},
                        str(value["writer"]), mtime)  # fmt: skip
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise PartError(where, "commit record", f"unreadable: {exc!r}") from None
    if commit_name(commit.part) != name or not commit.indices:
        raise PartError(where, "part", f"names {commit.part!r}, not this record's part")
    return commit


def commits(where: Where) -> list[Commit]:
    """The commit records of an object store's run directory, by part name."""
    loc = Location.of(where)
    listed = {n: i for n, i in loc.listing(COMMITS).items() if n.startswith("part-")}
    if not listed:
        return []
    names = sorted(listed)
    raw = loc._call(COMMITS, loc.fs.cat, [loc.key(COMMITS, n) for n in names])
    out = []
    for name in names:
        modified: Any = listed[name].get("LastModified") or listed[name].get("mtime") or 0
        mtime = modified.timestamp() if hasattr(modified, "timestamp") else float(modified)
        out.append(_commit_of(loc, name, raw[loc.key(COMMITS, name)], mtime))
    return out


def valid_commits(where: Where) -> list[Commit]:
    """The commit records whose part exists. A record without its part is what a worker of a
    killed batch leaves when it commits after the next lock holder cleaned up: it counts not."""
    loc = Location.of(where)
    records = commits(loc)
    if not records:
        return []
    parts = loc.listing(PARTS)
    return [c for c in records if c.part in parts]


def committed(where: Where, part: str) -> bool:
    """Whether a part of this name is stored (on an object store: its commit record and the
    part exist)."""
    loc = Location.of(where)
    if loc.remote:
        return loc.exists(COMMITS, commit_name(part)) and loc.exists(PARTS, part)
    return (loc.local() / PARTS / part).exists()


def _nmac_by_equipage(rows: pd.DataFrame) -> dict[str, int]:
    if rows.empty or "nmac" not in rows:
        return {}
    flags = rows["nmac"].astype("boolean").fillna(False).astype(bool)
    return {str(k): int(v) for k, v in flags.groupby(rows["equipage"].astype(str)).sum().items()}


def _parquet_bytes(frame: pd.DataFrame) -> bytes:
    buffer = io.BytesIO()
    frame.to_parquet(buffer, index=False)
    return buffer.getvalue()


def write_part(
    run_dir: Where, indices: Iterable[int], rows: pd.DataFrame, tracks: pd.DataFrame,
    writer: str | None = None,
) -> str:  # fmt: skip
    """Store one chunk: its tracks, then its rows, then (object store) its commit record.

    writer: the lock token of the batch this is part of; when given, the part is committed
    only while that batch still holds the lock (`LockLost` otherwise: a process whose driver
    was killed and replaced commits nothing). Returns the part's name."""
    loc = Location.of(run_dir)
    idx = sorted(indices)
    name = part_name(idx)
    if committed(loc, name):
        raise RuntimeError(f"{loc.child(PARTS, name)} exists: encounters {idx[0]}..{idx[-1]} "
                           "stored twice")  # fmt: skip
    rows = normalize_rows(rows)
    if not loc.remote:
        root = loc.local()
        write_parquet(root / TRACKS / name, tracks)
        if writer is not None:
            check_holder(loc, writer)
        write_parquet(root / PARTS / name, rows)
        return name
    loc.write(_parquet_bytes(tracks), TRACKS, name)
    loc.write(_parquet_bytes(rows), PARTS, name)
    if writer is not None:
        check_holder(loc, writer)
    record = json_text(Commit(name, tuple(idx), len(rows), _nmac_by_equipage(rows),
                              writer or "").to_dict())  # fmt: skip
    try:
        loc.write(record, COMMITS, commit_name(name), create=True)
    except FileExistsError:
        # A record this writer did not make: one left without its part (above), or one that a
        # worker of a killed batch made just now for the part this holder wrote. Either way
        # the part is this writer's: its record replaces the other.
        other = _commit_of(loc, commit_name(name), loc.read(COMMITS, commit_name(name)), 0.0)
        if writer is None or other.writer == writer:
            raise RuntimeError(f"{loc.child(COMMITS, commit_name(name))} exists: encounters "
                               f"{idx[0]}..{idx[-1]} stored twice") from None  # fmt: skip
        loc.write(record, COMMITS, commit_name(name))
    return name


def _read(path: Path | str, loc: Location | None = None, **kwargs: Any) -> pd.DataFrame:
    shown = loc.child(*str(path).rsplit("/", 2)[-2:]) if loc is not None else str(path)
    try:
        if loc is not None:
            loc.fs.invalidate_cache(str(path))
            return pd.read_parquet(path, filesystem=loc.fs, **kwargs)
        return pd.read_parquet(path, **kwargs)
    except StoreUnreachable:
        raise
    except Exception as exc:  # pyarrow raises several types for a damaged file
        raise PartError(shown, "parquet", f"unreadable: {exc}") from None


def _refuse_duplicates(run_dir: Path | str, frames: Sequence[tuple[str, pd.DataFrame]]) -> None:
    """DuplicateRuns naming the first run two parts (or one part) hold twice."""
    for key in RUN_KEYS:
        keyed = [f[list(key)].assign(_part=p) for p, f in frames if set(key) <= set(f)]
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
            run_dir, ", ".join(key), f"{label} is stored twice (in {', '.join(where)})"
        )


def stored_parts(where: Where) -> list[str]:
    """The names of the stored parts (on an object store: the committed ones), sorted."""
    loc = Location.of(where)
    if loc.remote:
        return [c.part for c in valid_commits(loc)]
    return [p.name for p in part_files(loc.local())]


def _part_frame(loc: Location, folder: str, name: str, **kwargs: Any) -> pd.DataFrame:
    if loc.remote:
        return _read(loc.key(folder, name), loc, **kwargs)
    return _read(loc.local() / folder / name, **kwargs)


def read_parts(run_dir: Where, columns: Sequence[str] | None = None) -> pd.DataFrame:
    """Every stored row, normalized, sorted by (batch_index, equipage); refuses a run stored
    twice and a part without the columns every row has. columns: read only these (and the
    keys), for readers that need a few."""
    loc = Location.of(run_dir)
    wanted = None
    if columns is not None:
        wanted = list(dict.fromkeys([*REQUIRED_COLUMNS, "batch_index", *columns]))
    frames = []

    def read(name: str) -> pd.DataFrame:
        return _part_frame(loc, PARTS, name, columns=_present(loc, PARTS, name, wanted))

    names = stored_parts(loc)
    for name, frame in zip(names, _each(loc, read, names), strict=True):
        for col in REQUIRED_COLUMNS:
            if col not in frame:
                raise PartError(loc.child(PARTS, name), col, "column missing from the part")
        frames.append((name, frame))
    frames = [(p, f) for p, f in frames if not f.empty]
    if not frames:
        empty = empty_rows()
        return empty if wanted is None else empty[[c for c in empty if c in wanted]]
    _refuse_duplicates(loc.child(PARTS), frames)
    rows = normalize_rows(pd.concat([f for _, f in frames], ignore_index=True))
    if wanted is not None:
        rows = rows[[c for c in rows if c in wanted]]
    return rows.sort_values(SORT_KEYS, kind="stable").reset_index(drop=True)


def _present(loc: Location, folder: str, name: str, wanted: list[str] | None) -> list[str] | None:
    """Of the wanted columns, those the part has (all of them: None)."""
    if wanted is None:
        return None
    path: Any = loc.key(folder, name) if loc.remote else loc.local() / folder / name
    if loc.remote:
        loc.fs.invalidate_cache(path)
    try:
        names = pq.read_schema(path, filesystem=loc.fs).names
    except Exception as exc:  # noqa: BLE001 - pyarrow raises several types
        raise PartError(loc.child(folder, name), "parquet", f"unreadable: {exc}") from None
    return [c for c in wanted if c in names]


def _indices(part: Path) -> set[int]:
    try:
        col = pq.read_table(part, columns=["batch_index"]).column("batch_index")
    except Exception as exc:  # noqa: BLE001 - pyarrow raises several types
        raise PartError(part, "batch_index", f"unreadable: {exc}") from None
    return {int(i) for i in col.to_pylist()}


def stored_indices(run_dir: Where) -> set[int]:
    """batch_index values of every stored encounter (refuses one stored in two parts)."""
    loc = Location.of(run_dir)
    if loc.remote:
        held = [(c.part, set(c.indices)) for c in valid_commits(loc)]
    else:
        held = [(p.name, _indices(p)) for p in part_files(loc.local())]
    done: set[int] = set()
    for k, (name, here) in enumerate(held):
        again = here & done
        if again:
            index = min(again)
            earlier = next(p for p, i in held[:k] if index in i)
            raise DuplicateRuns(loc.child(PARTS), "batch_index",
                                f"encounter {index} is stored twice (in {earlier}, "
                                f"{name})")  # fmt: skip
        done |= here
    return done


def stored_nmac(run_dir: Where) -> dict[str, int]:
    """NMACs stored so far per equipage (an object store's from its commit records)."""
    loc = Location.of(run_dir)
    counts: dict[str, int] = {}
    if loc.remote:
        for c in valid_commits(loc):
            for eq, k in c.nmac.items():
                counts[eq] = counts.get(eq, 0) + k
        return counts
    return _nmac_by_equipage(read_parts(loc, columns=["nmac"]))


def last_commit_time(run_dir: Where) -> float | None:
    """When the last part was stored (s since the epoch), None when none is."""
    loc = Location.of(run_dir)
    if loc.remote:
        times = [c.mtime for c in valid_commits(loc)]
    else:
        times = [p.stat().st_mtime for p in part_files(loc.local())]
    return max(times) if times else None


READ_THREADS = 8  # parts of an object store read at once (each read waits on the network)


def _each(loc: Location, read: Any, names: list[str]) -> list[pd.DataFrame]:
    """read(name) of every part, in order; an object store's several at a time."""
    if not loc.remote or len(names) < 2:
        return [read(n) for n in names]
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(min(READ_THREADS, len(names))) as pool:
        return list(pool.map(read, names))


def _empty_tracks() -> pd.DataFrame:
    return pd.DataFrame({c: pd.Series(dtype=object) for c in TRACK_COLUMNS})


def _span(part: str) -> tuple[int, int] | None:
    """The first and last batch_index a part's name gives (part-I-J.parquet)."""
    pieces = part.removesuffix(".parquet").split("-")
    if len(pieces) != 3 or not (pieces[1].isdigit() and pieces[2].isdigit()):
        return None
    return int(pieces[1]), int(pieces[2])


def _may_hold(part: str, indices: Sequence[int] | None) -> bool:
    span = _span(part)
    return indices is None or span is None or any(span[0] <= i <= span[1] for i in indices)


def read_tracks(
    run_dir: Where, encounter_ids: Sequence[str] | None = None,
    indices: Iterable[int] | None = None,
) -> pd.DataFrame:  # fmt: skip
    """The stored 1 Hz tracks (of these encounters only, if given), long format, sorted.

    indices: the batch_index values of those encounters, when known: only the parts whose
    range (part-I-J) holds one of them are opened, not every part of the batch."""
    if encounter_ids is not None and not encounter_ids:
        return _empty_tracks()
    loc = Location.of(run_dir)
    wanted = None if indices is None else [int(i) for i in indices]
    frames = []

    def read(name: str) -> pd.DataFrame:
        if encounter_ids is None:
            return _part_frame(loc, TRACKS, name)
        if "encounter_id" not in (_present(loc, TRACKS, name, ["encounter_id"]) or ()):
            return _empty_tracks()  # a chunk of failures only has no tracks
        return _part_frame(loc, TRACKS, name, filters=[("encounter_id", "in",
                                                        list(encounter_ids))])  # fmt: skip

    frames = _each(loc, read, [n for n in stored_parts(loc) if _may_hold(n, wanted)])
    frames = [f for f in frames if not f.empty]
    if not frames:
        return _empty_tracks()
    tracks = pd.concat(frames, ignore_index=True)
    keys = [k for k in TRACK_SORT_KEYS if k in tracks]
    return tracks.sort_values(keys, kind="stable").reset_index(drop=True)


def clean(run_dir: Where) -> None:
    """Delete what an interrupted write leaves: temporary files, tracks without their part
    (object store: parts and tracks without their commit record). Only the lock holder may
    call it."""
    loc = Location.of(run_dir)
    if loc.remote:
        records = {c.part for c in commits(loc)}
        parts = set(loc.listing(PARTS))
        for name in sorted(records - parts):  # a record without its part
            loc.delete(COMMITS, commit_name(name))
        for kind in (PARTS, TRACKS):
            for name in loc.listing(kind):
                if name not in records or name not in parts:
                    loc.delete(kind, name)
        return
    root = loc.local()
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


def read_manifest(run_dir: Where) -> Manifest:
    """The directory's manifest; NotARunDir when it has none, ManifestError when it is bad."""
    loc = Location.of(run_dir)
    if loc.remote:
        try:
            text = loc.read(MANIFEST).decode("utf-8", errors="replace")
        except FileNotFoundError:
            raise NotARunDir(loc.url, MANIFEST, "not a run directory (no manifest.json)") from None
        shown = loc.child(MANIFEST)
    else:
        root = loc.local()
        if not root.is_dir():
            raise NotARunDir(root, "run directory", "does not exist or is not a directory")
        path = root / MANIFEST
        if not path.is_file():
            raise NotARunDir(root, MANIFEST, "not a run directory (no manifest.json)")
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise ManifestError(path, "json", f"unreadable: {exc}") from None
        shown = str(path)
    try:
        value = json.loads(text)
    except ValueError as exc:
        raise ManifestError(shown, "json", f"unreadable: {exc}") from None
    return Manifest.from_dict(value, shown)


def has_manifest(run_dir: Where) -> bool:
    loc = Location.of(run_dir)
    return loc.exists(MANIFEST) if loc.remote else (loc.local() / MANIFEST).exists()


def written_by(run_dir: Where) -> str | None:
    """The kind of command that wrote the directory, None when it holds no manifest."""
    if not has_manifest(run_dir):
        return None
    return read_manifest(run_dir).kind


def refuse_foreign(run_dir: Where, kind: str) -> None:
    """ForeignRunDir unless the directory is new to a `kind` command or written by one."""
    writer = written_by(run_dir)
    if writer is not None and writer != kind:
        raise ForeignRunDir(Location.of(run_dir).child(MANIFEST), writer, kind)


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
    token: str = ""  # this holder's, in the record: parts are committed under it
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
        me = _record(command)
        data = json_text(me).encode("utf-8")
        os.ftruncate(fd, 0)
        os.pwrite(fd, data, 0)
        os.fsync(fd)
        return cls(root, fd, stale, str(me["token"]))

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


def _record(command: str) -> dict[str, Any]:
    return {"pid": os.getpid(), "host": socket.gethostname(), "started_utc": utc_now(),
            "command": command, "token": secrets.token_hex(8), "renewed": time.time()}


HEARTBEAT_S = 15.0  # an object store's lock record is renewed this often while held
STALE_AFTER_S = 120.0  # and taken over when not renewed for this long (or its pid is gone)


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class ObjectLock:
    """An object store's lock: the record DIR/lock.json, created only if absent.

    What is guaranteed: on S3 (and stores with its conditional writes, If-None-Match) two
    writers cannot both create the record, so a second writer is refused naming the holder.
    A record is stale when its holder ran on this host and its pid is gone, or when it has not
    been renewed for STALE_AFTER_S (the holder renews it every HEARTBEAT_S); a stale record
    is overwritten and read back, and the writer that reads its own token back holds the lock.
    Two takers of one stale record within a second are not told apart on every store; a part
    is committed only while its writer's token is the record's (`check_holder`), so a batch
    whose lock was taken over commits nothing more. Without conditional writes (other fsspec
    stores) the create is a check, then a write.
    """

    def __init__(self, where: Location, record: dict[str, Any], stale: LockHolder | None):
        self.where, self.record, self.stale = where, record, stale
        self.token = str(record["token"])
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._renew, daemon=True)
        self._thread.start()

    @classmethod
    def acquire(cls, where: Location, command: str) -> ObjectLock:
        """Take the lock now, or RunDirLocked naming its holder (no waiting)."""
        me = _record(command)
        try:
            where.write(json_text(me), OBJECT_LOCK, create=True)
            return cls(where, me, None)
        except FileExistsError:
            pass
        current = _object_record(where)
        if current is not None and not _is_stale(current):
            raise RunDirLocked(where.url, _as_holder(current))
        where.write(json_text(me), OBJECT_LOCK)  # take it over, then make sure no one else did
        time.sleep(0.2)
        now = _object_record(where)
        if now is None or now.get("token") != me["token"]:
            raise RunDirLocked(where.url, _as_holder(now) if now else None)
        return cls(where, me, _as_holder(current) if current else None)

    def _renew(self) -> None:
        while not self._stop.wait(HEARTBEAT_S):
            try:
                now = _object_record(self.where)
                if now is None or now.get("token") != self.token:
                    return  # taken over: the record is another's now
                self.where.write(json_text({**self.record, "renewed": time.time()}), OBJECT_LOCK)
            except (StoreUnreachable, OSError):
                continue  # the next beat tries again

    def release(self) -> None:
        """Stop renewing and delete the record if it is still this holder's."""
        if self._stop.is_set():
            return
        self._stop.set()
        try:
            now = _object_record(self.where)
            if now is not None and now.get("token") == self.token:
                self.where.delete(OBJECT_LOCK)
        except (StoreUnreachable, OSError):
            pass  # left behind: stale once not renewed

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.release()


def _object_record(where: Location) -> dict[str, Any] | None:
    try:
        value = json.loads(where.read(OBJECT_LOCK).decode("utf-8"))
    except FileNotFoundError:
        return None
    except ValueError:
        return {}  # a damaged record: stale
    return value if isinstance(value, dict) else {}


def _as_holder(record: dict[str, Any]) -> LockHolder | None:
    try:
        return LockHolder(int(record["pid"]), str(record["host"]), str(record["started_utc"]),
                          str(record["command"]))  # fmt: skip
    except (KeyError, TypeError, ValueError):
        return None


def _is_stale(record: dict[str, Any]) -> bool:
    holder = _as_holder(record)
    if holder is None:
        return True
    if holder.host == socket.gethostname():
        return not _pid_alive(holder.pid)
    renewed = record.get("renewed")
    return not isinstance(renewed, int | float) or time.time() - renewed > STALE_AFTER_S


Lock = RunDirLock | ObjectLock


def holder_token(run_dir: Where) -> str | None:
    """The token of the lock's holder now (None: no one holds it)."""
    loc = Location.of(run_dir)
    if loc.remote:
        record = _object_record(loc)
    else:
        try:
            text = (loc.local() / LOCK).read_text(encoding="utf-8")
            record = json.loads(text) if text.strip() else None
        except (OSError, ValueError):
            record = None
    token = record.get("token") if isinstance(record, dict) else None
    return str(token) if token else None


def check_holder(run_dir: Where, token: str) -> None:
    """LockLost unless the batch holding the token still holds the directory's lock."""
    if holder_token(run_dir) != token:
        raise LockLost(Location.of(run_dir).url, "lock", "another process holds the run "
                       "directory now: this writer's batch was stopped and replaced")  # fmt: skip


def claim(run_dir: Where, kind: str, command: str) -> Lock:
    """The lock of a directory for a `kind` command: refuses a directory another kind of
    command wrote (before and again after locking) and one another process writes now."""
    loc = Location.of(run_dir)
    refuse_foreign(loc, kind)
    lock: Lock = (
        ObjectLock.acquire(loc, command) if loc.remote else RunDirLock.acquire(loc.local(), command)
    )
    try:
        refuse_foreign(loc, kind)
    except BaseException:
        lock.release()
        raise
    return lock
