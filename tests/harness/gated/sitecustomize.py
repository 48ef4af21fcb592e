"""A test gate in every Python process a gated command starts (this directory first on
PYTHONPATH; tests/harness/gate.py sets it up). With
WELLCLEAR_TEST_GATE="DIR:K[:RUN[:before[:hold]]]", the K-th part a process stores (into a run
directory whose name ends with RUN, when given) is followed (or, with "before", preceded) by
"reached <pid> <part>" written to the FIFO DIR/reached, and the process blocks until a line
arrives on DIR/go. The test then knows exactly how many parts are stored and that the batch
(and its lock) is alive. With "hold", the process blocks the same way before its (K+1)-th
part. Only the tests set the variable."""

from __future__ import annotations

import os
import select
import time

_SPEC = os.environ.get("WELLCLEAR_TEST_GATE")
WAIT_S = 900.0  # a forgotten gate lets go in the end: no process is left blocked for good


def _install(folder: str, k: int, run: str, before: bool, hold: bool = False) -> None:
    from typing import Any

    import reports.rundir.parts as parts

    stored = [0]
    write = parts.write_part

    def wait(name: str) -> None:
        # O_RDWR: the open never blocks, and no writer closing gives a false EOF (Linux).
        go = os.open(os.path.join(folder, "go"), os.O_RDWR)
        with open(os.path.join(folder, "reached"), "w") as reached:
            reached.write(f"reached {os.getpid()} {name}\n")
        deadline = time.monotonic() + WAIT_S
        while time.monotonic() < deadline and not select.select([go], [], [], 1.0)[0]:
            pass
        os.close(go)

    def gated(*args: Any, **kwargs: Any) -> str:
        where = args[0] if args else kwargs["run_dir"]
        if not str(getattr(where, "url", where)).rstrip("/").endswith(run):
            return write(*args, **kwargs)
        stored[0] += 1
        if (before and stored[0] == k) or (hold and stored[0] == k + 1):
            wait(parts.part_name(args[1] if len(args) > 1 else kwargs["indices"]))
        name = write(*args, **kwargs)
        if not before and stored[0] == k:
            wait(name)
        return name

    parts.write_part = gated  # before harness.batch.runner and the store import it


if _SPEC:
    _folder, _k, _run, _when, _hold = (_SPEC.split(":") + ["", "", ""])[:5]
    _install(_folder, int(_k), _run, _when == "before", _hold == "hold")
