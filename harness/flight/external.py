"""An equipage whose logic runs in another process: JSON lines over its stdin and stdout.

The protocol (docs/external-protocol.md) is request/answer in lock step, one JSON object a
line each way: ``hello`` when the process starts, ``reset`` before each encounter's first
update, ``update`` at each surveillance update, answered by a ``decision``: the same
`planner.Decision` a Python planner gives. The harness ends the process by closing its
stdin (the process reads EOF and exits).

One process serves the planners of one equipage in a worker process, one encounter at a
time: a planner takes an idle process (or starts one) at its first update and gives it back
when it is garbage collected, so a batch worker flying one encounter after another starts it
once. A crash, a hang, malformed output, a wrong schema or an answer later than the timeout
raises `ExternalPlannerError` (the loop makes it a ``planner_error`` row) naming the problem
and the last lines of the command's stderr; the process is killed then (its whole process
group), and the next encounter starts a new one. The process is also ended when the worker
exits (atexit), and on Linux killed by the kernel when the worker dies without exiting
(PR_SET_PDEATHSIG: a worker stopped by SIGTERM or SIGKILL runs no atexit).
"""

from __future__ import annotations

import atexit
import ctypes
import json
import math
import os
import select
import shlex
import signal
import subprocess
import sys
import tempfile
import time
import weakref
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import IO, TYPE_CHECKING, Any

from harness.flight.errors import FlightConfigError
from harness.flight.external_messages import Failed as _Failed
from harness.flight.external_messages import decision as _decision
from harness.flight.external_messages import is_number as _is_number
from harness.flight.external_messages import update_message as _update_message
from harness.flight.surveillance import Observation
from planner import Decision
from planner.avoidance import OwnshipMotion, Vec3

if TYPE_CHECKING:
    from harness.flight.config import LoopConfig

__all__ = [
    "PROTOCOL_VERSION",
    "ExternalPlanner",
    "ExternalPlannerError",
    "ExternalSettings",
    "build_external",
    "close_all",
]

PROTOCOL_VERSION = 1
MAX_LINE_BYTES = 1 << 20  # an answer line longer than this is malformed
STDERR_TAIL_BYTES = 1 << 16  # how much of stderr's end is read for its last lines
STDERR_KEEP_BYTES = 1 << 20  # stderr is emptied at a reset once it is this long
CLOSE_GRACE_S = 1.0  # after EOF on its stdin, how long a process has to exit
KILL_WAIT_S = 5.0  # how long a SIGKILLed process is waited for
_LINE_CHARS = 300  # each stderr line quoted is cut to this many characters


class ExternalPlannerError(RuntimeError):
    """The external planner failed: ``problem`` says how, ``stderr_tail`` holds the last
    lines of its stderr; the message names the equipage, the problem, the command and the
    tail."""

    def __init__(
        self, name: str, command: Sequence[str], problem: str, stderr_tail: Sequence[str]
    ) -> None:
        self.name = name
        self.problem = problem
        self.stderr_tail = tuple(stderr_tail)
        n = len(self.stderr_tail)
        tail = (
            f"stderr's last {n} line{'s' if n > 1 else ''}: " + " | ".join(self.stderr_tail)
            if n
            else "stderr: empty"
        )
        super().__init__(
            f"external planner {name!r}: {problem} (command: {shlex.join(command)}); {tail}"
        )


