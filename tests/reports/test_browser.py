"""report.html in a real browser: headless Chromium opens it over the DevTools protocol, logs no
console error, loads nothing from the network, and its screenshot shows the headline table; the
headline shows P(LoWC) of every equipage and the numbers of summary.json, below the conditions
box; the worst encounters' figures are at least 1000 px wide and open full size. The encounter
page of `wellclear run` opens as cleanly.

Chromium is driven with the standard library only: a tiny websocket client speaks the DevTools
protocol. The test skips only when no chromium binary exists (CI installs Debian's).
"""

from __future__ import annotations

import base64
import io
import json
import os
import shutil
import socket
import struct
import subprocess
import tempfile
import time
import urllib.parse
import urllib.request
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib import image as mpimg

from reports import build_report
from reports.html import HEADLINE_RGB
from tests.reports.test_html import check_boxes, shown_equals

pytestmark = pytest.mark.slow  # flies JSBSim or starts the CLI (the slow tier)

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
needs_chromium = pytest.mark.skipif(
    CHROMIUM is None, reason="chromium is not installed (apt-get install chromium; CI does)"
)
FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--remote-debugging-port=0",
    "--window-size=1280,2000",
    "--hide-scrollbars",
)
WINDOW_HEIGHT_PX = 2000


class WebSocket:
    """Just enough RFC 6455 for the DevTools protocol: text frames, client-side masking."""

    def __init__(self, url: str, timeout_s: float = 30.0) -> None:
        parts = urllib.parse.urlparse(url)
        self.sock = socket.create_connection((parts.hostname, parts.port), timeout=timeout_s)
        key = base64.b64encode(os.urandom(16)).decode()
        request = (
            f"GET {parts.path} HTTP/1.1\r\nHost: {parts.hostname}:{parts.port}\r\n"
            "Upgrade: websocket\r\nConnection: Upgrade\r\n"
            f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n"
        )
        self.sock.sendall(request.encode())
        head = b""
        while b"\r\n\r\n" not in head:
            chunk = self.sock.recv(1)
            if not chunk:
                raise ConnectionError("websocket handshake: connection closed")
            head += chunk
        status = head.split(b"\r\n", 1)[0]
        if b" 101 " not in status:
            raise ConnectionError(f"websocket handshake refused: {status!r}")

    def send(self, text: str) -> None:
        payload = text.encode()
        header = bytearray([0x81])
        n = len(payload)
        if n < 126:
            header.append(0x80 | n)
        elif n < 1 << 16:
            header += bytes([0x80 | 126]) + struct.pack(">H", n)
        else:
            header += bytes([0x80 | 127]) + struct.pack(">Q", n)
        mask = os.urandom(4)
        masked = np.frombuffer(payload, np.uint8) ^ np.resize(np.frombuffer(mask, np.uint8), n)
        self.sock.sendall(bytes(header) + mask + masked.tobytes())

    def _exact(self, n: int) -> bytes:
        buffer = bytearray()
        while len(buffer) < n:
            chunk = self.sock.recv(min(1 << 20, n - len(buffer)))
            if not chunk:
                raise ConnectionError("websocket closed")
            buffer += chunk
        return bytes(buffer)

    def recv(self) -> str:
        message = bytearray()
        while True:
            b0, b1 = self._exact(2)
            n = b1 & 0x7F
            if n == 126:
                n = struct.unpack(">H", self._exact(2))[0]
            elif n == 127:
                n = struct.unpack(">Q", self._exact(8))[0]
            mask = self._exact(4) if b1 & 0x80 else None
            data = self._exact(n)
            if mask:
                data = bytes(b ^ mask[i % 4] for i, b in enumerate(data))
            opcode = b0 & 0x0F
            if opcode == 0x8:
                raise ConnectionError("websocket closed by the browser")
            if opcode in (0x9, 0xA):
                continue  # ping / pong: the browser does not require an answer here
            message += data
            if b0 & 0x80:
                return message.decode()

    def close(self) -> None:
        self.sock.close()


