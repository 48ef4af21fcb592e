"""Where a batch's chunks run: a local process pool (the default) or a Dask cluster.

Each executor is a context manager with ``map_chunks(fn, spec, chunks)`` yielding results in
completion order; the rows do not depend on which one ran them, nor on the worker count. On
KeyboardInterrupt (or any error) pending chunks are cancelled and the workers stopped.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from types import TracebackType
from typing import Any

from encounters.errors import InputError


def _ignore_sigint() -> None:
    # Ctrl-C reaches the whole process group; the driver alone handles it.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def default_workers() -> int:
    return os.cpu_count() or 1


class LocalPool:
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

    def map_chunks(
        self, fn: Callable[..., Any], spec: Any, chunks: list[list[int]]
    ) -> Iterator[Any]:
        futures: list[Future[Any]] = [self._pool.submit(fn, spec, c) for c in chunks]
        try:
            for fut in as_completed(futures):
                yield fut.result()
        except BaseException:
            self._stop(futures)
            raise

    def _stop(self, futures: list[Future[Any]]) -> None:
        for fut in futures:
            fut.cancel()
        # Running chunks are abandoned (their encounters stay unstored, a resume flies them).
        processes = dict(getattr(self._pool, "_processes", None) or {})
        for proc in processes.values():
            proc.terminate()
        self._pool.shutdown(wait=False, cancel_futures=True)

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
        if exc_type is None:
            self.close()
        else:
            self._stop([])


class DaskExecutor:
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

    def map_chunks(
        self, fn: Callable[..., Any], spec: Any, chunks: list[list[int]]
    ) -> Iterator[Any]:
        from distributed import as_completed as dask_completed

        if not chunks:
            return
        spec_future = self._client.scatter(spec, broadcast=True, hash=False)
        futures = [self._client.submit(fn, spec_future, c, pure=False) for c in chunks]
        try:
            for fut in dask_completed(futures):
                result = fut.result()
                fut.release()
                yield result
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
        self.close()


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
