"""Open a page in headless Chromium and report what a reader would see: each image's natural size,
every resource the page fetched, console errors and uncaught exceptions, and a screenshot.

Chromium is driven through the DevTools protocol over ``--remote-debugging-pipe`` (JSON messages
ending in NUL on file descriptors 3 and 4), so no package beyond the browser is needed. The
browser runs without network, sandbox or GPU, in a fresh profile.
"""

from __future__ import annotations

import base64
import json
import os
import select
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path

from doe.report.pdf import FLAGS, find_browser

__all__ = ["PageReport", "find_browser", "open_page"]
IMAGES = ("JSON.stringify(Array.from(document.images).map(i => ({src: i.src.slice(0, 40), "
          "complete: i.complete, width: i.naturalWidth, height: i.naturalHeight})))")


@dataclass
class PageReport:
    """What opening a page gave."""

    url: str
    images: list[dict] = field(default_factory=list)
    requests: list[str] = field(default_factory=list)  # every URL the page asked for
    errors: list[str] = field(default_factory=list)  # console errors, exceptions, failed loads

    def outside(self) -> list[str]:
        """Requests for anything but the page itself and data: URIs."""
        return [u for u in self.requests if u != self.url and not u.startswith("data:")]


class _Pipe:
    """One DevTools session over the browser's pipe."""

    def __init__(self, proc: subprocess.Popen, write_fd: int, read_fd: int) -> None:
        self.proc, self.write_fd, self.read_fd = proc, write_fd, read_fd
        self.buffer, self.events, self.next_id = b"", [], 0

    def _message(self, deadline: float) -> dict:
        while b"\0" not in self.buffer:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([self.read_fd], [], [], left)[0]:
                raise TimeoutError("the browser did not answer")
            chunk = os.read(self.read_fd, 1 << 20)
            if not chunk:
                raise RuntimeError("the browser closed its pipe")
            self.buffer += chunk
        raw, self.buffer = self.buffer.split(b"\0", 1)
        return json.loads(raw)

    def call(self, method: str, params: dict | None = None, session: str | None = None,
             timeout: float = 60) -> dict:
        self.next_id += 1
        message = {"id": self.next_id, "method": method, "params": params or {}}
        if session:
            message["sessionId"] = session
        os.write(self.write_fd, json.dumps(message).encode() + b"\0")
        deadline = time.monotonic() + timeout
        while True:
            reply = self._message(deadline)
            if reply.get("id") == self.next_id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply.get("result", {})
            self.events.append(reply)

    def wait_for(self, event: str, timeout: float = 60) -> None:
        deadline = time.monotonic() + timeout
        while not any(e.get("method") == event for e in self.events):
            self.events.append(self._message(deadline))


def open_page(browser: str, page: Path, profile: Path, screenshot: Path | None = None
              ) -> PageReport:
    """Load ``page`` (a file) in ``browser`` with a fresh profile in ``profile``; return what it
    loaded, and save a full-page PNG screenshot to ``screenshot``."""
    to_browser, from_us = os.pipe()
    to_us, from_browser = os.pipe()

    def fds() -> None:  # the browser reads commands on fd 3 and writes replies on fd 4
        commands, replies = os.dup(to_browser), os.dup(from_browser)  # above 4 either way
        os.dup2(commands, 3)
        os.dup2(replies, 4)

    proc = subprocess.Popen([browser, *FLAGS, "--window-size=1280,900",
                             f"--user-data-dir={profile}",
                             "--remote-debugging-pipe", "about:blank"],
                            preexec_fn=fds, close_fds=False,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(to_browser)
    os.close(from_browser)
    pipe = _Pipe(proc, from_us, to_us)
    url = page.resolve().as_uri()
    report = PageReport(url)
    try:
        target = pipe.call("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = pipe.call("Target.attachToTarget", {"targetId": target, "flatten": True}
                            )["sessionId"]
        for domain in ("Page", "Network", "Runtime", "Log"):
            pipe.call(f"{domain}.enable", session=session)
        pipe.events.clear()
        pipe.call("Page.navigate", {"url": url}, session)
        pipe.wait_for("Page.loadEventFired")
        images = pipe.call("Runtime.evaluate", {"expression": IMAGES, "returnByValue": True},
                           session)["result"]["value"]
        report.images = json.loads(images)
        if screenshot is not None:
            size = pipe.call("Page.getLayoutMetrics", session=session)["cssContentSize"]
            shot = pipe.call("Page.captureScreenshot", {
                "format": "png", "captureBeyondViewport": True,
                "clip": {"x": 0, "y": 0, "width": size["width"], "height": size["height"],
                         "scale": 1}}, session)
            screenshot.write_bytes(base64.b64decode(shot["data"]))
        pipe.call("Runtime.evaluate", {"expression": "1"}, session)  # flush pending events
    finally:
        try:
            pipe.call("Browser.close", timeout=10)
        except (RuntimeError, TimeoutError, OSError):
            pass
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        os.close(from_us)
        os.close(to_us)
    for e in pipe.events:
        params = e.get("params", {})
        match e.get("method"):
            case "Network.requestWillBeSent":
                report.requests.append(params["request"]["url"])
            case "Network.loadingFailed":
                report.errors.append(f"failed to load: {params.get('errorText')}")
            case "Runtime.consoleAPICalled" if params.get("type") in ("error", "assert"):
                report.errors.append("console: " + " ".join(
                    str(a.get("value", a.get("description"))) for a in params.get("args", [])))
            case "Runtime.exceptionThrown":
                report.errors.append(f"exception: {params['exceptionDetails'].get('text')}")
            case "Log.entryAdded" if params["entry"].get("level") == "error":
                report.errors.append(f"log: {params['entry'].get('text')}")
    return report