class DevTools:
    """A page target of a running Chromium: commands, and the events seen meanwhile."""

    def __init__(self, ws: WebSocket) -> None:
        self.ws = ws
        self.next_id = 0
        self.events: list[dict[str, Any]] = []

    def call(self, method: str, **params: Any) -> dict[str, Any]:
        self.next_id += 1
        self.ws.send(json.dumps({"id": self.next_id, "method": method, "params": params}))
        while True:
            message = json.loads(self.ws.recv())
            if message.get("id") == self.next_id:
                if "error" in message:
                    raise RuntimeError(f"{method}: {message['error']}")
                result: dict[str, Any] = message.get("result", {})
                return result
            self.events.append(message)

    def wait_for(self, method: str, timeout_s: float = 30.0) -> dict[str, Any]:
        deadline = time.monotonic() + timeout_s
        for event in self.events:
            if event.get("method") == method:
                return event
        while time.monotonic() < deadline:
            message = json.loads(self.ws.recv())
            self.events.append(message)
            if message.get("method") == method:
                return message
        raise TimeoutError(method)

    def evaluate(self, expression: str) -> Any:
        result = self.call("Runtime.evaluate", expression=expression, returnByValue=True)
        return result["result"].get("value")


@contextmanager
def chromium_page() -> Iterator[DevTools]:
    """A fresh headless Chromium (its own profile dir), one blank page under DevTools control."""
    assert CHROMIUM is not None
    # Chromium's helper processes may still write the profile for a moment after the browser
    # ends (seen under load: "Directory not empty: 'Default'"); that is no failure of the page.
    with tempfile.TemporaryDirectory(
        prefix="wellclear-chromium-", ignore_cleanup_errors=True
    ) as profile:
        proc = subprocess.Popen(
            [CHROMIUM, *FLAGS, f"--user-data-dir={profile}", "about:blank"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        try:
            port = _devtools_port(proc)
            page = _page_target(port)
            ws = WebSocket(page["webSocketDebuggerUrl"])
            try:
                yield DevTools(ws)
            finally:
                ws.close()
        finally:
            proc.terminate()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=10)
            if proc.stderr:
                proc.stderr.close()


def _devtools_port(proc: subprocess.Popen[str]) -> int:
    assert proc.stderr is not None
    deadline = time.monotonic() + 30
    seen = []
    while time.monotonic() < deadline:
        line = proc.stderr.readline()
        if not line:
            if proc.poll() is not None:
                break
            continue
        seen.append(line)
        if "DevTools listening on ws://" in line:
            url = line.split("DevTools listening on ", 1)[1].strip()
            port = urllib.parse.urlparse(url).port
            assert port is not None
            return port
    raise RuntimeError("chromium did not start its DevTools server:\n" + "".join(seen[-20:]))


def _page_target(port: int) -> dict[str, Any]:
    deadline = time.monotonic() + 15
    while time.monotonic() < deadline:
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=5) as resp:
            targets = json.loads(resp.read())
        pages = [t for t in targets if t.get("type") == "page"]
        if pages:
            page: dict[str, Any] = pages[0]
            return page
        time.sleep(0.1)
    raise RuntimeError("chromium has no page target")


def open_report(page: DevTools, path: Path) -> dict[str, Any]:
    """Load a file, and sort what happened: console errors/warnings, exceptions, log errors and
    requests that left the file (network)."""
    for domain in ("Runtime", "Log", "Network", "Page"):
        page.call(f"{domain}.enable")
    page.call(
        "Emulation.setDeviceMetricsOverride",
        width=1280,
        height=WINDOW_HEIGHT_PX,
        deviceScaleFactor=1,
        mobile=False,
    )
    page.call("Page.navigate", url=path.resolve().as_uri())
    page.wait_for("Page.loadEventFired")
    page.evaluate("1")  # drains the events queued before the load
    problems: dict[str, list[str]] = {"console": [], "exceptions": [], "log": [], "network": []}
    for event in page.events:
        method, params = event.get("method"), event.get("params", {})
        if method == "Runtime.consoleAPICalled" and params.get("type") in (
            "error",
            "warning",
            "assert",
        ):
            problems["console"].append(json.dumps(params.get("args")))
        elif method == "Runtime.exceptionThrown":
            problems["exceptions"].append(json.dumps(params.get("exceptionDetails")))
        elif method == "Log.entryAdded" and params["entry"].get("level") in ("error", "warning"):
            problems["log"].append(params["entry"].get("text", ""))
        elif method == "Network.requestWillBeSent":
            url = params["request"]["url"]
            if not url.startswith(("file:", "data:", "about:")):
                problems["network"].append(url)
    return problems