@dataclass(frozen=True)
class ExternalSettings:
    """An external-process equipage. Seconds and metres.

    command: the program and its arguments (run without a shell).
    timeout_s: each update must be answered within this (wall clock, from the request's
        first byte written to the answer's last read).
    startup_timeout_s: the ``hello`` and each ``reset`` must be answered within this (the
        process may load a runtime, a JVM, a model, at its start).
    sensor_range_m: how far the loop's surveillance reaches for this equipage; None: the
        local-level planner's (LoopConfig.planner.sensor_range_m).
    cwd: the process's working directory (None: the worker's).
    options: (key, value) pairs sent as the ``options`` object of ``hello`` and ``reset``,
        for the logic's own settings; values must be JSON (str, number, bool, lists, tables).
    stderr_lines: how many of stderr's last lines an error quotes.
    """

    command: tuple[str, ...]
    timeout_s: float = 1.0
    startup_timeout_s: float = 10.0
    sensor_range_m: float | None = None
    cwd: str | None = None
    options: tuple[tuple[str, Any], ...] = ()
    stderr_lines: int = 5

    def __post_init__(self) -> None:
        cmd = self.command
        if not (isinstance(cmd, tuple) and cmd and all(isinstance(a, str) for a in cmd) and cmd[0]):
            raise FlightConfigError("command", f"must be a non-empty list of strings, got {cmd!r}")
        for name in ("timeout_s", "startup_timeout_s"):
            value = getattr(self, name)
            if not (_is_number(value) and math.isfinite(value) and value > 0):
                raise FlightConfigError(name, f"must be a positive number, got {value!r}")
        r = self.sensor_range_m
        if r is not None and not (_is_number(r) and math.isfinite(r) and r > 0):
            raise FlightConfigError("sensor_range_m", f"must be a positive number, got {r!r}")
        if self.cwd is not None and not isinstance(self.cwd, str):
            raise FlightConfigError("cwd", f"must be a path, got {self.cwd!r}")
        if not (
            isinstance(self.stderr_lines, int)
            and not isinstance(self.stderr_lines, bool)
            and self.stderr_lines >= 0
        ):
            raise FlightConfigError(
                "stderr_lines", f"must be an integer >= 0, got {self.stderr_lines!r}"
            )
        try:
            keys = [k for k, _ in self.options]
            json.dumps(dict(self.options), allow_nan=False)
        except (TypeError, ValueError) as exc:
            raise FlightConfigError(
                "options", f"must be (key, value) pairs of JSON values: {exc}"
            ) from exc
        if not all(isinstance(k, str) for k in keys) or len(set(keys)) != len(keys):
            raise FlightConfigError("options", f"keys must be distinct strings, got {keys!r}")

    @classmethod
    def from_table(cls, table: Mapping[str, Any]) -> ExternalSettings:
        """The settings of a ``[equipage.NAME]`` table: ``command`` (a list of strings) and
        any of the other fields; ``options`` a table. An unknown key raises
        FlightConfigError naming it."""
        known = {
            "command",
            "timeout_s",
            "startup_timeout_s",
            "sensor_range_m",
            "cwd",
            "options",
            "stderr_lines",
        }
        for key in table:
            if key not in known:
                raise FlightConfigError(
                    str(key),
                    f"is not a setting of an external equipage (those are {sorted(known)})",
                )
        if "command" not in table:
            raise FlightConfigError("command", "is missing")
        kwargs = dict(table)
        command = kwargs.pop("command")
        if not isinstance(command, (list, tuple)):
            raise FlightConfigError("command", f"must be a list of strings, got {command!r}")
        options = kwargs.pop("options", {})
        if not isinstance(options, Mapping):
            raise FlightConfigError("options", f"must be a table, got {options!r}")
        return cls(tuple(command), options=tuple(options.items()), **kwargs)

    def options_dict(self) -> dict[str, Any]:
        return dict(self.options)


def configure(
    defaults: object, table: Mapping[str, Any], source: str, prefix: str
) -> ExternalSettings:
    """An ``[equipage.NAME]`` table with a ``command`` as settings (the registry's configure):
    a bad key or value is an InputError naming the file and prefix.key."""
    from encounters.errors import InputError

    try:
        return ExternalSettings.from_table(table)
    except FlightConfigError as exc:
        raise InputError(source, f"{prefix}.{exc.field}", exc.problem) from None
    except (TypeError, ValueError) as exc:
        raise InputError(source, prefix, str(exc)) from None


