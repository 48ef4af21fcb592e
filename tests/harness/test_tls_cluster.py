"""A batch through a Dask cluster that lets no one in: a TLS scheduler and two workers on
127.0.0.1 holding certificates of a CA made here, a batch flown through it by the CLI (the same
rows as a local pool's), and clients without a certificate of that CA refused with one line.
Plain tcp:// off this machine is flown too, with the warning that names the risk."""

from __future__ import annotations

import logging
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pandas as pd
import pytest

from harness.batch.security import (
    ClusterSecurityError,
    NoClientCertificate,
    cluster_security,
    is_loopback,
    plaintext_risk,
)
from reports.rundir.store import RunStore
from tests.short_model import comparable

from .tls_certs import Authority, Issued

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)

N = 4
SEED = 5


def wellclear(*args: str) -> subprocess.CompletedProcess[str]:
    cmd = [sys.executable, "-m", "harness.cli", "batch", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300)


class Pki:
    def __init__(self, folder: Path) -> None:
        self.ca = Authority(folder / "cluster")
        self.scheduler = self.ca.issue("scheduler")
        self.worker = self.ca.issue("worker")
        self.client = self.ca.issue("client")
        # A certificate of another CA: well-formed, trusted by no one in the cluster.
        self.rogue = Authority(folder / "rogue", "rogue CA").issue("client")

    def client_flags(self, issued: Issued | None = None) -> list[str]:
        who = issued or self.client
        return [
            "--tls-ca",
            str(self.ca.ca_file),
            "--tls-cert",
            str(who.cert),
            "--tls-key",
            str(who.key),
        ]


@pytest.fixture(scope="module")
def pki(tmp_path_factory: pytest.TempPathFactory) -> Pki:
    return Pki(tmp_path_factory.mktemp("pki"))


@pytest.fixture(scope="module")
def tls_address(pki: Pki) -> Iterator[str]:
    """A TLS scheduler and two worker processes on 127.0.0.1, each with its own certificate."""
    from distributed import LocalCluster
    from distributed.security import Security

    security = Security(
        require_encryption=True,
        tls_ca_file=str(pki.ca.ca_file),
        tls_scheduler_cert=str(pki.scheduler.cert),
        tls_scheduler_key=str(pki.scheduler.key),
        tls_worker_cert=str(pki.worker.cert),
        tls_worker_key=str(pki.worker.key),
        tls_client_cert=str(pki.client.cert),
        tls_client_key=str(pki.client.key),
    )
    with LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        protocol="tls://",
        host="127.0.0.1",
        security=security,
        dashboard_address=None,
        silence_logs=logging.ERROR,
    ) as cluster:
        yield str(cluster.scheduler_address)


@pytest.fixture(scope="module")
def pool_rows(model_file: Path, tmp_path_factory: pytest.TempPathFactory) -> pd.DataFrame:
    out = tmp_path_factory.mktemp("pool") / "run"
    done = wellclear(
        "--model",
        str(model_file),
        "--n",
        str(N),
        "--seed",
        str(SEED),
        "--out",
        str(out),
        "--workers",
        "2",
        "--no-progress",
    )
    assert done.returncode == 0, done.stderr
    return comparable(RunStore(out).read_rows())


def test_a_batch_through_the_tls_cluster_gives_the_local_pool_rows(
    pki: Pki, tls_address: str, model_file: Path, pool_rows: pd.DataFrame, tmp_path: Path
) -> None:
    assert tls_address.startswith("tls://127.0.0.1:")
    out = tmp_path / "tls"
    done = wellclear(
        "--model",
        str(model_file),
        "--n",
        str(N),
        "--seed",
        str(SEED),
        "--out",
        str(out),
        "--scheduler",
        tls_address,
        "--chunk",
        "1",
        "--no-progress",
        *pki.client_flags(),
    )
    assert done.returncode == 0, done.stderr
    assert "warning" not in done.stderr
    pd.testing.assert_frame_equal(comparable(RunStore(out).read_rows()), pool_rows)


def _refused(done: subprocess.CompletedProcess[str], out: Path) -> str:
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert "Traceback" not in done.stderr
    assert not out.exists()  # nothing flown, nothing written
    return lines[0]