def screenshot(page: DevTools) -> np.ndarray:
    """The viewport (1280 x 2000 CSS px at scale 1) as an RGB(A) float array."""
    data = page.call("Page.captureScreenshot", format="png")["data"]
    return np.asarray(mpimg.imread(io.BytesIO(base64.b64decode(data)), format="png"))


def colour_mask(image: np.ndarray, rgb: tuple[int, int, int], tol: int = 3) -> np.ndarray:
    pixels = np.rint(image[..., :3] * 255).astype(int)
    return np.all(np.abs(pixels - np.asarray(rgb)) <= tol, axis=-1)


@needs_chromium
def test_helpers_catch_console_errors_and_network(tmp_path: Path) -> None:
    """The checks below can fail: a page with a console error, an exception and a remote image
    is caught on every count."""
    bad = tmp_path / "bad.html"
    bad.write_text(
        "<!DOCTYPE html><html><head><link rel='icon' href='data:,'></head><body>"
        "<img src='http://192.0.2.1/x.png'>"
        "<script>console.error('boom'); undefinedFunction();</script></body></html>"
    )
    with chromium_page() as page:
        problems = open_report(page, bad)
    assert problems["console"] and "boom" in problems["console"][0]
    assert problems["exceptions"]
    assert problems["network"] == ["http://192.0.2.1/x.png"]


@needs_chromium
@pytest.mark.parametrize("batch", ["built_report", "hostile_batch", "failed_batch", "empty_batch"])
def test_report_in_chromium(batch: str, request: pytest.FixtureRequest) -> None:
    """The batch's report, the one with markup in its inputs, an all-failure and an empty one."""
    found = Path(request.getfixturevalue(batch))
    report = found if found.suffix == ".html" else build_report(found)
    with chromium_page() as page:
        problems = open_report(page, report)
        assert problems == {"console": [], "exceptions": [], "log": [], "network": []}
        assert page.evaluate("document.querySelectorAll('script').length") == 0
        body = page.evaluate("document.body.innerText")
        if batch == "hostile_batch":
            assert "<script>alert(1)</script>" in body
        rect = page.evaluate(
            "(() => { const r = document.getElementById('headline-table')"
            ".getBoundingClientRect(); return [r.top, r.bottom, r.left, r.right]; })()"
        )
        images_ok = page.evaluate(
            "Array.from(document.images).every(i => i.complete && i.naturalWidth > 0)"
        )
        n_images = page.evaluate("document.images.length")
        numbers = page.evaluate(
            # the conditions box's and the caveats' numbers: check_boxes, below
            "Array.from(document.querySelectorAll('[data-summary]'))"
            ".filter(e => !e.closest('#conditions, #caveats')).map(e => ["
            "e.dataset.summary, e.innerText, e.closest('#headline-table') !== null,"
            " e.getBoundingClientRect().bottom])"
        )
        conditions = page.evaluate(
            "(() => { const c = document.getElementById('conditions'); return c && "
            "[c.innerText, c.getBoundingClientRect().top]; })()"
        )
        widths = page.evaluate(
            "Array.from(document.querySelectorAll('img.worst-figure')).map(i => i.naturalWidth)"
        )
        n_worst = page.evaluate("document.querySelectorAll('section.encounter').length")
        shot = screenshot(page)
        if widths:
            zoomed = open_full_size(page)
    top, bottom, left, right = rect
    summary = json.loads((report.parent / "summary.json").read_text())
    check_numbers(summary, numbers)
    check_boxes(report)  # every number of the conditions box and the caveats, against its source
    assert conditions is not None, "no conditions box"
    text, conditions_top = conditions
    for label in (
        "Encounter model",
        "One encounter",
        "Surveillance",
        "Wind and turbulence",
        "Planner",
        "Encounters",
    ):
        assert label in text, label
    assert conditions_top < top  # the conditions box leads the headline
    assert len(widths) == 2 * n_worst and all(w >= 1000 for w in widths), widths
    if batch == "built_report":
        assert n_worst == 4
    if widths:
        natural, shown, position = zoomed
        assert shown == natural and position == "fixed"
    assert 0 <= top < bottom <= WINDOW_HEIGHT_PX, rect
    assert images_ok and n_images >= 4
    if batch in ("failed_batch", "empty_batch"):
        assert "there are no statistics" in body
    assert shot.shape[:2] == (WINDOW_HEIGHT_PX, 1280)
    mask = colour_mask(shot, HEADLINE_RGB)
    rows, cols = np.nonzero(mask)
    # The headline table's background fills most of its box, in the upper part of the page.
    box_area = (bottom - top) * (right - left)
    assert mask.sum() > 0.3 * box_area, (mask.sum(), box_area)
    assert rows.min() >= top - 2 and rows.max() <= bottom + 2
    assert cols.min() >= left - 2 and cols.max() <= right + 2
    assert rows.max() < WINDOW_HEIGHT_PX * 0.75


