"""The run directory's files: their names, the one atomic writer, and where the directory
lives (`Location`: a local folder, or a prefix of an fsspec filesystem such as s3://).

Every file the project writes whole goes through `write_atomic` (locally) or `store_file` /
`store_lines` (either kind of location): readers see the old file or the whole new one.
"""

from __future__ import annotations

import errno
import io
import json
import os
import secrets
import shutil
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from reports.rundir.errors import StoreFull, StoreUnreachable, StoreURLError

if TYPE_CHECKING:
    import pandas as pd

MANIFEST = "manifest.json"
PARTS = "parts"
TRACKS = "tracks"
LOCK = ".lock"
COMMITS = "commits"
OBJECT_LOCK = "lock.json"
TMP_PREFIX = ".tmp-"

# ---- the one file writer -------------------------------------------------------------------


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_atomic(
    path: str | os.PathLike[str], data: bytes | str | Iterable[str], replace: bool = True
) -> Path:
    """Write data (str as UTF-8; an iterable of str piece by piece, never held whole) to path:
    readers see the old file or the whole new one.

    A temporary file beside it (created 0666 less the umask, like any new file), fsync,
    os.replace, fsync of the folder. On any error the temporary file is removed. With
    replace=False the temporary file is linked to path instead, which fails (FileExistsError)
    when path exists, even when another process creates it meanwhile.
    """
    target = Path(path)
    chunks: Iterable[bytes | str] = [data] if isinstance(data, bytes | str) else data
    tmp = target.with_name(f"{TMP_PREFIX}{target.name}-{os.getpid()}-{secrets.token_hex(4)}")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    try:
        with os.fdopen(fd, "wb") as fh:
            for chunk in chunks:
                fh.write(chunk.encode("utf-8") if isinstance(chunk, str) else chunk)
            fh.flush()
            os.fsync(fh.fileno())
        if replace:
            os.replace(tmp, target)
        else:
            os.link(tmp, target)
            tmp.unlink()
    except BaseException as exc:
        tmp.unlink(missing_ok=True)
        if isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT):
            raise _full(target, exc) from None
        raise
    _fsync_dir(target.parent)
    return target


def _full(target: Path, exc: OSError) -> StoreFull:
    """The one line of a full disk: the file not written, and the space left beside it."""
    try:
        free = f"{shutil.disk_usage(target.parent).free:,} bytes free"
    except OSError:
        free = "free space unknown"
    return StoreFull(
        target,
        "disk",
        f"{os.strerror(exc.errno or errno.ENOSPC).lower()} "
        f"({free} on the file system of {target.parent}); the parts stored are whole: "
        "free some space",
    )


def json_text(value: Any) -> str:
    return json.dumps(value, indent=2, allow_nan=False) + "\n"


def write_json(path: str | os.PathLike[str], value: Any) -> Path:
    return write_atomic(path, json_text(value))


def parquet_bytes(frame: pd.DataFrame) -> bytes:
    buffer = io.BytesIO()
    frame.to_parquet(buffer, index=False)
    return buffer.getvalue()


def write_parquet(path: str | os.PathLike[str], frame: pd.DataFrame) -> Path:
    return write_atomic(path, parquet_bytes(frame))


# ---- where a run directory lives -----------------------------------------------------------

LOCAL_PROTOCOLS = ("file", "local")
# An object store's transient faults (503 SlowDown, 500, a reset connection, a timeout) are
# retried by botocore's "standard" mode alone (s3fs's own loop off, so that the bound is one
# number): at most S3_ATTEMPTS attempts a request, waiting a random 0..2^k s (at most 20 s)
# before retry k. A fault that outlasts them stops the batch (StoreUnreachable).
S3_ATTEMPTS = 5
_S3 = {"config_kwargs": {"retries": {"mode": "standard", "total_max_attempts": S3_ATTEMPTS}}}
STORE_OPTIONS: dict[str, dict[str, Any]] = {"s3": _S3, "s3a": _S3}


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
            raise StoreURLError(
                shown,
                "url",
                "holds credentials: give them in the environment "
                "(for s3://: AWS_ACCESS_KEY_ID, AWS_SECRET_ACCESS_KEY), never in "
                "the URL",
            )
        if not protocol.isidentifier() or not netloc:
            raise StoreURLError(where, "url", "expected PROTOCOL://BUCKET/PREFIX or a path")
        try:
            import fsspec

            fs, root = fsspec.core.url_to_fs(where, **STORE_OPTIONS.get(protocol, {}))
            if protocol in STORE_OPTIONS:
                fs.retries = 1  # s3fs's own retry loop (a class attribute): once, no retry
        except ImportError as exc:
            raise StoreURLError(
                where, "url", f"protocol {protocol!r} needs a package that is not installed ({exc})"
            ) from None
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


def store_lines(where: Where, name: str, chunks: Iterable[str]) -> str:
    """Write a file of the run directory from its pieces, never holding it whole: locally by
    `write_atomic`, on an object store one upload, which appears whole when it ends. Its path
    or URL."""
    loc = Location.of(where)
    if not loc.remote:
        return str(write_atomic(loc.local() / name, chunks))
    with loc._call(name, loc.fs.open, loc.key(name), "wb") as fh:
        for chunk in chunks:
            fh.write(chunk.encode("utf-8"))
    return loc.child(name)
