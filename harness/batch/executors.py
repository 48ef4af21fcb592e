"""Where a batch's chunks run: a local process pool (the default) or a Dask cluster.

Each executor is a context manager with ``map_chunks(fn, spec, chunks)`` yielding results in
completion order; the rows do not depend on which one ran them, nor on the worker count. On
KeyboardInterrupt (or any error) pending chunks are cancelled and the workers stopped.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import signal
import threading
import time
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from types import FrameType, TracebackType
from typing import TYPE_CHECKING, Any, Protocol, Self, TypeVar

from harness.batch.errors import SchedulerUnreachable, Terminated

if TYPE_CHECKING:
    from distributed import Future as DaskFuture
    from distributed import LocalCluster
    from distributed.security import Security

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)  # what stops a batch cleanly

S = TypeVar("S")  # what a chunk function takes with the chunk's indices: the batch's spec
R = TypeVar("R")  # what it returns for a chunk (harness.batch.runner: rows, or what it stored)
ChunkFn = Callable[[S, list[int]], R]


def _init_worker(driver_pid: int) -> None:
    # Ctrl-C reaches the whole process group, and so may SIGTERM (a cluster's preemption):
    # the driver alone handles them, stopping the workers itself (SIGKILL) at a safe point.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    # A driver killed outright (SIGKILL) cannot stop its workers: they stop themselves.
    threading.Thread(target=_exit_with, args=(driver_pid,), daemon=True).start()


def _exit_with(driver_pid: int) -> None:
    while True:
        time.sleep(1.0)
        try:
            os.kill(driver_pid, 0)
        except ProcessLookupError:
            os._exit(1)
        except PermissionError:
            pass


# What a worker imports to fly (the flight, JSBSim, the rows' pandas and pyarrow): imported
# once by the forkserver as the pool starts, beside the driver's own start-up, so that each
# worker forked from it starts warm instead of importing them itself.
WORKER_PRELOAD = ("harness.batch.runner", "harness.flight.loop")


def _start_forkserver() -> None:
    """Start multiprocessing's forkserver with SIGTERM ignored (it, and the workers it forks,
    inherit that), so that a SIGTERM sent to the whole process group stops the driver alone,
    as Ctrl-C does: a forkserver killed by it would be started again, after the signal, by the
    pool's machinery, and outlive the driver a while."""
    from multiprocessing import forkserver

    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, signal.SIG_IGN) if main else None
    try:
        forkserver.set_forkserver_preload(["__main__", *WORKER_PRELOAD])
        forkserver.ensure_running()
    finally:
        if main:
            signal.signal(signal.SIGTERM, previous)


def default_workers() -> int:
    return os.cpu_count() or 1


POLL_S = 0.2
DASK_MIN_WINDOW = 64


TERMINATE_WAIT_S = 10.0


def _terminate(pool: ProcessPoolExecutor) -> None:
    processes = dict(getattr(pool, "_processes", None) or {})
    for proc in processes.values():
        proc.kill()  # they ignore SIGTERM (_init_worker); what they leave, clean() removes
    # Gone before this returns: the caller may then clean what they left half-written.
    for proc in processes.values():
        proc.join(TERMINATE_WAIT_S)
    pool.shutdown(wait=False)


class _Executor(ABC):
    """The executors' common part. Defers Ctrl-C and SIGTERM while the executor is open: the
    signal sets a flag that map_chunks checks between waits, so KeyboardInterrupt (Terminated
    for SIGTERM) is raised at a safe point (never inside a lock of the pool's machinery or
    halfway through writing a part)."""

    _interrupted: threading.Event
    _signal: int = signal.SIGINT
    _previous: dict[int, Any] | None = None

    def _defer_sigint(self) -> None:
        self._interrupted = threading.Event()
        if threading.current_thread() is threading.main_thread():
            self._previous = {s: signal.signal(s, self._on_sigint) for s in STOP_SIGNALS}

    def _on_sigint(self, signum: int, frame: FrameType | None) -> None:
        del frame
        if not self._interrupted.is_set():
            self._signal = signum
        self._interrupted.set()

    def _restore_sigint(self) -> None:
        if self._previous is not None:
            for s, handler in self._previous.items():
                signal.signal(s, handler)
            self._previous = None

    def _check(self) -> None:
        if self._interrupted.is_set():
            raise Terminated if self._signal == signal.SIGTERM else KeyboardInterrupt

    # The context manager: close on a clean exit, stop on an error; Ctrl-C restored either way.
    @abstractmethod
    def close(self) -> None:
        """Finish: let what runs end and release the workers."""

    @abstractmethod
    def _stop(self) -> None:
        """Abandon what runs and release the workers now."""

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        try:
            if exc_type is None:
                self.close()
            else:
                self._stop()
        finally:
            self._restore_sigint()