def build_external(name: str, settings: ExternalSettings, loop: LoopConfig) -> ExternalPlanner:
    """The planner of the external equipage `name`, flown with `loop` (one per encounter, as
    the loop builds its planners; the process behind it is shared, see the module doc)."""
    return ExternalPlanner(name, settings, loop)


def _settings_message(
    name: str, settings: ExternalSettings, loop: LoopConfig, sensor_range_m: float
) -> dict[str, Any]:
    """The loop's settings a planner may need (the ``settings`` object of hello and reset)."""
    from encounters.types import NMAC_VOLUME, WELL_CLEAR_VOLUME

    aircraft = loop.aircraft
    if aircraft is None:
        from aircraft.data import load_aircraft

        aircraft = load_aircraft()
    surveillance = asdict(loop.surveillance)
    if surveillance["range_m"] is None:
        surveillance["range_m"] = sensor_range_m
    return {
        "equipage": name,
        "aircraft": {
            "name": aircraft.name,
            "source": aircraft.source,
            "limits": asdict(aircraft.limits),
        },
        "nmac": {"horizontal_m": NMAC_VOLUME.horizontal_m, "vertical_m": NMAC_VOLUME.vertical_m},
        "well_clear": {
            "horizontal_m": WELL_CLEAR_VOLUME.horizontal_m,
            "vertical_m": WELL_CLEAR_VOLUME.vertical_m,
        },
        "surveillance": surveillance,
        "guidance_rate_hz": loop.guidance_rate_hz,
        "options": settings.options_dict(),
    }


