"""Headless Chromium driven through the DevTools protocol over a pipe
(`--remote-debugging-pipe`: JSON messages ending in NUL on file descriptors 3 and 4), so that
no driver, websocket or package beyond the standard library is needed: what renders the replay
pages (replay.py's `--screenshot`) and what tests them (tests/test_replay.py).

The browser is Debian's `chromium` (`apt-get install chromium`), or the one `CHROMIUM` names.
It runs as it can as root: headless, no sandbox, a new empty profile, no background
networking, WebGL through SwiftShader (software, no GPU)."""

import base64
import json
import os
import shutil
import subprocess
import tempfile
import threading
import time
from pathlib import Path

from .fmu import HarnessError

CANDIDATES = ("chromium", "chromium-browser", "google-chrome-stable", "google-chrome")
INSTALL = ("install Debian's Chromium (as root: apt-get update && apt-get install -y chromium), "
           "or set CHROMIUM to a Chrome/Chromium executable")

# Flags that work as root on a machine without a display, GPU or network. WebGL runs on
# SwiftShader (--use-angle=swiftshader; newer Chromium wants --enable-unsafe-swiftshader for it).
FLAGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
    "--disable-quic", "--no-first-run", "--no-default-browser-check", "--disable-background-networking",
    "--disable-component-update", "--disable-sync", "--disable-extensions", "--disable-default-apps",
    "--disable-dev-shm-usage", "--mute-audio", "--hide-scrollbars", "--remote-debugging-pipe",
]


class BrowserUnavailable(HarnessError):
    """No Chromium to run (with how to install one)."""


class BrowserError(HarnessError):
    """The browser failed or did not answer in time."""


def find_chromium() -> str:
    env = os.environ.get("CHROMIUM")
    if env:
        if not (shutil.which(env) or Path(env).is_file()):
            raise BrowserUnavailable(f"CHROMIUM={env} is not an executable: {INSTALL}")
        return shutil.which(env) or env
    for name in CANDIDATES:
        path = shutil.which(name)
        if path:
            return path
    raise BrowserUnavailable(f"no Chromium found ({', '.join(CANDIDATES)} not on PATH): {INSTALL}")