Lost = Callable[[list[int], str], R]
# Of some encounters, those not stored yet: a worker that stores its own parts may have
# committed some before it died, and they must not be flown (and stored) again.
Unstored = Callable[[list[int]], list[int]]


class MapChunks(Protocol):
    """An executor's `map_chunks`: fn(spec, chunk) for every chunk, the results in
    completion order (lost: the result of a chunk whose worker keeps dying)."""

    def __call__(
        self,
        fn: ChunkFn[S, R],
        spec: S,
        chunks: list[list[int]],
        lost: Lost[R] | None = None,
        unstored: Unstored | None = None,
    ) -> Iterator[R]: ...


class Executor(Protocol):
    """Where a batch's chunks run (`LocalPool`, `DaskExecutor`): a context manager that
    closes on a clean exit and stops its workers on an error."""

    @property
    def workers(self) -> int: ...

    @property
    def description(self) -> str: ...

    def map_chunks(
        self,
        fn: ChunkFn[S, R],
        spec: S,
        chunks: list[list[int]],
        lost: Lost[R] | None = None,
        unstored: Unstored | None = None,
    ) -> Iterator[R]: ...

    def close(self) -> None: ...

    def __enter__(self) -> Self: ...

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None: ...


def _keep(unstored: Unstored | None, indices: list[int]) -> list[int]:
    return indices if unstored is None else unstored(indices)


LOST_WORKER = "the worker process died while flying this encounter"


class LocalPool(_Executor):
    """A process pool on this machine (W processes, 'forkserver' or 'spawn' start).

    At most W chunks are in flight. A worker that dies (a crash in native code, the OOM
    killer) breaks the pool: the pool is rebuilt and the encounters of the chunks in flight
    are flown again one at a time in a pool of their own, so that only the one that kills its
    worker again is given up: ``lost(indices, reason)`` makes its result (failure rows).
    """

    def __init__(self, workers: int | None = None) -> None:
        self.workers = workers or default_workers()
        self._method = (
            "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"
        )
        if self._method == "forkserver":
            _start_forkserver()
        self._pool = self._new_pool(self.workers)
        self.description = f"local pool, {self.workers} worker processes ({self._method})"
        self._defer_sigint()

    def _new_pool(self, workers: int) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(
            max_workers=workers,
            mp_context=multiprocessing.get_context(self._method),
            initializer=_init_worker,
            initargs=(os.getpid(),),
        )

    def map_chunks(
        self,
        fn: ChunkFn[S, R],
        spec: S,
        chunks: list[list[int]],
        lost: Lost[R] | None = None,
        unstored: Unstored | None = None,
    ) -> Iterator[R]:
        todo = deque(chunks)
        running: dict[Future[R], list[int]] = {}
        try:
            while todo or running:
                self._check()
                while todo and len(running) < self.workers:
                    chunk = todo.popleft()
                    running[self._pool.submit(fn, spec, chunk)] = chunk
                done, _ = wait(running, timeout=POLL_S, return_when=FIRST_COMPLETED)
                self._check()  # a signal that also reached the workers broke no encounter
                suspects: list[int] = []
                for fut in done:
                    chunk = running.pop(fut)
                    try:
                        result = fut.result()
                    except BrokenProcessPool:
                        if lost is None:
                            raise
                        suspects += chunk
                        continue
                    yield result
                    self._check()
                if suspects:
                    # The pool is dead: every chunk in flight is a suspect.
                    wait(running)
                    suspects += [i for chunk in running.values() for i in chunk]
                    running.clear()
                    self._pool.shutdown(wait=False)
                    self._pool = self._new_pool(self.workers)
                    assert lost is not None
                    yield from self._isolate(fn, spec, _keep(unstored, sorted(suspects)), lost)
        except BaseException:
            self._stop()
            raise

    def _isolate(
        self, fn: ChunkFn[S, R], spec: S, indices: list[int], lost: Lost[R]
    ) -> Iterator[R]:
        """Fly indices one at a time in a 1-process pool; an index that kills it is lost."""
        solo = self._new_pool(1)
        try:
            for index in indices:
                fut = solo.submit(fn, spec, [index])
                while not wait([fut], timeout=POLL_S).done:
                    self._check()
                try:
                    result = fut.result()
                except BrokenProcessPool:
                    solo.shutdown(wait=False)
                    solo = self._new_pool(1)
                    result = lost([index], LOST_WORKER)
                yield result
                self._check()
        finally:
            _terminate(solo)

    def _stop(self) -> None:
        # Running and pending chunks are abandoned (their encounters stay unstored; a resume
        # flies them). The futures are not cancelled: the pool, broken by the terminations,
        # fails them itself (cancelling first trips CPython's terminate_broken).
        _terminate(self._pool)

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)