def check_numbers(summary: dict[str, Any], numbers: list[list[Any]]) -> None:
    """Every number the page tags with a summary.json path outside the conditions box and the
    caveats shows that value, in the headline table, above the fold; the headline shows every
    equipage's counts, and for a sample their probabilities with intervals."""
    from reports.headline import lookup

    for path, text, in_headline, bottom in numbers:
        assert shown_equals(text, lookup(summary, path)), (path, text)
        assert in_headline and bottom <= WINDOW_HEIGHT_PX, (path, bottom)
    shown = {path for path, *_ in numbers}
    # every equipage's counts; for a sample also P(NMAC) and P(LoWC) with its interval (a
    # batch of chosen files states counts, no probabilities)
    sampled = summary.get("sampled") is not False
    for eq in summary["equipages"]:
        want = ["n_nmac", "n_lowc", *(["p_nmac", "p_lowc", "p_lowc_ci95"] if sampled else [])]
        missing = [k for k in want if f"equipages/{eq}/{k}" not in shown]
        assert not missing, (eq, missing)


def open_full_size(page: DevTools) -> tuple[int, float, str]:
    """Follow the first zoomable figure's own link (its anchor, as a click does): its (natural
    width, width shown, CSS position) then. Before, the page showed it smaller."""
    before = page.evaluate(
        "(() => { const i = document.querySelector('figure.zoom img');"
        " return [i.naturalWidth, i.getBoundingClientRect().width]; })()"
    )
    assert before[1] < before[0], f"shown {before[1]} px of {before[0]} before opening"
    page.evaluate("document.querySelector('figure.zoom a.open').click()")
    return tuple(
        page.evaluate(
            "(() => { const f = document.querySelector('figure.zoom');"
            " const i = f.querySelector('img');"
            " return [i.naturalWidth, i.getBoundingClientRect().width,"
            " getComputedStyle(f).position];"
            " })()"
        )
    )


def test_the_number_check_can_fail() -> None:
    summary = {
        "equipages": {
            "none": {
                "p_lowc": 0.5,
                "p_lowc_ci95": [0.2, 0.8],
                "p_nmac": 0.1,
                "n_nmac": 1,
                "n_lowc": 5,
            }
        }
    }
    good = [
        ["equipages/none/p_lowc", "0.5", True, 100],
        ["equipages/none/p_lowc_ci95", "[0.2, 0.8]", True, 100],
        ["equipages/none/p_nmac", "0.1", True, 100],
        ["equipages/none/n_nmac", "1", True, 100],
        ["equipages/none/n_lowc", "5", True, 100],
    ]
    check_numbers(summary, good)
    for bad in (
        ["equipages/none/p_lowc", "0.6", True, 100],
        ["equipages/none/p_lowc", "0.5", False, 100],
        ["equipages/none/p_lowc", "0.5", True, WINDOW_HEIGHT_PX + 1],
    ):
        with pytest.raises(AssertionError):
            check_numbers(summary, [bad, *good[1:]])
    with pytest.raises(AssertionError, match="none"):
        check_numbers(summary, good[1:])  # no P(LoWC) shown
    files = {**summary, "sampled": False}  # a batch of chosen files: the counts suffice
    check_numbers(files, good[3:])
    with pytest.raises(AssertionError, match="n_lowc"):
        check_numbers(files, good[3:4])


@needs_chromium
def test_encounter_page_in_chromium(flown_run: Path) -> None:
    with chromium_page() as page:
        problems = open_report(page, flown_run / "encounter.html")
        assert problems == {"console": [], "exceptions": [], "log": [], "network": []}
        assert page.evaluate("document.querySelectorAll('script').length") == 0
        widths = page.evaluate("Array.from(document.images).map(i => i.complete && i.naturalWidth)")
        text = page.evaluate("document.getElementById('conditions').innerText")
        natural, shown, position = open_full_size(page)
    assert len(widths) == 2 and all(w >= 1000 for w in widths), widths
    assert "Surveillance" in text and "head-on.toml" in text
    assert shown == natural and position == "fixed"
