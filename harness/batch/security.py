"""Who may join a batch's Dask cluster: Dask's own TLS, with certificates checked up front.

A Dask scheduler unpickles and runs whatever task reaches it, and so do its workers: on a
plain ``tcp://`` address anyone who can reach the port can run code there. On ``tls://`` the
scheduler, its workers and the client authenticate each other with certificates signed by the
cluster's CA (Dask's `distributed.security.Security`: mutual TLS, the peers' certificates
required), so only holders of a certificate join, and the traffic is encrypted.

The client's files come from the caller (a CA certificate, the client's certificate and its
key; the key may sit in the certificate's file) or, where the caller gives none, from Dask's
configuration (``distributed.comm.tls.ca-file``, ``distributed.comm.tls.client.cert`` and
``.key``). Each file is read and parsed here, so that a missing or damaged one is named before
any connection is tried, rather than surfacing as a handshake timeout.
"""

from __future__ import annotations

import ipaddress
import ssl
from dataclasses import dataclass
from typing import TYPE_CHECKING

from harness.batch.errors import ExecutorError

if TYPE_CHECKING:
    from distributed.security import Security

# The client's three files, by role, and where Dask's configuration keeps each.
CONFIG_KEYS = {
    "ca": "distributed.comm.tls.ca-file",
    "cert": "distributed.comm.tls.client.cert",
    "key": "distributed.comm.tls.client.key",
}
ROLES = {"ca": "CA certificate", "cert": "client certificate", "key": "client key"}


class ClusterSecurityError(ExecutorError):
    """A TLS file the client needs is missing, unreadable or not what its role needs.

    path: the file (or the address, when no file was named at all); role: "ca", "cert" or
    "key"; config_key: the Dask configuration key it came from, None when the caller gave it.
    """

    def __init__(self, path: str, role: str, config_key: str | None, problem: str) -> None:
        self.path = path
        self.role = role
        self.config_key = config_key
        self.problem = problem
        where = f" (Dask configuration {config_key})" if config_key else ""
        super().__init__(f"{path}: {ROLES[role]}{where}: {problem}")


class NoClientCertificate(ClusterSecurityError):
    """A tls:// address, and no CA certificate nor client certificate given or configured."""

    def __init__(self, address: str) -> None:
        super().__init__(
            address,
            "cert",
            None,
            "a tls:// scheduler needs a CA certificate and a client "
            "certificate; none is given, nor in Dask's configuration",
        )


@dataclass(frozen=True)
class TlsFiles:
    """The client's TLS files as resolved: a path (or PEM text from Dask's configuration) per
    role, and the configuration key of those that came from there."""

    ca: str
    cert: str
    key: str | None
    from_config: tuple[str, ...] = ()

    def config_key(self, role: str) -> str | None:
        return CONFIG_KEYS[role] if role in self.from_config else None


def scheme(address: str) -> str:
    """The address's protocol; Dask's default (tcp) when it names none."""
    head, sep, _ = address.partition("://")
    return head.lower() if sep else "tcp"


def is_tls(address: str) -> bool:
    return scheme(address) == "tls"


def _host(address: str) -> str:
    _, _, rest = address.rpartition("://")
    if rest.startswith("["):  # [IPv6]:port
        return rest[1 : rest.find("]")] if "]" in rest else rest[1:]
    host, sep, port = rest.rpartition(":")
    return host if sep and port.isdigit() else rest


def is_loopback(address: str) -> bool:
    """The host is this machine's loopback (127.0.0.0/8, ::1, localhost)."""
    host = _host(address).lower()
    if host == "localhost" or host.endswith(".localhost"):
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def plaintext_risk(address: str) -> str | None:
    """What is at stake on an unencrypted, unauthenticated address off this machine; None on
    tls://, on loopback, or on another protocol."""
    if scheme(address) != "tcp" or is_loopback(address):
        return None
    return (
        f"{address} is plain tcp:// off this machine: anyone who can reach it can run code "
        "on the scheduler and its workers (Dask unpickles and runs the tasks it is sent), and "
        "the batch travels unencrypted; use a tls:// scheduler with certificates"
    )


