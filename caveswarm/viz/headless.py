"""Headless Chromium driven over the DevTools protocol (a pipe, no port, no network).

For the viewer's browser tests and its benchmark: open a local page, collect console errors
and every request it makes, evaluate JavaScript, take screenshots. Debian's `chromium`
(/usr/bin/chromium) is what this is tested with; nothing is downloaded.

The protocol over `--remote-debugging-pipe`: JSON messages separated by NUL bytes, commands
written to the browser's fd 3, replies and events read from its fd 4.
"""

from __future__ import annotations

import base64
import json
import os
import queue
import shutil
import subprocess
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from caveswarm.errors import CaveswarmError

# Software WebGL (SwiftShader through ANGLE): no GPU here; and no background traffic.
FLAGS = (
    "--headless",
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--no-default-browser-check",
    "--disable-extensions",
    "--hide-scrollbars",
    "--mute-audio",
)


def find_chromium() -> str | None:
    """Path of a Chromium executable ($CHROMIUM, then chromium on PATH), or None."""
    for name in (os.environ.get("CHROMIUM"), "chromium", "chromium-browser"):
        if name and (path := shutil.which(name)):
            return path
    return None


class Browser:
    """One headless Chromium with one page. Use as a context manager."""

    def __init__(self, width: int = 1280, height: int = 800, executable: str | None = None):
        exe = executable or find_chromium()
        if exe is None:
            raise CaveswarmError("no Chromium found (apt-get install chromium, or set CHROMIUM)")
        self.width, self.height = width, height
        self._profile = tempfile.mkdtemp(prefix="caveswarm-chromium-")
        to_browser_r, self._to_browser = os.pipe()
        self._from_browser, from_browser_w = os.pipe()
        # The browser reads commands on its fd 3 and writes on its fd 4.
        self._proc = subprocess.Popen(
            [
                exe,
                *FLAGS,
                f"--user-data-dir={self._profile}",
                f"--window-size={width},{height}",
                "--remote-debugging-pipe",
                "about:blank",
            ],  # fmt: skip
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            pass_fds=(3, 4),
            preexec_fn=_dup_to(to_browser_r, from_browser_w),
        )
        os.close(to_browser_r)
        os.close(from_browser_w)
        self._id = 0
        self._replies: dict[int, queue.Queue] = {}
        self._lock = threading.Lock()
        self.events: list[dict[str, Any]] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        self.session = self._attach()

    # -- protocol --------------------------------------------------------------------------
    def _read(self) -> None:
        buf = b""
        with os.fdopen(self._from_browser, "rb", buffering=0) as f:
            while chunk := f.read(1 << 16):
                buf += chunk
                while b"\0" in buf:
                    raw, buf = buf.split(b"\0", 1)
                    msg = json.loads(raw)
                    if "id" in msg:
                        with self._lock:
                            q = self._replies.get(msg["id"])
                        if q is not None:
                            q.put(msg)
                    else:
                        self.events.append(msg)

    def call(self, method: str, params: dict | None = None, session: str | None = None,
             timeout_s: float = 60.0) -> dict[str, Any]:  # fmt: skip
        """Send one command and wait for its reply; a protocol error raises."""
        with self._lock:
            self._id += 1
            mid = self._id
            q: queue.Queue = queue.Queue()
            self._replies[mid] = q
        msg = {"id": mid, "method": method, "params": params or {}}
        if session is not None:
            msg["sessionId"] = session
        os.write(self._to_browser, json.dumps(msg).encode() + b"\0")
        try:
            reply = q.get(timeout=timeout_s)
        except queue.Empty:
            raise CaveswarmError(f"chromium did not answer {method} in {timeout_s} s") from None
        finally:
            with self._lock:
                self._replies.pop(mid, None)
        if "error" in reply:
            raise CaveswarmError(f"chromium: {method}: {reply['error'].get('message')}")
        return reply.get("result", {})

    def page(self, method: str, params: dict | None = None, **kw) -> dict[str, Any]:
        return self.call(method, params, session=self.session, **kw)

    def _attach(self) -> str:
        targets = self.call("Target.getTargets")["targetInfos"]
        target = next(t["targetId"] for t in targets if t["type"] == "page")
        session = self.call("Target.attachToTarget", {"targetId": target, "flatten": True})[
            "sessionId"
        ]
        for domain in ("Page", "Runtime", "Log", "Network"):
            self.call(f"{domain}.enable", session=session)
        self.call(
            "Emulation.setDeviceMetricsOverride",
            {"width": self.width, "height": self.height, "deviceScaleFactor": 1, "mobile": False},
            session=session,
        )
        # Offline: a page that reaches for the network gets nothing (and the test sees it).
        self.call(
            "Network.emulateNetworkConditions",
            {"offline": True, "latency": 0, "downloadThroughput": -1, "uploadThroughput": -1},
            session=session,
        )
        return session

    # -- what tests use --------------------------------------------------------------------
    def open(self, path: str | os.PathLike, ready: str, timeout_s: float = 120.0) -> float:
        """Load a local file and wait until the JavaScript expression `ready` is true (or
        `window.caveswarmViewer.error` is set); returns the seconds it took from navigation."""
        url = Path(path).resolve().as_uri()
        t0 = time.perf_counter()
        self.page("Page.navigate", {"url": url})
        expr = (
            "(() => { const a = window.caveswarmViewer; "
            f"return !!({ready}) || !!(a && a.error); }})()"
        )
        last_error = ""
        while time.perf_counter() - t0 < timeout_s:
            try:
                if self.evaluate(expr):
                    return time.perf_counter() - t0
            except CaveswarmError as e:  # between documents while navigating: ask again
                last_error = f"; last evaluation: {e}"
            time.sleep(0.02)
        raise CaveswarmError(f"{url} not ready ({ready}) after {timeout_s} s{last_error}")

    def evaluate(self, expression: str, timeout_s: float = 120.0) -> Any:
        """Value of a JavaScript expression (promises awaited); a thrown error raises."""
        r = self.page(
            "Runtime.evaluate",
            {"expression": expression, "returnByValue": True, "awaitPromise": True},
            timeout_s=timeout_s,
        )
        if "exceptionDetails" in r:
            raise CaveswarmError(f"page: {r['exceptionDetails'].get('text')}: {expression[:80]}")
        return r["result"].get("value")

    def screenshot(self, path: str | os.PathLike) -> Path:
        png = self.page("Page.captureScreenshot", {"format": "png"})["data"]
        path = Path(path)
        path.write_bytes(base64.b64decode(png))
        return path

    def console_errors(self) -> list[str]:
        """Errors the page reported: uncaught exceptions, console.error, and log entries of
        level error (failed loads among them)."""
        out = []
        for e in list(self.events):
            m, p = e.get("method"), e.get("params", {})
            if m == "Runtime.exceptionThrown":
                d = p["exceptionDetails"]
                out.append(d.get("exception", {}).get("description") or d.get("text", ""))
            elif m == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
                out.append(
                    " ".join(str(a.get("value", a.get("description", ""))) for a in p["args"])
                )
            elif m == "Log.entryAdded" and p["entry"].get("level") == "error":
                out.append(p["entry"].get("text", ""))
        return out

    def requests(self) -> list[str]:
        """Every URL the page asked for."""
        return [e["params"]["request"]["url"] for e in list(self.events)
                if e.get("method") == "Network.requestWillBeSent"]  # fmt: skip

    # -- lifetime --------------------------------------------------------------------------
    def close(self) -> None:
        try:
            self.call("Browser.close", timeout_s=10.0)
        except (CaveswarmError, OSError):
            pass
        try:
            self._proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait()
        for fd in (self._to_browser,):
            try:
                os.close(fd)
            except OSError:
                pass
        shutil.rmtree(self._profile, ignore_errors=True)

    def __enter__(self) -> Browser:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _dup_to(read_fd: int, write_fd: int):
    """In the child: the browser's fd 3 reads our commands, fd 4 writes its replies."""

    def setup() -> None:
        r, w = os.dup(read_fd), os.dup(write_fd)  # above 4, so the dup2s cannot clobber them
        os.dup2(r, 3)
        os.dup2(w, 4)
        os.close(r)
        os.close(w)

    return setup
