"""A gate for race tests that cannot race: a command run with `Gate.env()` stops right after
its K-th stored part (tests/harness/gated/sitecustomize.py) and says so; the test meets it
there, does what it must while the batch holds its lock with exactly K parts stored, and lets it
go on (or kills it). No sleep, no poll of the store: the test waits on the gate's FIFO."""

from __future__ import annotations

import os
import select
import subprocess
import time
from pathlib import Path

GATED = Path(__file__).resolve().parent / "gated"
REPO = Path(__file__).resolve().parents[2]


class Gate:
    def __init__(
        self, folder: Path, k: int, run: str = "", before: bool = False, hold: bool = False
    ) -> None:
        """Gates the k-th part a process stores (into a run directory named `run`, if given)
        once stored, or (before) before it is written. With `hold`, a process let go stops
        again before it writes its next part, until the next go: a kill timed after a go
        then always lands while the command still runs, however fast its flights."""
        folder.mkdir(parents=True, exist_ok=True)
        self.folder, self.k, self.run, self.before, self.hold = folder, k, run, before, hold
        for name in ("reached", "go"):
            os.mkfifo(folder / name)
        # Opened before the command starts, so the gated process's open never blocks.
        self._reached = os.open(folder / "reached", os.O_RDWR)

    def env(self, base: dict[str, str] | None = None) -> dict[str, str]:
        env = dict(os.environ if base is None else base)
        path = [str(GATED), str(REPO), *filter(None, [env.get("PYTHONPATH")])]
        env["PYTHONPATH"] = os.pathsep.join(path)
        when = "before" if self.before else "after"
        hold = ":hold" if self.hold else ""
        env["WELLCLEAR_TEST_GATE"] = f"{self.folder}:{self.k}:{self.run}:{when}{hold}"
        return env

    def reached(
        self, proc: subprocess.Popen[str] | subprocess.Popen[bytes], timeout_s: float = 600.0
    ) -> tuple[int, str]:
        """Waits until a process of the command stored its K-th part: (its pid, the part)."""
        deadline = time.monotonic() + timeout_s
        while not select.select([self._reached], [], [], 0.5)[0]:
            assert proc.poll() is None, "the command ended before it reached the gate"
            assert time.monotonic() < deadline, "the command did not reach the gate in time"
        line = os.read(self._reached, 4096).decode().split()
        assert line[0] == "reached", line
        return int(line[1]), line[2]

    def go(self) -> None:
        """Lets the gated process go on (it may be gone: then nothing is waiting)."""
        try:
            fd = os.open(self.folder / "go", os.O_WRONLY | os.O_NONBLOCK)
        except OSError:  # ENXIO: no reader left
            return
        os.write(fd, b"go\n")
        os.close(fd)

    def open_for_good(self) -> None:
        """Lets every gated process go on, now and later (a process started since, such as a
        Dask worker restarted by its nanny, passes its gate at once)."""
        if getattr(self, "_go", None) is None:
            self._go: int | None = os.open(self.folder / "go", os.O_RDWR)
            os.write(self._go, b"go\n")  # never read: it stays, and every select sees it

    def close(self) -> None:
        os.close(self._reached)
        if getattr(self, "_go", None) is not None:
            os.close(self._go)  # type: ignore[arg-type]
            self._go = None