def resolve_files(ca: str | None, cert: str | None, key: str | None) -> TlsFiles | None:
    """The given files, each missing one from Dask's configuration; None when neither names a
    CA certificate nor a client certificate."""
    import dask

    given = {"ca": ca, "cert": cert, "key": key}
    chosen: dict[str, str | None] = {}
    from_config: list[str] = []
    for role, value in given.items():
        if value is None:
            value = dask.config.get(CONFIG_KEYS[role], default=None) or None
            if value is not None:
                from_config.append(role)
        chosen[role] = None if value is None else str(value)
    ca_file, cert_file = chosen["ca"], chosen["cert"]
    if ca_file is None and cert_file is None:
        return None
    files = TlsFiles(ca_file or "", cert_file or "", chosen["key"], tuple(from_config))
    for role in ("ca", "cert"):
        if not chosen[role]:
            raise ClusterSecurityError(
                files.cert or files.ca, role, CONFIG_KEYS[role], "not given and not configured"
            )
    return files


def _in_memory(value: str) -> bool:
    return "\n" in value  # Dask's configuration may hold the PEM text itself


def _readable(files: TlsFiles, role: str, path: str) -> None:
    try:
        with open(path, "rb") as f:
            f.read(1)
    except OSError as exc:
        raise ClusterSecurityError(
            path, role, files.config_key(role), f"cannot read it: {exc.strerror or exc}"
        ) from None


def check_files(files: TlsFiles) -> None:
    """Read and parse each file as the client's TLS context will (raises ClusterSecurityError
    naming the one at fault)."""
    roles = [("ca", files.ca), ("cert", files.cert)]
    if files.key is not None:
        roles.append(("key", files.key))
    for role, path in roles:
        if not _in_memory(path):
            _readable(files, role, path)
    ctx = ssl.SSLContext(ssl.PROTOCOL_TLS_CLIENT)
    try:
        if _in_memory(files.ca):
            ctx.load_verify_locations(cadata=files.ca)
        else:
            ctx.load_verify_locations(cafile=files.ca)
    except (ssl.SSLError, ValueError) as exc:
        raise ClusterSecurityError(
            _shown(files.ca), "ca", files.config_key("ca"), f"not a PEM certificate ({exc})"
        ) from None
    if _in_memory(files.cert) or (files.key is not None and _in_memory(files.key)):
        return  # Dask writes in-memory PEM to temporary files itself
    try:
        ctx.load_cert_chain(files.cert, files.key)
    except ssl.SSLError as exc:
        mismatch = "KEY_VALUES_MISMATCH" in str(exc) or files.key is None
        role = "key" if files.key is not None and mismatch else "cert"
        path = files.key if role == "key" and files.key is not None else files.cert
        problem = (
            "does not belong to the client certificate"
            if role == "key"
            else f"not a PEM certificate with its key ({exc.reason or exc})"
        )
        raise ClusterSecurityError(path, role, files.config_key(role), problem) from None


def _shown(value: str) -> str:
    return "<PEM text>" if _in_memory(value) else value


def cluster_security(
    address: str, ca: str | None = None, cert: str | None = None, key: str | None = None
) -> Security | None:
    """The `distributed.security.Security` a client of `address` needs: for tls://, the given
    files (the rest from Dask's configuration), checked, with encryption required; None for
    any other protocol (files given for one raise ClusterSecurityError: they would be
    ignored)."""
    if not is_tls(address):
        for role, value in (("ca", ca), ("cert", cert), ("key", key)):
            if value is not None:
                raise ClusterSecurityError(
                    value, role, None, f"given for {address}, which is not a tls:// address"
                )
        return None
    files = resolve_files(ca, cert, key)
    if files is None:
        raise NoClientCertificate(address)
    check_files(files)
    from distributed.security import Security

    return Security(  # type: ignore[no-untyped-call]
        require_encryption=True,
        tls_ca_file=files.ca,
        tls_client_cert=files.cert,
        tls_client_key=files.key,
    )