def test_a_client_with_another_cas_certificate_is_refused_by_the_scheduler(
    pki: Pki, tls_address: str, model_file: Path, tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    out = tmp_path / "rogue"
    with caplog.at_level(logging.WARNING, logger="distributed.comm"):
        done = wellclear(
            "--model",
            str(model_file),
            "--n",
            "1",
            "--out",
            str(out),
            "--scheduler",
            tls_address,
            "--no-progress",
            *pki.client_flags(pki.rogue),
        )
        line = _refused(done, out)
        assert f"{tls_address}: --scheduler: cannot connect:" in line
        # The scheduler (in this process) refused the handshake: the client sees its alert or
        # just the closed connection, whichever arrives first.
        deadline = time.monotonic() + 10.0
        while not _handshake_refusals(caplog) and time.monotonic() < deadline:
            time.sleep(0.1)
    refusals = _handshake_refusals(caplog)
    assert refusals and all("certificate verify failed" in m for m in refusals), refusals


def _handshake_refusals(caplog: pytest.LogCaptureFixture) -> list[str]:
    return [r.getMessage() for r in caplog.records if "TLS handshake failed" in r.getMessage()]


def test_a_client_without_any_certificate_is_refused(
    tls_address: str, model_file: Path, tmp_path: Path
) -> None:
    out = tmp_path / "plain"
    # Plain tcp:// to the TLS port: the scheduler drops the connection.
    plain = tls_address.replace("tls://", "tcp://")
    line = _refused(
        wellclear(
            "--model",
            str(model_file),
            "--n",
            "1",
            "--out",
            str(out),
            "--scheduler",
            plain,
            "--no-progress",
        ),
        out,
    )
    assert f"{plain}: --scheduler: cannot connect:" in line
    # tls:// with no certificate given or configured: refused before connecting.
    line = _refused(
        wellclear(
            "--model",
            str(model_file),
            "--n",
            "1",
            "--out",
            str(out),
            "--scheduler",
            tls_address,
            "--no-progress",
        ),
        out,
    )
    assert line.startswith(f"wellclear: error: {tls_address}: --scheduler: ")
    assert "--tls-ca" in line and "--tls-cert" in line


@pytest.mark.parametrize("role", ["ca", "cert", "key"])
def test_a_missing_certificate_file_is_named_exit_2(
    role: str, pki: Pki, model_file: Path, tmp_path: Path
) -> None:
    flags = pki.client_flags()
    missing = str(tmp_path / f"no-{role}.pem")
    flags[flags.index(f"--tls-{role}") + 1] = missing
    out = tmp_path / "out"
    line = _refused(
        wellclear(
            "--model",
            str(model_file),
            "--n",
            "1",
            "--out",
            str(out),
            "--scheduler",
            "tls://127.0.0.1:9",
            "--no-progress",
            *flags,
        ),
        out,
    )
    assert line.startswith(f"wellclear: error: {missing}: --tls-{role}: cannot read it: ")


def test_damaged_or_mismatched_files_are_named(pki: Pki, tmp_path: Path) -> None:
    garbage = tmp_path / "garbage.pem"
    garbage.write_text("not a certificate\n")
    address = "tls://127.0.0.1:9"
    ca, cert, key = str(pki.ca.ca_file), str(pki.client.cert), str(pki.client.key)
    cases = [
        ((str(garbage), cert, key), "ca", str(garbage)),
        ((ca, str(garbage), key), "cert", str(garbage)),
        ((ca, cert, str(pki.rogue.key)), "key", str(pki.rogue.key)),  # another key
    ]
    for files, role, path in cases:
        with pytest.raises(ClusterSecurityError) as err:
            cluster_security(address, *files)
        assert (err.value.role, err.value.path, err.value.config_key) == (role, path, None)
        assert "--" not in str(err.value)  # the library names no flag


def test_files_come_from_dasks_configuration(pki: Pki) -> None:
    import dask

    address = "tls://127.0.0.1:9"
    with pytest.raises(NoClientCertificate):
        cluster_security(address)
    config = {
        "distributed.comm.tls.ca-file": str(pki.ca.ca_file),
        "distributed.comm.tls.client.cert": str(pki.client.cert),
        "distributed.comm.tls.client.key": str(pki.client.key),
    }
    with dask.config.set(config):
        security = cluster_security(address)
        assert security.require_encryption
        assert security.tls_ca_file == str(pki.ca.ca_file)
        assert security.tls_client_cert == str(pki.client.cert)
        # A flag wins over the configuration; a bad configured file is named by its key.
        assert cluster_security(
            address, cert=str(pki.rogue.cert), key=str(pki.rogue.key)
        ).tls_client_cert == str(pki.rogue.cert)
    with dask.config.set({**config, "distributed.comm.tls.ca-file": "/nonexistent/ca.pem"}):
        with pytest.raises(ClusterSecurityError) as err:
            cluster_security(address)
        assert err.value.config_key == "distributed.comm.tls.ca-file"
        assert err.value.path == "/nonexistent/ca.pem"


def test_tls_files_for_a_plain_scheduler_are_refused(
    pki: Pki, model_file: Path, tmp_path: Path
) -> None:
    out = tmp_path / "out"
    line = _refused(
        wellclear(
            "--model",
            str(model_file),
            "--n",
            "1",
            "--out",
            str(out),
            "--scheduler",
            "tcp://127.0.0.1:9",
            "--no-progress",
            *pki.client_flags(),
        ),
        out,
    )
    assert ": --tls-ca: " in line and "not a tls:// address" in line
    line = _refused(
        wellclear(
            "--model",
            str(model_file),
            "--n",
            "1",
            "--out",
            str(out),
            "--no-progress",
            "--tls-ca",
            str(pki.ca.ca_file),
        ),
        out,
    )
    assert line == "wellclear: error: arguments: --tls-ca: only for a tls:// --scheduler"


@pytest.mark.parametrize(
    ("address", "loopback"),
    [
        ("tcp://127.0.0.1:8786", True),
        ("tcp://127.3.4.5:1", True),
        ("localhost:8786", True),
        ("tcp://[::1]:8786", True),
        ("tcp://10.0.0.7:8786", False),
        ("10.0.0.7:8786", False),
        ("tcp://[2001:db8::1]:8786", False),
        ("tcp://scheduler.example.org:8786", False),
    ],
)
def test_plain_tcp_off_this_machine_names_the_risk(address: str, loopback: bool) -> None:
    assert is_loopback(address) is loopback
    risk = plaintext_risk(address)
    if loopback:
        assert risk is None
    else:
        assert risk is not None and address in risk and "run code" in risk
    assert plaintext_risk("tls://" + address.rpartition("://")[2]) is None  # TLS: no risk


def _own_address() -> str | None:
    """This machine's address on its default route (no packet is sent), if it has one."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.connect(("192.0.2.254", 9))
        except OSError:
            return None
        host = str(s.getsockname()[0])
    return None if is_loopback(host) else host


def test_a_plain_tcp_batch_off_loopback_flies_with_the_warning(
    model_file: Path, pool_rows: pd.DataFrame, tmp_path: Path
) -> None:
    from distributed import LocalCluster

    host = _own_address()
    if host is None:
        pytest.skip("this machine has no address but loopback")
    with LocalCluster(
        n_workers=1,
        threads_per_worker=1,
        processes=True,
        host=host,
        dashboard_address=None,
        silence_logs=logging.ERROR,
    ) as cluster:
        address = str(cluster.scheduler_address)
        assert address.startswith(f"tcp://{host}:")
        out = tmp_path / "plain"
        done = wellclear(
            "--model",
            str(model_file),
            "--n",
            "1",
            "--seed",
            str(SEED),
            "--out",
            str(out),
            "--scheduler",
            address,
            "--no-progress",
        )
    assert done.returncode == 0, done.stderr
    warnings = [line for line in done.stderr.splitlines() if "warning" in line]
    assert warnings == [f"wellclear batch: warning: {plaintext_risk(address)}"]
    rows = comparable(RunStore(out).read_rows())
    pd.testing.assert_frame_equal(rows, pool_rows[pool_rows.batch_index == 0])
