"""A batch into a local run directory and into an S3 store: what the store costs the driver.

    python benchmarks/store_scaling.py [--n 1000] [--workers 2] [--targets local,s3] [--json]

The same N encounters (seed 1, equipages none and local-level, the default model cut short:
t_cpa 14..18 s, 14 s after it, so that a thousand fly in minutes on a shared machine) through a
local process pool whose workers store their own parts (parts of at most --part-size), once
into a local folder and once into moto's S3 server, started here on 127.0.0.1 (a process of
its own; credentials from throwaway AWS_* variables). For each target:

* encounters_per_s: N over the wall time of `run_batch` (the pool started and warmed first);
* driver_cpu_ms_per_encounter: this process's CPU time (it is the driver: it opens the store,
  hands out chunks, counts the results) over run_batch, per encounter;
* driver_peak_rss_mb: this process's RSS sampled every 0.5 s during run_batch (its peak), and
  worker_peak_rss_mb: the largest worker's (the sampling thread's own CPU time is taken off
  the driver's);
* store_bytes_per_encounter: the bytes of every part, track and commit record, over N;
* report_s, report_peak_rss_mb: `wellclear report TARGET` as a process of its own (wall time,
  and its peak RSS from the kernel's accounting).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import psutil

# The default model's settings but these (a model TOML names only what it changes).
SHORT_MODEL = """\
name = "bench-short"
t_cpa_s = [14.0, 18.0]
duration_after_cpa_s = 14.0
mission_ends_before_s = 2.0
"""
BUCKET = "wellclear-bench"


def _model(folder: Path) -> Any:
    import encounters

    path = folder / "bench-short.toml"
    path.write_text(SHORT_MODEL)
    return encounters.model_from_name(str(path))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def start_s3() -> tuple[subprocess.Popen[bytes], dict[str, str]]:
    port = _free_port()
    server = subprocess.Popen(
        [sys.executable, "-m", "moto.server", "-H", "127.0.0.1", "-p", str(port)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    env = {"AWS_ACCESS_KEY_ID": "bench", "AWS_SECRET_ACCESS_KEY": "bench-secret",
           "AWS_ENDPOINT_URL": f"http://127.0.0.1:{port}", "AWS_DEFAULT_REGION": "us-east-1"}
    os.environ.update(env)
    deadline = time.monotonic() + 60
    while True:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1).close()
            break
        except OSError:
            if time.monotonic() > deadline:
                raise RuntimeError("moto's server did not start") from None
            time.sleep(0.2)
    import s3fs

    s3fs.S3FileSystem(skip_instance_cache=True).mkdir(BUCKET)
    return server, env


class Peaks:
    """This process's and its children's peak RSS, sampled in a thread."""

    def __init__(self) -> None:
        self.driver = 0.0
        self.worker = 0.0
        self.cpu_s = 0.0  # the sampling's own CPU time, taken off the driver's
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        me = psutil.Process()
        while not self._stop.wait(0.5):
            self.cpu_s = time.thread_time()
            self.driver = max(self.driver, me.memory_info().rss / 2**20)
            for child in me.children(recursive=True):
                try:
                    if "moto" in " ".join(child.cmdline()):
                        continue  # the S3 server is no worker
                    self.worker = max(self.worker, child.memory_info().rss / 2**20)
                except psutil.Error:
                    pass
        self.cpu_s = time.thread_time()

    def __enter__(self) -> Peaks:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()


def store_bytes(target: str) -> int:
    from harness.batch import rundir

    loc = rundir.Location.of(target)
    if not loc.remote:
        root = loc.local()
        return sum(p.stat().st_size for d in (rundir.PARTS, rundir.TRACKS)
                   for p in (root / d).iterdir())  # fmt: skip
    total = 0
    for folder in (rundir.PARTS, rundir.TRACKS, rundir.COMMITS):
        total += sum(int(i.get("size", 0)) for i in loc.listing(folder).values())
    return total


def one(target: str, model: Any, n: int, workers: int, part_size: int) -> dict[str, Any]:
    from harness.batch.executors import LocalPool
    from harness.batch.rundir import Manifest, utc_now
    from harness.batch.runner import BatchSpec, chunked, default_chunk, fly_chunk, run_batch
    from harness.batch.store import RunStore

    spec = BatchSpec(seed=1, n=n, equipages=("none", "local-level"), model=model)
    manifest = Manifest(kind="batch", command="benchmarks/store_scaling.py", time=utc_now(),
                        spec=spec.record(), versions={})  # fmt: skip
    with LocalPool(workers) as pool:
        warm = BatchSpec(seed=1, n=workers, equipages=("none",), model=model)
        list(pool.map_chunks(fly_chunk, warm, chunked(list(warm.indices), 1)))
        with RunStore.open(target, manifest, resume=False) as store, Peaks() as peaks:
            cpu0, t0 = time.process_time(), time.perf_counter()
            chunk = default_chunk(n, workers, part_size)
            run_batch(spec, store, pool.map_chunks, chunk, None, True, part_size)
            wall, cpu = time.perf_counter() - t0, time.process_time() - cpu0
            parts = len(store.stored_parts())
        cpu -= peaks.cpu_s
    t0 = time.perf_counter()
    report = subprocess.Popen([sys.executable, "-m", "harness.cli", "report", target],
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)  # fmt: skip
    _, status, usage = os.wait4(report.pid, 0)
    report_s = time.perf_counter() - t0
    report.returncode = os.waitstatus_to_exitcode(status)
    if report.returncode != 0:
        raise RuntimeError(f"wellclear report {target} failed: {report.stderr.read()!r}")
    return {
        "target": "s3" if target.startswith("s3://") else "local",
        "n": n,
        "workers": workers,
        "chunk": chunk,
        "part_size": part_size,
        "parts": parts,
        "wall_s": wall,
        "encounters_per_s": n / wall,
        "driver_cpu_ms_per_encounter": 1000 * cpu / n,
        "driver_peak_rss_mb": peaks.driver,
        "worker_peak_rss_mb": peaks.worker,
        "store_bytes_per_encounter": store_bytes(target) / n,
        "report_s": report_s,
        "report_peak_rss_mb": usage.ru_maxrss / 1024,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=1000, help="encounters of each batch")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--part-size", type=int, default=250)
    parser.add_argument("--targets", default="local,s3", help="comma-separated: local, s3")
    parser.add_argument("--json", action="store_true", help="print one JSON line")
    args = parser.parse_args()
    out: dict[str, Any] = {"benchmark": "store_scaling", "cpu_count": psutil.cpu_count(),
                           "load_avg_1min_before": os.getloadavg()[0]}  # fmt: skip
    folder = Path(tempfile.mkdtemp(prefix="store-scaling-"))
    server = None
    targets = args.targets.split(",")
    try:
        if "s3" in targets:  # first: the worker processes must inherit its environment
            server, _ = start_s3()
        for name in targets:
            target = f"s3://{BUCKET}/run-{args.n}" if name == "s3" else str(folder / "run")
            out[name] = one(target, _model(folder), args.n, args.workers, args.part_size)
    finally:
        if server is not None:
            server.terminate()
            server.wait(timeout=30)
        shutil.rmtree(folder, ignore_errors=True)
    out["load_avg_1min_after"] = os.getloadavg()[0]
    if args.json:
        print(json.dumps(out))
    else:
        print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
