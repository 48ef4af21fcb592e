"""One writer at a time: a local directory's flock (`RunDirLock`), an object store's lock
record (`ObjectLock`), and `claim`, which takes the right one for a command."""

from __future__ import annotations

import fcntl
import json
import os
import secrets
import socket
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any, Self

from reports.rundir.errors import (
    LockHolder,
    LockLost,
    RunDirLocked,
    RunDirUnwritable,
    StoreUnreachable,
)
from reports.rundir.files import LOCK, OBJECT_LOCK, Location, Where, json_text
from reports.rundir.manifest import refuse_foreign, utc_now


def _holder(fd: int) -> LockHolder | None:
    try:
        value = json.loads(os.pread(fd, 65536, 0).decode("utf-8"))
        return LockHolder(
            int(value["pid"]), str(value["host"]), str(value["started_utc"]), str(value["command"])
        )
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


STALE_AFTER_S = 120.0  # an object store's lock record is taken over when not renewed this long
STALE_ENV = "WELLCLEAR_LOCK_STALE_S"  # the holder's own staleness, if set (> 0 seconds)
BEATS = 8  # renewals a staleness: a holder renews every stale_after_s / BEATS
LEASE = 0.5  # and writes only while its record was renewed within LEASE * stale_after_s


def stale_after_s() -> float:
    """The staleness this process states in the lock records it writes."""
    try:
        value = float(os.environ.get(STALE_ENV, ""))
    except ValueError:
        return STALE_AFTER_S
    return value if value > 0 else STALE_AFTER_S


def _record(command: str) -> dict[str, Any]:
    return {
        "pid": os.getpid(),
        "host": socket.gethostname(),
        "started_utc": utc_now(),
        "command": command,
        "token": secrets.token_hex(8),
        "renewed": time.time(),
        "stale_after_s": stale_after_s(),
    }


def _stated(record: dict[str, Any]) -> float:
    """The staleness a record states (a record from before records stated it: the default)."""
    value = record.get("stale_after_s")
    return float(value) if isinstance(value, int | float) and value > 0 else STALE_AFTER_S


def _age(record: dict[str, Any]) -> float:
    renewed = record.get("renewed")
    return time.time() - renewed if isinstance(renewed, int | float) else float("inf")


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
    A record states its staleness S (`stale_after_s`: STALE_AFTER_S, or WELLCLEAR_LOCK_STALE_S
    of the holder's environment). It is stale when its holder ran on this host and its pid is
    gone, or when it has not been renewed for S, whatever the holder's state: one that hangs
    (stopped, swapped out, its renewals failing) loses the lock after S. A stale record is
    overwritten and read back, and the writer that reads its own token back holds the lock.

    The holder renews every S / BEATS, but never once LEASE * S passed since its last
    renewal: a holder that hung that long may be being taken over, and a renewal then could
    land after a taker's read. Its writers (`check_holder`, before every object of a part)
    write only while the record holds their token and was renewed within LEASE * S, so a
    holder that hung stops writing before anyone may take its lock, and after it wakes it
    writes nothing more. What no check can close: a writer stopped between its last check and
    the PUT it then sends. Two takers of one stale record within a second are not told apart
    on every store. Without conditional writes (other fsspec stores) the create is a check,
    then a write.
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
        if current is not None and current.get("token") == me["token"]:
            # The create reached the store, its answer was lost and the retry met it: ours.
            return cls(where, me, None)
        if current is not None and not _is_stale(current):
            raise RunDirLocked(where.url, _as_holder(current))
        where.write(json_text(me), OBJECT_LOCK)  # take it over, then make sure no one else did
        time.sleep(0.2)
        now = _object_record(where)
        if now is None or now.get("token") != me["token"]:
            raise RunDirLocked(where.url, _as_holder(now) if now else None)
        return cls(where, me, _as_holder(current) if current else None)

    def _renew(self) -> None:
        stale = _stated(self.record)
        last = time.monotonic()  # of the last renewal's start (the monotonic clock runs on
        while not self._stop.wait(stale / BEATS):  # while the process is stopped)
            if time.monotonic() - last > LEASE * stale:
                return  # lapsed: the writers stop (check_holder); a taker may be on its way
            try:
                started = time.monotonic()
                now = _object_record(self.where)
                if now is None or now.get("token") != self.token:
                    return  # taken over: the record is another's now
                self.where.write(json_text({**self.record, "renewed": time.time()}), OBJECT_LOCK)
                last = started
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
        return LockHolder(
            int(record["pid"]),
            str(record["host"]),
            str(record["started_utc"]),
            str(record["command"]),
        )
    except (KeyError, TypeError, ValueError):
        return None


def _is_stale(record: dict[str, Any]) -> bool:
    holder = _as_holder(record)
    if holder is None:
        return True
    if holder.host == socket.gethostname() and not _pid_alive(holder.pid):
        return True
    return _age(record) > _stated(record)


Lock = RunDirLock | ObjectLock


def _holder_record(loc: Location) -> dict[str, Any] | None:
    if loc.remote:
        return _object_record(loc)
    try:
        text = (loc.local() / LOCK).read_text(encoding="utf-8")
        value = json.loads(text) if text.strip() else None
    except (OSError, ValueError):
        return None
    return value if isinstance(value, dict) else None


def holder_token(run_dir: Where) -> str | None:
    """The token of the lock's holder now (None: no one holds it)."""
    record = _holder_record(Location.of(run_dir))
    token = record.get("token") if record is not None else None
    return str(token) if token else None


def check_holder(run_dir: Where, token: str) -> None:
    """LockLost unless the batch holding the token still holds the directory's lock (on an
    object store: and renewed it within LEASE of its staleness; see ObjectLock)."""
    loc = Location.of(run_dir)
    record = _holder_record(loc)
    if record is None or record.get("token") != token:
        raise LockLost(
            loc.url,
            "lock",
            "another process holds the run directory now: this "
            "writer's batch was stopped and replaced",
        )
    if loc.remote and _age(record) > LEASE * _stated(record):
        raise LockLost(
            loc.url,
            "lock",
            f"not renewed for {_age(record):.0f} s (its holder "
            f"hung or lost the store; another may take it over after "
            f"{_stated(record):.0f} s): this writer stores nothing more; a resume "
            "continues",
        )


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
