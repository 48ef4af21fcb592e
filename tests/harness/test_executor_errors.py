"""A Dask scheduler that does not answer: the library says so in its own terms, the CLI as one
line naming --scheduler."""

from __future__ import annotations

import pytest

from harness.batch.errors import SchedulerUnreachable
from harness.batch.executors import make_executor
from harness.cli.common import scheduler_error

pytestmark = pytest.mark.slow  # waits out the Dask client's 15 s connect timeout (the slow tier)

NOBODY = "tcp://127.0.0.1:9"  # the discard port: nothing listens there


def test_an_unreachable_scheduler_is_a_typed_error() -> None:
    with pytest.raises(SchedulerUnreachable) as err:
        make_executor(scheduler=NOBODY)
    assert err.value.address == NOBODY and err.value.reason
    assert "--" not in str(err.value)  # the library names no flag
    line = str(scheduler_error(err.value))
    assert line.startswith(f"{NOBODY}: --scheduler: cannot connect: ")
    assert len(line.splitlines()) == 1
