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