def _pdeathsig() -> Callable[[], None] | None:
    """On Linux, a pre-exec hook: the kernel sends SIGKILL to the child when the thread
    that started it ends (the worker died); it exits at once if that already happened."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        prctl = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None
    parent = os.getpid()
    pr_set_pdeathsig = 1

    def hook() -> None:
        prctl(pr_set_pdeathsig, int(signal.SIGKILL))
        if os.getppid() != parent:
            os._exit(1)

    return hook


class _Process:
    """One running command: writes requests, reads answers, each within a deadline."""

    def __init__(self, name: str, settings: ExternalSettings) -> None:
        self.name = name
        self.settings = settings
        self.owner = os.getpid()
        self.seq = 0
        self.info: dict[str, Any] = {}
        self._buffer = bytearray()
        self.stderr: IO[bytes] = tempfile.TemporaryFile()
        try:
            self.popen = subprocess.Popen(
                list(settings.command),
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=self.stderr,
                cwd=settings.cwd,
                bufsize=0,
                start_new_session=True,
                preexec_fn=_pdeathsig(),  # a prctl call before exec: no lock taken
            )
        except OSError as exc:
            self.stderr.close()
            raise ExternalPlannerError(
                name, settings.command, f"cannot start the command: {exc}", ()
            ) from exc
        assert self.popen.stdin is not None and self.popen.stdout is not None
        self._in = self.popen.stdin.fileno()
        self._out = self.popen.stdout.fileno()
        os.set_blocking(self._in, False)
        os.set_blocking(self._out, False)
        _LIVE.append(self)

    @property
    def pid(self) -> int:
        return self.popen.pid

    def alive(self) -> bool:
        return self.owner == os.getpid() and self._status() is None

    def _status(self) -> int | None:
        """The exit status (negative: the signal), None while it runs, without reaping it:
        a zombie keeps its pid, and so its process group's id, from being reused before
        `kill` has signalled the group."""
        if self.popen.returncode is not None:
            return self.popen.returncode
        try:
            info = os.waitid(os.P_PID, self.pid, os.WEXITED | os.WNOHANG | os.WNOWAIT)
        except ChildProcessError:  # reaped elsewhere
            return self.popen.poll()
        if info is None or info.si_pid == 0:
            return None
        killed = info.si_code in (os.CLD_KILLED, os.CLD_DUMPED)
        return -info.si_status if killed else info.si_status

    def _wait_status(self, timeout_s: float) -> int | None:
        deadline = time.monotonic() + timeout_s
        while (code := self._status()) is None and time.monotonic() < deadline:
            time.sleep(0.005)
        return code

    def call(self, message: dict[str, Any], timeout_s: float, what: str) -> dict[str, Any]:
        """Send `message` (its seq set) and read the one answer, within timeout_s; `what`
        names the request in errors."""
        self.seq += 1
        message["seq"] = self.seq
        deadline = time.monotonic() + timeout_s
        try:
            data = (json.dumps(message, allow_nan=False) + "\n").encode()
        except ValueError as exc:  # a non-finite number in what the loop handed
            raise _Failed(f"{what} cannot be sent: {exc}") from exc
        self._write(data, deadline, what, timeout_s)
        line = self._read_line(deadline, what, timeout_s)
        try:
            answer = json.loads(line)
        except (ValueError, UnicodeDecodeError):
            raise _Failed(
                f"malformed output: the answer to {what} is not a JSON line: {_quote(line)}"
            ) from None
        if not isinstance(answer, dict):
            raise _Failed(
                f"wrong schema: the answer to {what} is a JSON "
                f"{type(answer).__name__}, not an object: {_quote(line)}"
            )
        want = "decision" if message["type"] == "update" else message["type"]
        seq = answer.get("seq")
        if answer.get("type") != want or type(seq) is not int or seq != self.seq:
            raise _Failed(
                f"wrong schema: the answer to {what} must have type {want!r} and "
                f"seq {self.seq}, got type {answer.get('type')!r} and seq "
                f"{seq!r}"
            )
        return answer

    def _write(self, data: bytes, deadline: float, what: str, timeout_s: float) -> None:
        view = memoryview(data)
        poller = select.poll()
        poller.register(self._in, select.POLLOUT)
        while view:
            try:
                n = os.write(self._in, view)
                view = view[n:]
                continue
            except BlockingIOError:
                pass
            except (BrokenPipeError, OSError):
                raise _Failed(f"{self._ended()} before reading {what}") from None
            if not poller.poll(_left_ms(deadline)) and time.monotonic() >= deadline:
                raise _Failed(f"timeout: {what} not read within {timeout_s:g} s")

    def _read_line(self, deadline: float, what: str, timeout_s: float) -> bytes:
        buf = self._buffer
        poller = select.poll()
        poller.register(self._out, select.POLLIN)
        while True:
            end = buf.find(b"\n")
            if end >= 0:
                line = bytes(buf[:end])
                del buf[: end + 1]
                return line
            if len(buf) > MAX_LINE_BYTES:
                raise _Failed(
                    f"malformed output: the answer to {what} runs past "
                    f"{MAX_LINE_BYTES} bytes without a newline"
                )
            if time.monotonic() >= deadline:
                raise _Failed(f"timeout: no answer to {what} within {timeout_s:g} s")
            poller.poll(_left_ms(deadline))
            try:
                chunk = os.read(self._out, 1 << 16)
            except BlockingIOError:
                continue
            if not chunk:
                partial = f" (after {_quote(bytes(buf))})" if buf else ""
                raise _Failed(f"{self._ended()} before answering {what}{partial}")
            buf += chunk

    def _ended(self) -> str:
        code = self._wait_status(0.5)
        if code is None:
            return "closed its stdout"
        if code < 0:
            return f"crashed: killed by signal {signal.Signals(-code).name}"
        return f"crashed: exited with status {code}"

    def stderr_tail(self, n: int) -> list[str]:
        if n == 0 or self.stderr.closed:
            return []
        f = self.stderr
        size = f.seek(0, os.SEEK_END)
        f.seek(max(0, size - STDERR_TAIL_BYTES))
        text = f.read().decode("utf-8", errors="replace")
        f.seek(0, os.SEEK_END)
        lines = [ln.rstrip() for ln in text.splitlines() if ln.strip()]
        return [ln[:_LINE_CHARS] for ln in lines[-n:]]

    def trim_stderr(self) -> None:
        """Empty stderr once it is long (the file's offset is shared with the process)."""
        if not self.stderr.closed and self.stderr.seek(0, os.SEEK_END) > STDERR_KEEP_BYTES:
            self.stderr.truncate(0)
            self.stderr.seek(0)

    def kill(self, stderr_lines: int = 0) -> list[str]:
        """Kill the process group now, reap it and give stderr's last lines (read once
        the process has written all it will)."""
        if self.owner != os.getpid():
            return []
        # The group, even when its leader has exited (what it started may still run); its
        # id is still ours while the leader is not reaped (_status never reaps).
        if self.popen.returncode is None:
            try:
                os.killpg(self.popen.pid, signal.SIGKILL)
            except OSError:
                try:
                    self.popen.kill()
                except OSError:
                    pass
        try:
            self.popen.wait(KILL_WAIT_S)
        except subprocess.TimeoutExpired:  # unkillable (not ours to signal): not waited on
            pass
        tail = self.stderr_tail(stderr_lines)
        self._release_files()
        return tail

    def close(self, grace_s: float = CLOSE_GRACE_S) -> None:
        """EOF on its stdin; killed if it has not exited after grace_s."""
        if self.owner != os.getpid():
            return
        try:
            assert self.popen.stdin is not None
            self.popen.stdin.close()
        except OSError:
            pass
        self._wait_status(grace_s)
        self.kill()

    def _release_files(self) -> None:
        for f in (self.popen.stdin, self.popen.stdout):
            if f is not None:
                try:
                    f.close()
                except OSError:
                    pass
        self.stderr.close()
        if self in _LIVE:
            _LIVE.remove(self)


def _left_ms(deadline: float) -> int:
    return max(0, math.ceil((deadline - time.monotonic()) * 1000.0))


def _quote(data: bytes) -> str:
    text = data.decode("utf-8", errors="replace")
    return repr(text[:120] + ("..." if len(text) > 120 else ""))


# This worker's processes (all of them, and the idle ones by equipage key).
_LIVE: list[_Process] = []
_IDLE: dict[str, list[_Process]] = {}


def _key(name: str, settings: ExternalSettings) -> str:
    return json.dumps([name, list(settings.command), settings.cwd])


def _acquire(key: str, start: Callable[[], _Process]) -> _Process:
    idle = _IDLE.get(key, [])
    while idle:
        proc = idle.pop()
        if proc.alive():
            return proc
        proc.kill()
    return start()


def _release(key: str, proc: _Process) -> None:
    if proc.alive():
        _IDLE.setdefault(key, []).append(proc)


def close_all() -> None:
    """End every external process this worker started (EOF, then SIGKILL after a grace)."""
    for proc in list(_LIVE):
        if proc.owner == os.getpid():
            try:
                assert proc.popen.stdin is not None
                proc.popen.stdin.close()
            except OSError:
                pass
    deadline = time.monotonic() + CLOSE_GRACE_S
    for proc in list(_LIVE):
        proc.close(max(0.0, deadline - time.monotonic()))
    _LIVE.clear()
    _IDLE.clear()


def _forget_inherited() -> None:
    """In a forked child: the parent's processes are not ours; close our copies of their
    pipes (so they still read EOF when the parent goes) and forget them."""
    for proc in _LIVE:
        for f in (proc.popen.stdin, proc.popen.stdout, proc.stderr):
            try:
                if f is not None:
                    f.close()
            except OSError:
                pass
    _LIVE.clear()
    _IDLE.clear()


atexit.register(close_all)
os.register_at_fork(after_in_child=_forget_inherited)


class ExternalPlanner:
    """A `harness.flight.planners.Planner` whose logic answers over JSON lines (the module
    doc, docs/external-protocol.md). `last_round_trip_s` is the wall time of the last
    update's request and answer."""

    def __init__(self, name: str, settings: ExternalSettings, loop: LoopConfig) -> None:
        if not isinstance(name, str) or not name:
            raise FlightConfigError("equipage", f"must be a non-empty name, got {name!r}")
        self.name = name
        self.settings = settings
        self.sensor_range_m = (
            settings.sensor_range_m
            if settings.sensor_range_m is not None
            else loop.planner.sensor_range_m
        )
        self._message = _settings_message(name, settings, loop, self.sensor_range_m)
        self._key = _key(name, settings)
        self._proc: _Process | None = None
        self._finalizer: weakref.finalize[Any, Any] | None = None
        self._last_time_s = -math.inf
        self._updates = 0  # since the last reset
        self.last_round_trip_s = math.nan

    def __getstate__(self) -> dict[str, Any]:
        """Pickled (sent to a worker) without its process: the copy starts or takes one of
        its worker's."""
        state = dict(self.__dict__)
        state.update(_proc=None, _finalizer=None, _last_time_s=-math.inf, _updates=0)
        return state

    @property
    def pid(self) -> int | None:
        """The process this planner is flying with (None before its first update)."""
        return self._proc.pid if self._proc is not None else None

    def update(
        self,
        time_s: float,
        ownship: OwnshipMotion,
        tracks: Sequence[Observation],
        w_s: Vec3,
        w_f: Vec3,
    ) -> Decision:
        proc = self._proc
        try:
            if proc is None or not proc.alive() or time_s <= self._last_time_s:
                proc = self._reset()
            self._last_time_s = time_s
            self._updates += 1
            what = f"update {self._updates} (t = {time_s:g} s)"
            request = _update_message(time_s, ownship, tracks, w_s, w_f)
            start = time.perf_counter()
            answer = proc.call(request, self.settings.timeout_s, what)
            self.last_round_trip_s = time.perf_counter() - start
            return _decision(answer, what, self.last_round_trip_s)
        except _Failed as exc:
            raise self._fail(str(exc)) from None

    def _reset(self) -> _Process:
        """A process to fly a new encounter with: ours (a time gone back: the encounter
        changed), an idle one, or a new one (hello); then a reset."""
        proc = self._proc
        if proc is None or not proc.alive():
            self._drop()
            proc = _acquire(self._key, self._start)
            self._proc = proc
            self._finalizer = weakref.finalize(self, _release, self._key, proc)
        proc.trim_stderr()
        proc.call(
            {"type": "reset", "settings": self._message},
            self.settings.startup_timeout_s,
            "the reset",
        )
        self._updates = 0
        return proc

    def _start(self) -> _Process:
        proc = _Process(self.name, self.settings)
        self._proc = proc
        answer = proc.call(
            {
                "type": "hello",
                "protocol": PROTOCOL_VERSION,
                "equipage": self.name,
                "settings": self._message,
            },
            self.settings.startup_timeout_s,
            "the hello",
        )
        if answer.get("protocol") != PROTOCOL_VERSION:
            raise _Failed(
                f"wrong schema: the hello answer speaks protocol "
                f"{answer.get('protocol')!r}, the harness {PROTOCOL_VERSION}"
            )
        proc.info = answer
        return proc

    def _drop(self) -> None:
        if self._finalizer is not None:
            self._finalizer.detach()
            self._finalizer = None
        self._proc = None

    def _fail(self, problem: str) -> ExternalPlannerError:
        proc = self._proc
        tail: list[str] = []
        if proc is not None:
            tail = proc.kill(self.settings.stderr_lines)
        self._drop()
        self._last_time_s = -math.inf
        return ExternalPlannerError(self.name, self.settings.command, problem, tail)