class DaskExecutor(_Executor):
    """A Dask distributed cluster: at a scheduler address, or a LocalCluster started here.

    address: "tcp://HOST:PORT" or "tls://HOST:PORT" of a running scheduler; None starts a
    ``distributed.LocalCluster(processes=True, threads_per_worker=1)`` with `workers` workers.
    security: the client's `distributed.security.Security` for a tls:// address
    (harness.batch.security.cluster_security). A chunk whose worker is lost is recomputed by
    Dask on another worker.
    """

    def __init__(
        self,
        address: str | None = None,
        workers: int | None = None,
        security: Security | None = None,
    ) -> None:
        import dask
        from distributed import Client, LocalCluster

        self._cluster: LocalCluster | None = None
        if address is None:
            self.workers = workers or default_workers()
            # Worker processes inherit an ignored SIGINT: Ctrl-C is the driver's to handle.
            main = threading.current_thread() is threading.main_thread()
            previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
            try:
                # One task at a time on a worker: a worker that dies takes no innocent chunk.
                with dask.config.set({"distributed.scheduler.worker-saturation": 1.0}):
                    self._cluster = LocalCluster(
                        n_workers=self.workers,
                        threads_per_worker=1,
                        processes=True,
                        dashboard_address=None,
                        silence_logs=logging.ERROR,
                    )
            finally:
                if main:
                    signal.signal(signal.SIGINT, previous)
            self._client = Client(self._cluster)
            self.description = f"Dask LocalCluster, {self.workers} worker processes"
        else:
            try:
                self._client = Client(address, timeout="15s", security=security)
            except (OSError, TimeoutError, ValueError) as exc:
                raise SchedulerUnreachable(address, str(exc)) from None
            self.workers = len(self._client.scheduler_info().get("workers", {}))
            self.description = f"Dask scheduler {address}, {self.workers} workers"
        self._defer_sigint()

    def map_chunks(
        self,
        fn: ChunkFn[S, R],
        spec: S,
        chunks: list[list[int]],
        lost: Lost[R] | None = None,
        unstored: Unstored | None = None,
    ) -> Iterator[R]:
        """Chunks as Dask tasks. A chunk whose workers keep dying (KilledWorker, after Dask's
        own retries) is split into single encounters; a single one is lost(...)."""
        from distributed import KilledWorker
        from distributed import as_completed as dask_completed

        if not chunks:
            return
        # The spec goes with every task (a few kB), not scattered: scattered data dies with
        # the workers holding it, and would take every pending chunk with it.
        chunk_of: dict[DaskFuture[R], list[int]] = {}

        def submit(chunk: list[int]) -> DaskFuture[R]:
            fut = self._client.submit(fn, spec, chunk, pure=False)
            chunk_of[fut] = chunk
            return fut

        # A window of chunks in flight (not all at once): the scheduler holds a few hundred
        # tasks whatever the batch size, and Ctrl-C has little to cancel.
        todo = deque(chunks)
        window = max(DASK_MIN_WINDOW, 4 * max(1, self.workers))
        remaining = dask_completed([submit(todo.popleft()) for _ in range(min(window, len(todo)))])
        try:
            while not remaining.is_empty():
                self._check()
                for fut in remaining.next_batch(block=False) or ():
                    if todo:
                        remaining.add(submit(todo.popleft()))
                    chunk = chunk_of.pop(fut)
                    try:
                        result = fut.result()
                    except KilledWorker:
                        if lost is None:
                            raise
                        left = _keep(unstored, chunk)
                        if len(left) > 1 or (left and len(chunk) > 1):
                            for index in left:
                                remaining.add(submit([index]))
                            continue
                        if not left:
                            continue  # its worker stored it all before it died
                        result = lost(left, LOST_WORKER)
                    fut.release()
                    yield result
                    self._check()
                time.sleep(POLL_S / 4)
        except BaseException:
            self._client.cancel(list(chunk_of))
            raise

    def close(self) -> None:
        self._client.close()
        if self._cluster is not None:
            self._cluster.close()

    def _stop(self) -> None:
        # map_chunks has cancelled its futures already: closing is all there is to do.
        self.close()


def make_executor(
    workers: int | None = None,
    scheduler: str | None = None,
    local_cluster: bool = False,
    security: Security | None = None,
) -> Executor:
    """The executor asked for: the Dask scheduler at `scheduler` (with `security` on tls://),
    a Dask LocalCluster of `workers` processes started here, or (the default) a local pool of
    `workers` processes."""
    if scheduler is not None:
        return DaskExecutor(address=scheduler, security=security)
    if local_cluster:
        return DaskExecutor(address=None, workers=workers)
    return LocalPool(workers)
