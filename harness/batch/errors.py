"""What can go wrong with an executor, in the terms of the batch (a run directory's errors:
`reports.rundir.errors`).

Library code raises these; the CLI words them as one line (naming its options) and exits 2.
"""

from __future__ import annotations


class ExecutorError(Exception):
    """The executor cannot be started or reached."""


class SchedulerUnreachable(ExecutorError):
    """No Dask scheduler answers at the address."""

    def __init__(self, address: str, reason: str) -> None:
        self.address = address
        self.reason = reason
        super().__init__(f"{address}: cannot connect: {reason}")


class Terminated(KeyboardInterrupt):
    """SIGTERM (a cluster's preemption, `kill`, `timeout`): the batch stops as Ctrl-C stops
    it, at a safe point, keeping what is stored. A KeyboardInterrupt, so that every cleanup
    Ctrl-C runs runs for it too."""

    exit_code = 143  # 128 + SIGTERM, as a shell reports a process SIGTERM ended
    word = "terminated (SIGTERM)"


def interrupted_words(exc: KeyboardInterrupt) -> tuple[str, int]:
    """What a command says, and exits with, when stopped by Ctrl-C or SIGTERM."""
    if isinstance(exc, Terminated):
        return exc.word, exc.exit_code
    return "interrupted", 130