class Chromium:
    """One headless browser; `page()` opens a tab. Use as a context manager."""

    def __init__(self, width=1280, height=800, executable=None, timeout=60.0):
        self.timeout = timeout
        self.width, self.height = width, height
        exe = executable or find_chromium()
        self.profile = tempfile.mkdtemp(prefix="amfmu-chromium-")
        self.log = open(Path(self.profile) / "chromium.log", "w+b")  # closed in close()
        to_r, self._to_w = os.pipe()
        self._from_r, from_w = os.pipe()
        cmd = [exe, *FLAGS, f"--user-data-dir={self.profile}", f"--window-size={width},{height}", "about:blank"]

        def pipes_on_3_and_4():
            # in the child: Chromium reads commands on fd 3 and writes on fd 4 (dup first: the
            # pipes may be 3 or 4 themselves); os.dup2 makes them inheritable, the rest is not
            a, b = os.dup(to_r), os.dup(from_w)
            os.dup2(a, 3)
            os.dup2(b, 4)

        try:
            self.proc = subprocess.Popen(cmd, preexec_fn=pipes_on_3_and_4, close_fds=False, stdin=subprocess.DEVNULL,
                                         stdout=self.log, stderr=self.log)
        finally:
            os.close(to_r)
            os.close(from_w)
        self._next = 0
        self._lock = threading.Lock()
        self._replies: dict[int, dict] = {}
        self._cond = threading.Condition()
        self.events: list[dict] = []
        self._closed = False
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        try:
            self.version = self.send("Browser.getVersion")
        except BrowserError:
            self.close()
            raise

    def _read(self):
        buf = b""
        while True:
            try:
                chunk = os.read(self._from_r, 1 << 16)
            except OSError:
                chunk = b""
            if not chunk:
                with self._cond:
                    self._closed = True
                    self._cond.notify_all()
                return
            buf += chunk
            while b"\0" in buf:
                msg, buf = buf.split(b"\0", 1)
                m = json.loads(msg)
                with self._cond:
                    if "id" in m:
                        self._replies[m["id"]] = m
                    else:
                        self.events.append(m)
                    self._cond.notify_all()

    def _stderr(self) -> str:
        try:
            self.log.flush()
            self.log.seek(0)
            return self.log.read().decode(errors="replace")[-3000:]
        except (OSError, ValueError):
            return ""

    def send(self, method, params=None, session=None, timeout=None):
        """One DevTools command; its result (or BrowserError with the protocol's message)."""
        with self._lock:
            self._next += 1
            mid = self._next
        msg = {"id": mid, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        try:
            os.write(self._to_w, json.dumps(msg).encode() + b"\0")
        except OSError as e:
            raise BrowserError(f"Chromium is gone ({e}):\n{self._stderr()}") from None
        deadline = time.monotonic() + (timeout or self.timeout)
        with self._cond:
            while mid not in self._replies:
                left = deadline - time.monotonic()
                if self._closed or left <= 0:
                    what = "exited" if self._closed else f"did not answer {method} within {timeout or self.timeout:g} s"
                    raise BrowserError(f"Chromium {what}:\n{self._stderr()}")
                self._cond.wait(min(left, 0.5))
            reply = self._replies.pop(mid)
        if "error" in reply:
            raise BrowserError(f"{method}: {reply['error'].get('message')} {reply['error'].get('data', '')}".strip())
        return reply.get("result", {})

    def wait_event(self, method, session=None, timeout=None, since=0):
        """The first event `method` (of `session`) at or after index `since` of self.events."""
        deadline = time.monotonic() + (timeout or self.timeout)
        with self._cond:
            while True:
                for e in self.events[since:]:
                    if e.get("method") == method and (session is None or e.get("sessionId") == session):
                        return e
                left = deadline - time.monotonic()
                if self._closed or left <= 0:
                    raise BrowserError(f"no {method} from Chromium within {timeout or self.timeout:g} s")
                self._cond.wait(min(left, 0.5))

    def page(self):
        return Page(self)

    def close(self):
        if getattr(self, "proc", None) is None:
            return
        try:
            if self.proc.poll() is None and not self._closed:
                try:
                    self.send("Browser.close", timeout=5)
                except BrowserError:
                    pass
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()  # the browser this object started, by its own handle
                self.proc.wait(timeout=10)
        finally:
            for fd in (self._to_w, self._from_r):
                try:
                    os.close(fd)
                except OSError:
                    pass
            self.log.close()
            shutil.rmtree(self.profile, ignore_errors=True)
            self.proc = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class Page:
    """One tab: its console errors, uncaught exceptions and requests are recorded."""

    def __init__(self, browser: Chromium):
        self.b = browser
        target = browser.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        self.session = browser.send("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
        for domain in ("Page", "Runtime", "Log", "Network"):
            self.send(f"{domain}.enable")
        self.send("Emulation.setDeviceMetricsOverride",
                  {"width": browser.width, "height": browser.height, "deviceScaleFactor": 1, "mobile": False})

    def send(self, method, params=None, timeout=None):
        return self.b.send(method, params, session=self.session, timeout=timeout)

    def _events(self, method):
        return [e["params"] for e in list(self.b.events) if e.get("sessionId") == self.session and e.get("method") == method]

    def open(self, url, timeout=None):
        since = len(self.b.events)
        r = self.send("Page.navigate", {"url": url})
        if r.get("errorText"):
            raise BrowserError(f"cannot open {url}: {r['errorText']}")
        self.b.wait_event("Page.loadEventFired", session=self.session, timeout=timeout, since=since)

    def evaluate(self, expression, timeout=None):
        """The value of a JavaScript expression (promises awaited); a thrown error raises."""
        r = self.send("Runtime.evaluate", {"expression": expression, "awaitPromise": True, "returnByValue": True},
                      timeout=timeout)
        if "exceptionDetails" in r:
            d = r["exceptionDetails"]
            raise BrowserError(f"{expression[:80]}: {d.get('exception', {}).get('description') or d.get('text')}")
        return r.get("result", {}).get("value")

    def wait_for(self, expression, timeout=30.0):
        deadline = time.monotonic() + timeout
        while True:
            if self.evaluate(expression):
                return
            if time.monotonic() > deadline:
                raise BrowserError(f"{expression} did not become true within {timeout:g} s")
            time.sleep(0.05)

    def screenshot(self) -> bytes:
        return base64.b64decode(self.send("Page.captureScreenshot", {"format": "png"}, timeout=120)["data"])

    def errors(self) -> list[str]:
        """Console errors, uncaught exceptions and error log entries, as text."""
        out = []
        for p in self._events("Runtime.consoleAPICalled"):
            if p.get("type") in ("error", "assert"):
                out.append("console: " + " ".join(str(a.get("value", a.get("description", ""))) for a in p.get("args", [])))
        for p in self._events("Runtime.exceptionThrown"):
            d = p.get("exceptionDetails", {})
            out.append("exception: " + (d.get("exception", {}).get("description") or d.get("text", "")))
        for p in self._events("Log.entryAdded"):
            e = p.get("entry", {})
            if e.get("level") == "error":
                out.append(f"log ({e.get('source')}): {e.get('text')} {e.get('url', '')}".strip())
        return out

    def requests(self) -> list[str]:
        """The URLs the page asked for (the page itself included)."""
        return [p["request"]["url"] for p in self._events("Network.requestWillBeSent")]


# what the page is asked to do before a screenshot: seek, then let two frames be drawn
SEEK = "(async () => {{ const s = window.replay.seek({t}); " \
       "await new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r))); return window.replay.state(); }})()"


def screenshot(html, png, t=None, width=1280, height=800) -> dict:
    """Renders the replay page `html` at time `t` (s; default its start) and writes `png`:
    {"path", "state" (window.replay.state()), "errors"}."""
    html, png = Path(html).resolve(), Path(png)
    with Chromium(width, height) as b:
        p = b.page()
        p.open(html.as_uri())
        p.wait_for("window.replay && window.replay.ready === true")
        state = p.evaluate(SEEK.format(t=json.dumps(t if t is not None else -1e300)))
        data = p.screenshot()
        errors = p.errors()
    png.parent.mkdir(parents=True, exist_ok=True)
    png.write_bytes(data)
    return {"path": png, "state": state, "errors": errors}
