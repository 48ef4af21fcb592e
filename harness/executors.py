"""Where a batch's chunks run: a local process pool (the default) or a Dask cluster.

Each executor is a context manager with ``map_chunks(fn, spec, chunks)`` yielding results in
completion order; the rows do not depend on which one ran them, nor on the worker count. On
KeyboardInterrupt (or any error) pending chunks are cancelled and the workers stopped.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from types import FrameType, TracebackType
from typing import Any

from encounters.errors import InputError


def _ignore_sigint() -> None:
    # Ctrl-C reaches the whole process group; the driver alone handles it.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def default_workers() -> int:
    return os.cpu_count() or 1


POLL_S = 0.2


class _Interruptible:
    """Defers Ctrl-C while the executor is open: SIGINT sets a flag that map_chunks checks
    between waits, so KeyboardInterrupt is raised at a safe point (never inside a lock of the
    pool's machinery or halfway through writing a part)."""

    _interrupted: threading.Event
    _previous: Any = None

    def _defer_sigint(self) -> None:
        self._interrupted = threading.Event()
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._on_sigint)

    def _on_sigint(self, signum: int, frame: FrameType | None) -> None:
        del signum, frame
        self._interrupted.set()

    def _restore_sigint(self) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
            self._previous = None

    def _check(self) -> None:
        if self._interrupted.is_set():
            raise KeyboardInterrupt


class LocalPool(_Interruptible):
    """A process pool on this machine (W processes, 'forkserver' or 'spawn' start)."""

    def __init__(self, workers: int | None = None) -> None:
        self.workers = workers or default_workers()
        method = (
            "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"
        )
        self._pool = ProcessPoolExecutor(
            max_workers=self.workers,
            mp_context=multiprocessing.get_context(method),
            initializer=_ignore_sigint,
        )
        self.description = f"local pool, {self.workers} worker processes ({method})"
        self._defer_sigint()

    def map_chunks(
        self, fn: Callable[..., Any], spec: Any, chunks: list[list[int]]
    ) -> Iterator[Any]:
        pending: set[Future[Any]] = set()
        try:
            for c in chunks:
                self._check()
                pending.add(self._pool.submit(fn, spec, c))
            while pending:
                self._check()
                done, pending = wait(pending, timeout=POLL_S, return_when=FIRST_COMPLETED)
                for fut in done:
                    yield fut.result()
                    self._check()
        except BaseException:
            self._stop()
            raise

    def _stop(self) -> None:
        # Running and pending chunks are abandoned (their encounters stay unstored; a resume
        # flies them). The futures are not cancelled: the pool, broken by the terminations,
        # fails them itself (cancelling first trips CPython's terminate_broken).
        processes = dict(getattr(self._pool, "_processes", None) or {})
        for proc in processes.values():
            proc.terminate()
        self._pool.shutdown(wait=False)

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)

    def __enter__(self) -> LocalPool:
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


class DaskExecutor(_Interruptible):
    """A Dask distributed cluster: at a scheduler address, or a LocalCluster started here.

    address: "tcp://HOST:PORT" of a running scheduler; None starts a
    ``distributed.LocalCluster(processes=True, threads_per_worker=1)`` with `workers` workers.
    A chunk whose worker is lost is recomputed by Dask on another worker.
    """

    def __init__(self, address: str | None = None, workers: int | None = None) -> None:
        from distributed import Client, LocalCluster

        self._cluster: Any = None
        if address is None:
            self.workers = workers or default_workers()
            self._cluster = LocalCluster(
                n_workers=self.workers,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
            )
            self._client = Client(self._cluster)
            self.description = f"Dask LocalCluster, {self.workers} worker processes"
        else:
            try:
                self._client = Client(address, timeout="15s")
            except (OSError, TimeoutError, ValueError) as exc:
                raise InputError(address, "--scheduler", f"cannot connect: {exc}") from None
            self.workers = len(self._client.scheduler_info().get("workers", {}))
            self.description = f"Dask scheduler {address}, {self.workers} workers"
        self._defer_sigint()

    def map_chunks(
        self, fn: Callable[..., Any], spec: Any, chunks: list[list[int]]
    ) -> Iterator[Any]:
        from distributed import as_completed as dask_completed

        if not chunks:
            return
        spec_future = self._client.scatter(spec, broadcast=True, hash=False)
        futures = [self._client.submit(fn, spec_future, c, pure=False) for c in chunks]
        try:
            remaining = dask_completed(futures)
            while not remaining.is_empty():
                self._check()
                for fut in remaining.next_batch(block=False) or ():
                    result = fut.result()
                    fut.release()
                    yield result
                    self._check()
                time.sleep(POLL_S / 4)
        except BaseException:
            self._client.cancel(futures)
            raise

    def close(self) -> None:
        self._client.close()
        if self._cluster is not None:
            self._cluster.close()

    def __enter__(self) -> DaskExecutor:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        try:
            self.close()
        finally:
            self._restore_sigint()


def make_executor(
    workers: int | None = None, scheduler: str | None = None, cluster: str | None = None
) -> LocalPool | DaskExecutor:
    """The executor the CLI options choose (--workers / --scheduler / --cluster local)."""
    if scheduler is not None:
        return DaskExecutor(address=scheduler)
    if cluster is not None:
        if cluster != "local":
            raise InputError("--cluster", "--cluster", f"only 'local' is known, got {cluster!r}")
        return DaskExecutor(address=None, workers=workers)
    return LocalPool(workers)
