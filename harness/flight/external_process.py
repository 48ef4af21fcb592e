"""The processes behind external equipages (harness.flight.external): each started in a
session of its own, fed requests and read within a deadline, its stderr kept in a file whose
last lines an error quotes, and killed (its whole process group) on a failure.

A worker keeps its idle processes by equipage key, so one encounter after another reuses
one; every process is ended when the worker exits (atexit) and, on Linux, killed by the
kernel when the worker dies without exiting (PR_SET_PDEATHSIG).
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
from collections.abc import Callable, Sequence
from typing import IO, TYPE_CHECKING, Any

from harness.flight.external_messages import Failed as _Failed

if TYPE_CHECKING:
    from harness.flight.external_settings import ExternalSettings

__all__ = ["ExternalPlannerError", "Process", "acquire", "close_all", "pool_key", "release"]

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


class Process:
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
_LIVE: list[Process] = []
_IDLE: dict[str, list[Process]] = {}


def pool_key(name: str, settings: ExternalSettings) -> str:
    return json.dumps([name, list(settings.command), settings.cwd])


def acquire(key: str, start: Callable[[], Process]) -> Process:
    idle = _IDLE.get(key, [])
    while idle:
        proc = idle.pop()
        if proc.alive():
            return proc
        proc.kill()
    return start()


def release(key: str, proc: Process) -> None:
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
