"""A batch into a local run directory and into an S3 store: what the store costs the driver.

    python benchmarks/store_scaling.py [--n 1000] [--workers 2] [--targets local,s3]
        [--model short|default] [--keep DIR] [--json]
    python benchmarks/store_scaling.py --report-only DIR [--report-only DIR2 ...] [--json]

The same N encounters (seed 1, equipages none and local-level; --model short, the default:
the default model cut short, t_cpa 3..4 s, 11 s after it, so that 10,000 fly in an hour on a
shared machine; --model default: the default model at full length, t_cpa 30..60 s, 40 s
after it) through a local process pool whose workers store their own parts (parts of at most
--part-size), once into a local folder and once into moto's S3 server, started here on
127.0.0.1 (a process of its own; credentials from throwaway AWS_* variables). For each target:

* encounters_per_s: N over the wall time of `run_batch` (the pool started and warmed first);
* driver_cpu_ms_per_encounter: this process's CPU time (it is the driver: it opens the store,
  hands out chunks, counts the results) over run_batch, per encounter;
* worker_cpu_s_per_encounter: the CPU time of every worker process over run_batch, per
  encounter (both equipages);
* driver_peak_rss_mb: this process's RSS sampled every 0.5 s during run_batch (its peak), and
  worker_peak_rss_mb: the largest worker's (the sampling thread's own CPU time is taken off
  the driver's);
* store_bytes_per_encounter: the bytes of every part, track and commit record, over N, and
  store_objects: how many there are;
* report_s, report_peak_rss_mb: `wellclear report TARGET` as a process of its own (wall time,
  and its peak RSS from the kernel's accounting);
* s3_requests_batch, s3_requests_report (S3 only): the requests the server logged during the
  batch and during the report, by the kind S3 bills (PUT, LIST, GET, HEAD, DELETE).

--keep DIR keeps each target's run: the folder as DIR/local, and the S3 run's objects copied
into DIR/s3 after its batch; each target's figures are written to DIR/TARGET.json as soon as
they are measured. --report-only DIR measures the report alone (report_s, report_peak_rss_mb)
on the runs kept in DIR: DIR/local in place, and DIR/s3 uploaded into a fresh moto server
first; repeat it to measure the report against N on runs of different sizes.
"""

from __future__ import annotations

import argparse
import json
import os
import re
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
# Short (about 15 s of flight) because the flight is not what is measured: on 2 shared cores
# the shortest encounters the model accepts are what makes 10,000 fly in an hour. Intruders
# start as close as 50 m for it (t_cpa 3..4 s).
SHORT_MODEL = """\
name = "bench-short"
t_cpa_s = [3.0, 4.0]
duration_after_cpa_s = 11.0
mission_ends_before_s = 1.0
min_start_range_m = 50.0
"""
BUCKET = "wellclear-bench"
TARGETS = ("local", "s3")


def _model(folder: Path, which: str) -> Any:
    import encounters

    if which == "default":
        return encounters.model_from_name("default")
    path = folder / "bench-short.toml"
    path.write_text(SHORT_MODEL)
    return encounters.model_from_name(str(path))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def start_s3(log: Path) -> tuple[subprocess.Popen[bytes], dict[str, str]]:
    """moto's S3 server on 127.0.0.1, its request log (one line a request) into log."""
    port = _free_port()
    with log.open("ab") as sink:
        server = subprocess.Popen(
            [sys.executable, "-m", "moto.server", "-H", "127.0.0.1", "-p", str(port)],
            stdout=sink,
            stderr=sink,
        )
    env = {
        "AWS_ACCESS_KEY_ID": "bench",
        "AWS_SECRET_ACCESS_KEY": "bench-secret",
        "AWS_ENDPOINT_URL": f"http://127.0.0.1:{port}",
        "AWS_DEFAULT_REGION": "us-east-1",
    }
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
    _s3fs().mkdir(BUCKET)
    return server, env


REQUEST = re.compile(r'"([A-Z]+) (/\S*) HTTP/[\d.]+" (\d+)')
ANSI = re.compile(r"\x1b\[[0-9;]*m")


def requests(log: Path, start: int, end: int | None = None) -> dict[str, int]:
    """The S3 requests in bytes start..end of moto's log, by kind as S3 bills them: PUT, LIST
    (a GET with list-type or prefix), GET, HEAD, DELETE, POST."""
    with log.open("rb") as f:
        f.seek(start)
        text = f.read(None if end is None else end - start).decode("utf-8", "replace")
    counts: dict[str, int] = {}
    for match in REQUEST.finditer(ANSI.sub("", text)):
        method, path = match.group(1), match.group(2)
        query = path.partition("?")[2]
        listed = "list-type" in query or "prefix=" in query
        kind = "LIST" if method == "GET" and listed else method
        counts[kind] = counts.get(kind, 0) + 1
    return dict(sorted(counts.items()))


def _s3fs() -> Any:
    import s3fs

    return s3fs.S3FileSystem(skip_instance_cache=True)


