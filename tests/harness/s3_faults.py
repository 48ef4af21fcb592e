"""A fault-injecting HTTP proxy in front of moto's S3 server, for the object-store fault tests.

Every `every`-th request is answered with a fault instead of moto's answer, in turn: 503
SlowDown, 500 InternalError, a reset connection (RST, nothing answered), and a slow answer
(`slow_s` late, then moto's). Faulted requests never reach moto, so each is a transient fault
the client must retry. `down` (a substring of the path, e.g. "/parts/"): every PUT whose path
holds it is answered 503 SlowDown, a fault that outlasts any retry. `tally` counts what was
injected, by kind. `lose_answer` (a substring of the path): the next PUT whose path holds it
reaches moto, and its answer is lost (the connection reset instead): the store did what the
client then retries ("reset after the store" in the tally)."""

from __future__ import annotations

import http.client
import os
import socket
import struct
import subprocess
import sys
import threading
import time
from collections import Counter
from collections.abc import Iterator
from contextlib import contextmanager
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

KINDS = ("503 SlowDown", "500 InternalError", "reset", "slow")
XML = (
    '<?xml version="1.0" encoding="UTF-8"?>\n<Error><Code>{code}</Code><Message>{message}'
    "</Message><RequestId>fault</RequestId></Error>"
)
HOP = {"connection", "keep-alive", "transfer-encoding", "proxy-connection", "upgrade"}


class _Quiet(ThreadingHTTPServer):
    def handle_error(self, request: Any, client_address: Any) -> None:
        """A client killed mid-request (the kill tests do it) is no error of the proxy."""
        if not isinstance(sys.exc_info()[1], ConnectionError):
            super().handle_error(request, client_address)


class FaultProxy:
    def __init__(self, upstream_port: int, every: int = 4, slow_s: float = 1.5) -> None:
        self.upstream_port, self.every, self.slow_s = upstream_port, every, slow_s
        self.down: str | None = None
        self.lose_answer: str | None = None
        self.tally: Counter[str] = Counter()
        self.faulted: list[tuple[str, str, str]] = []  # (kind, method, path)
        self.requests = 0
        self._lock = threading.Lock()
        proxy = self

        class Handler(BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"

            def log_message(self, format: str, *args: Any) -> None:  # noqa: A002
                pass

            def _any(self) -> None:
                proxy._handle(self)

            do_GET = do_PUT = do_POST = do_HEAD = do_DELETE = _any  # noqa: N815

        self._server = _Quiet(("127.0.0.1", 0), Handler)
        self._server.daemon_threads = True
        self.port = self._server.server_address[1]
        self._thread = threading.Thread(target=self._server.serve_forever, daemon=True)
        self._thread.start()

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def close(self) -> None:
        self._server.shutdown()
        self._server.server_close()

    def _fault(self, h: BaseHTTPRequestHandler) -> str | None:
        with self._lock:
            self.requests += 1
            if self.down and h.command == "PUT" and self.down in h.path:
                kind: str | None = "503 SlowDown"
            elif self.lose_answer and h.command == "PUT" and self.lose_answer in h.path:
                self.lose_answer = None  # once
                kind = "reset after the store"
            elif self.every and self.requests % self.every == 0:
                kind = KINDS[(self.requests // self.every) % len(KINDS)]
            else:
                kind = None
            if kind is not None:
                self.tally[kind] += 1
                self.faulted.append((kind, h.command, h.path))
            return kind

    def _handle(self, h: BaseHTTPRequestHandler) -> None:
        length = int(h.headers.get("Content-Length") or 0)
        body = h.rfile.read(length) if length else b""
        kind = self._fault(h)
        if kind == "reset":
            _reset(h)
            return
        if kind in ("503 SlowDown", "500 InternalError"):
            status, code = kind.split(" ")
            message = "Please reduce your request rate." if code == "SlowDown" else "fault"
            data = XML.format(code=code, message=message).encode()
            h.send_response(int(status))
            h.send_header("Content-Type", "application/xml")
            h.send_header("Content-Length", str(len(data)))
            h.end_headers()
            if h.command != "HEAD":
                h.wfile.write(data)
            return
        if kind == "slow":
            time.sleep(self.slow_s)
        upstream = http.client.HTTPConnection("127.0.0.1", self.upstream_port, timeout=60)
        try:
            headers = {k: v for k, v in h.headers.items() if k.lower() not in HOP}
            upstream.request(h.command, h.path, body=body, headers=headers)
            answer = upstream.getresponse()
            data = answer.read()
            if kind == "reset after the store":
                _reset(h)
                return
            h.send_response(answer.status, answer.reason)
            for k, v in answer.getheaders():
                if k.lower() not in HOP and (k.lower() != "content-length" or h.command == "HEAD"):
                    h.send_header(k, v)  # a HEAD's Content-Length is the object's
            if h.command != "HEAD":
                h.send_header("Content-Length", str(len(data)))
            h.end_headers()
            if h.command != "HEAD":
                h.wfile.write(data)
        finally:
            upstream.close()


def _reset(h: BaseHTTPRequestHandler) -> None:
    """Close the client's connection with an RST, nothing answered."""
    h.connection.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
    h.close_connection = True
    h.connection.close()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextmanager
def moto_server(bucket: str) -> Iterator[dict[str, str]]:
    """moto's S3 server in a process of its own on 127.0.0.1, with `bucket` made: the
    environment (os.environ and the AWS_* variables) that reaches it."""
    import s3fs

    port = _free_port()
    with open(os.devnull, "w") as log:
        server = subprocess.Popen(
            [sys.executable, "-m", "moto.server", "-H", "127.0.0.1", "-p", str(port)],
            stdout=log,
            stderr=log,
            start_new_session=True,
        )
    env = {
        **os.environ,
        "AWS_ACCESS_KEY_ID": "wellclear-test-key",
        "AWS_SECRET_ACCESS_KEY": "not-a-real-secret",
        "AWS_DEFAULT_REGION": "us-east-1",
        "AWS_ENDPOINT_URL": f"http://127.0.0.1:{port}",
    }
    saved = {k: os.environ.get(k) for k in env if k.startswith("AWS_")}
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                assert server.poll() is None, "moto's server did not start"
                assert time.monotonic() < deadline, "moto's server did not listen in time"
                time.sleep(0.2)
        os.environ.update({k: env[k] for k in saved})
        # fsspec caches its file systems whatever the endpoint: one made for another server
        # (another test module's) would be reused here, and this one after it is gone.
        s3fs.S3FileSystem.clear_instance_cache()
        s3fs.S3FileSystem(skip_instance_cache=True).mkdir(bucket)
        yield env
    finally:
        s3fs.S3FileSystem.clear_instance_cache()
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        server.terminate()
        server.wait(timeout=30)