def _workers() -> list[psutil.Process]:
    """This process's children but the S3 server (the pool's workers and its forkserver)."""
    out = []
    for child in psutil.Process().children(recursive=True):
        try:
            if "moto" not in " ".join(child.cmdline()):
                out.append(child)
        except psutil.Error:
            pass
    return out


def _cpu(procs: list[psutil.Process]) -> dict[int, float]:
    out = {}
    for p in procs:
        try:
            t = p.cpu_times()
            out[p.pid] = t.user + t.system
        except psutil.Error:
            pass
    return out


class Peaks:
    """This process's and its workers' peak RSS, and the workers' CPU times, sampled in a
    thread."""

    def __init__(self) -> None:
        self.driver = 0.0
        self.worker = 0.0
        self.cpu_s = 0.0  # the sampling's own CPU time, taken off the driver's
        self.worker_cpu: dict[int, float] = {}  # each worker's last CPU time seen
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _sample(self) -> None:
        self.driver = max(self.driver, psutil.Process().memory_info().rss / 2**20)
        workers = _workers()
        for child in workers:
            try:
                self.worker = max(self.worker, child.memory_info().rss / 2**20)
            except psutil.Error:
                pass
        self.worker_cpu.update(_cpu(workers))

    def _run(self) -> None:
        while not self._stop.wait(0.5):
            self._sample()
            self.cpu_s = time.thread_time()
        self._sample()
        self.cpu_s = time.thread_time()

    def __enter__(self) -> Peaks:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()


def store_size(target: str) -> tuple[int, int]:
    """The bytes and the number of the parts, tracks and commit records."""
    from reports.rundir.files import COMMITS, PARTS, TRACKS, Location

    loc = Location.of(target)
    if not loc.remote:
        root = loc.local()
        # a local folder has commit records too (each part's checksums)
        files = [
            p for d in (PARTS, TRACKS, COMMITS) if (root / d).is_dir() for p in (root / d).iterdir()
        ]
        return sum(p.stat().st_size for p in files), len(files)
    sizes = [
        int(i.get("size", 0))
        for folder in (PARTS, TRACKS, COMMITS)
        for i in loc.listing(folder).values()
    ]
    return sum(sizes), len(sizes)


def report(target: str) -> dict[str, float]:
    """`wellclear report TARGET` as a process of its own: its wall time and peak RSS."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        [sys.executable, "-m", "harness.cli", "report", target],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    if os.waitstatus_to_exitcode(status) != 0:
        raise RuntimeError(f"wellclear report {target} failed: {proc.stderr.read()!r}")
    proc.stderr.close()
    return {"report_s": wall, "report_peak_rss_mb": usage.ru_maxrss / 1024}


def mirror(prefix: str, folder: Path) -> int:
    """Copy every object under s3://PREFIX into folder (one file each); how many."""
    fs = _s3fs()
    keys = [k for k in fs.find(prefix) if not k.endswith("/")]
    for key in keys:
        dest = folder / key[len(prefix) + 1 :]
        dest.parent.mkdir(parents=True, exist_ok=True)
        dest.write_bytes(fs.cat_file(key))
    return len(keys)


def upload(folder: Path, prefix: str) -> int:
    """Put every file of folder under s3://PREFIX (one PUT each); how many."""
    fs = _s3fs()
    files = [p for p in sorted(folder.rglob("*")) if p.is_file()]
    for path in files:
        fs.pipe_file(f"{prefix}/{path.relative_to(folder).as_posix()}", path.read_bytes())
    return len(files)


def one(
    target: str, model: Any, n: int, workers: int, part_size: int, log: Path | None = None
) -> dict[str, Any]:
    from harness.batch.executors import LocalPool
    from harness.batch.runner import BatchSpec, chunked, default_chunk, fly_chunk, run_batch
    from reports.rundir.manifest import Manifest, utc_now
    from reports.rundir.store import RunStore

    spec = BatchSpec(seed=1, n=n, equipages=("none", "local-level"), model=model)
    manifest = Manifest(
        kind="batch",
        command="benchmarks/store_scaling.py",
        time=utc_now(),
        spec=spec.record(),
        versions={},
    )
    with LocalPool(workers) as pool:
        warm = BatchSpec(seed=1, n=workers, equipages=("none",), model=model)
        list(pool.map_chunks(fly_chunk, warm, chunked(list(warm.indices), 1)))
        mark = log.stat().st_size if log is not None else 0
        with RunStore.open(target, manifest, resume=False) as store:
            worker_cpu0 = _cpu(_workers())
            with Peaks() as peaks:
                cpu0, t0 = time.process_time(), time.perf_counter()
                chunk = default_chunk(n, workers, part_size)
                run_batch(spec, store, pool.map_chunks, chunk, None, True, part_size)
                wall = time.perf_counter() - t0
            # after the sampler's last sample, so that all of its CPU time is taken off
            cpu = time.process_time() - cpu0 - peaks.cpu_s
            parts = len(store.stored_parts())
    worker_cpu = sum(t - worker_cpu0.get(pid, 0.0) for pid, t in peaks.worker_cpu.items())
    counted: dict[str, Any] = {}
    if log is not None:  # the batch's requests (the lock's taking and release included)
        time.sleep(1)  # the server logs a request after answering it
        counted["s3_requests_batch"] = requests(log, mark)
    size, objects = store_size(target)
    reported = report_counted(target, log)
    return {
        "target": "s3" if target.startswith("s3://") else "local",
        "n": n,
        "workers": workers,
        "chunk": chunk,
        "part_size": part_size,
        "parts": parts,
        "store_objects": objects,
        "wall_s": wall,
        "encounters_per_s": n / wall,
        "driver_cpu_ms_per_encounter": 1000 * cpu / n,
        "worker_cpu_s_per_encounter": worker_cpu / n,
        "driver_peak_rss_mb": peaks.driver,
        "worker_peak_rss_mb": peaks.worker,
        "store_bytes_per_encounter": size / n,
        **counted,
        **reported,
    }


def report_counted(target: str, log: Path | None) -> dict[str, Any]:
    """report(target), with the S3 requests it made when log is the server's."""
    mark = log.stat().st_size if log is not None else 0
    out: dict[str, Any] = report(target)
    if log is not None:
        time.sleep(1)
        out["s3_requests_report"] = requests(log, mark)
    return out


def fly(args: argparse.Namespace, out: dict[str, Any]) -> None:
    keep = Path(args.keep) if args.keep else None
    if keep is not None:
        keep.mkdir(parents=True, exist_ok=True)
    folder = Path(tempfile.mkdtemp(prefix="store-scaling-"))
    server = None
    targets = args.targets.split(",")
    log = (keep if keep is not None else folder) / "s3-requests.log"
    try:
        if "s3" in targets:  # first: the worker processes must inherit its environment
            server, _ = start_s3(log)
        for name in targets:
            if name == "s3":
                target = f"s3://{BUCKET}/run-{args.n}"
            else:
                target = str(keep / "local" if keep is not None else folder / "run")
            figures = one(
                target,
                _model(folder, args.model),
                args.n,
                args.workers,
                args.part_size,
                log if name == "s3" else None,
            )
            figures["model"] = args.model
            figures["load_avg_1min_after"] = os.getloadavg()[0]
            if keep is not None:
                if name == "s3":
                    figures["kept_objects"] = mirror(target[len("s3://") :], keep / "s3")
                (keep / f"{name}.json").write_text(json.dumps(figures, indent=2) + "\n")
            print(f"{name}: {json.dumps(figures)}", file=sys.stderr, flush=True)
            out[name] = figures
    finally:
        if server is not None:
            server.terminate()
            server.wait(timeout=30)
        shutil.rmtree(folder, ignore_errors=True)


def report_only(dirs: list[str], out: dict[str, Any]) -> None:
    """The report alone on kept runs: DIR/local in place, DIR/s3 uploaded to a fresh server."""
    server = None
    log = Path(tempfile.mkdtemp(prefix="store-scaling-")) / "s3-requests.log"
    try:
        for i, name in enumerate(dirs):
            kept = Path(name)
            runs: dict[str, Any] = {}
            for target in TARGETS:
                if not (kept / target).is_dir():
                    continue
                figures = json.loads((kept / f"{target}.json").read_text())
                if target == "s3":
                    if server is None:
                        server, _ = start_s3(log)
                    where = f"s3://{BUCKET}/kept-{i}"
                    upload(kept / "s3", where[len("s3://") :])
                else:
                    where = str(kept / "local")
                counted = report_counted(where, log if target == "s3" else None)
                runs[target] = {
                    "n": figures["n"],
                    "model": figures.get("model", "short"),
                    **counted,
                }
                print(f"{name} {target}: {json.dumps(runs[target])}", file=sys.stderr, flush=True)
            if not runs:
                raise SystemExit(f"{name}: no kept run (local/ or s3/) in it")
            out[name] = runs
    finally:
        if server is not None:
            server.terminate()
            server.wait(timeout=30)
        shutil.rmtree(log.parent, ignore_errors=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=1000, help="encounters of each batch")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--part-size", type=int, default=250)
    parser.add_argument("--targets", default="local,s3", help="comma-separated: local, s3")
    parser.add_argument(
        "--model",
        choices=("short", "default"),
        default="short",
        help="short: the default model cut short; default: at full length",
    )
    parser.add_argument("--keep", metavar="DIR", help="keep each target's run in DIR")
    parser.add_argument(
        "--report-only",
        metavar="DIR",
        action="append",
        help="measure only the report on the runs kept in DIR (repeatable)",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON line")
    args = parser.parse_args()
    unknown = set(args.targets.split(",")) - set(TARGETS)
    if unknown:
        parser.error(f"--targets: unknown {sorted(unknown)}; expected local, s3")
    out: dict[str, Any] = {
        "benchmark": "store_scaling",
        "cpu_count": psutil.cpu_count(),
        "load_avg_1min_before": os.getloadavg()[0],
    }
    if args.report_only:
        out["report_only"] = True
        report_only(args.report_only, out)
    else:
        fly(args, out)
    out["load_avg_1min_after"] = os.getloadavg()[0]
    if args.json:
        print(json.dumps(out))
    else:
        print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
