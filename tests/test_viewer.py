"""``hdfrms view``: the plot panel's data, bad logs, the loopback-only server and an
end-to-end check in headless Chromium with the URL's token (issues 9 and 16). The playback
logic and the Studio plugin: ``tests/test_viewer_playback.py``; the server's guard:
``tests/test_viewer_security.py``."""

from __future__ import annotations

import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from hdfrms_mj.cli import main
from hdfrms_mj.outputs.run_log import load_run_log
from hdfrms_mj.viewer.panel import families

HDFRMS = [sys.executable, "-m", "hdfrms_mj.cli"]
CHROMIUM, CHROMEDRIVER = shutil.which("chromium"), shutil.which("chromedriver")


# -- the plot panel's data ------------------------------------------------------------------

def test_the_panel_offers_every_series_family_the_log_holds(short_log):
    log = load_run_log(short_log)
    fams = {f.name: f for f in families(log)}
    assert list(fams) == ["joint errors", "modal coordinates", "load pressures",
                          "valve currents"]
    e = fams["joint errors"]
    err = np.asarray(log["theta"]) - np.asarray(log["theta_ref"])
    assert e.y.shape[0] == 3
    np.testing.assert_allclose(e.y.max(axis=1), err.max(axis=0))
    np.testing.assert_allclose(fams["valve currents"].y.min(axis=1),
                               1e3 * np.asarray(log["current"]).min(axis=0))


# -- bad input ------------------------------------------------------------------------------

def _listening_ports() -> set[tuple[str, int]]:
    """(address, port) of every TCP socket listening on this machine (Linux /proc)."""
    found = set()
    for name, width in (("/proc/net/tcp", 8), ("/proc/net/tcp6", 32)):
        if not os.path.exists(name):
            continue
        for line in Path(name).read_text().splitlines()[1:]:
            fields = line.split()
            address, port = fields[1].split(":")
            if fields[3] != "0A":  # LISTEN
                continue
            raw = bytes.fromhex(address)
            if width == 8:
                host = socket.inet_ntop(socket.AF_INET, raw[::-1])
            else:
                words = b"".join(raw[i:i + 4][::-1] for i in range(0, 16, 4))
                host = socket.inet_ntop(socket.AF_INET6, words)
            found.add((host, int(port, 16)))
    return found


def _view(*args, env=None):
    return subprocess.Popen([*HDFRMS, "view", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["missing", "truncated", "foreign", "ragged", "badmodel"])
def test_a_bad_log_ends_with_one_line_and_no_server(tmp_path, short_log, kind, capsys):
    path = tmp_path / f"{kind}.npz"
    if kind == "truncated":
        data = short_log.read_bytes()
        path.write_bytes(data[: len(data) // 2])
    elif kind == "foreign":
        np.savez(path, images=np.zeros((4, 8, 8)), labels=np.arange(4))
    elif kind in ("ragged", "badmodel"):
        log = dict(np.load(short_log))
        if kind == "ragged":
            log["qpos"] = log["qpos"][:-5]
        else:
            log["model_xml"] = np.array("<mujoco><worldbody><body></mujoco>")
        np.savez(path, **log)
    if kind == "missing":  # the real process: its exit code and its one line
        proc = _view(str(path), "--no-browser")
        out, err = proc.communicate(timeout=60)
        code = proc.returncode
    else:  # the same command in this process (a second's start-up less each)
        code = main(["view", str(path), "--no-browser"])
        out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1, err
    assert lines[0].startswith("hdfrms: error: ") and str(path) in lines[0]
    expected = {"missing": "no such run log", "truncated": "not a readable run log",
                "foreign": "not an hdfrms run log", "ragged": "qpos has shape",
                "badmodel": "does not compile"}[kind]
    assert expected in lines[0]
    # it never announced a server, and it exited (a server would still be serving); other
    # processes on a shared machine may open ports meanwhile, so no port count is compared
    assert "hdfrms view:" not in out


@pytest.mark.parametrize("args,expected", [
    (["--host", "nosuchhost.invalid"], "cannot listen there"),
    (["--port", "70000"], "is not a port number"),
    (["--port", "eighty"], "is not an integer"),
])
def test_bad_host_or_port_ends_with_one_line(short_log, args, expected, capsys):
    code = main(["view", str(short_log), "--no-browser", *args])
    out, err = capsys.readouterr()
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert expected in err and "hdfrms view:" not in out


# -- the server -----------------------------------------------------------------------------

def _start(log, *args, env=None):
    """(process, line, url) of a running ``hdfrms view``, once it has printed its URL. Studio
    saves its window layout under HOME: a fresh one each time, the user's is left alone."""
    env = env or dict(os.environ, HOME=tempfile.mkdtemp(prefix="hdfrms-view-home-"))
    proc = _view(str(log), "--no-browser", "--paused", *args, env=env)
    deadline = time.monotonic() + 60
    line = ""
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if "hdfrms view:" in line or proc.poll() is not None:
            break
    match = re.search(r"http://\S+/\?token=[\w-]+", line)
    if not match:
        proc.kill()
        raise AssertionError(f"no URL printed: {line!r} {proc.stderr.read()}")
    return proc, line, match.group(0)


def _port(url: str) -> int:
    return int(re.match(r"http://[^/]*:(\d+)/", url).group(1))


def _stop(proc) -> int:
    proc.send_signal(signal.SIGINT)
    try:
        return proc.wait(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()


@pytest.mark.slow
def test_the_server_listens_on_loopback_only_and_ctrl_c_stops_it(short_log):
    proc, line, url = _start(short_log)
    try:
        assert "loopback only" in line
        port = _port(url)
        listening = {host for host, p in _listening_ports() if p == port}
        assert listening == {"127.0.0.1"}, listening
        with urllib.request.urlopen(url, timeout=20) as page:
            assert page.status == 200 and b"<html" in page.read(4096).lower()
        # a second viewer on the same port: one line, no second server
        taken = _view(str(short_log), "--no-browser", "--port", str(port))
        _, err = taken.communicate(timeout=60)
        assert taken.returncode == 2 and len(err.strip().splitlines()) == 1
        assert "already in use" in err
        others = [a for a in _own_addresses() if not a.startswith("127.")]
        for address in others:  # a non-loopback address of this machine is refused
            with pytest.raises(OSError):
                socket.create_connection((address, port), timeout=2).close()
    finally:
        code = _stop(proc)
    assert code == 0
    assert port not in {p for _, p in _listening_ports()}


@pytest.mark.slow
def test_another_host_is_taken_only_when_asked_and_the_warning_says_so(short_log):
    proc, line, url = _start(short_log, "--host", "0.0.0.0")
    try:
        assert "listening on 0.0.0.0" in line and "unencrypted" in line
        port = _port(url)
        assert ("0.0.0.0", port) in _listening_ports()
    finally:
        assert _stop(proc) == 0


def _own_addresses() -> list[str]:
    try:
        out = subprocess.run(["hostname", "-I"], capture_output=True, text=True,
                             timeout=5).stdout
    except (OSError, subprocess.SubprocessError):
        return []
    return [a for a in out.split() if ":" not in a]


# -- end to end in headless Chromium --------------------------------------------------------

def _browser():
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        webdriver = None
    if webdriver is None or not (CHROMIUM and CHROMEDRIVER):
        if os.environ.get("CI"):
            pytest.fail("CI must have selenium, chromium and chromedriver (see .ci/run)")
        pytest.skip("needs selenium and Debian's chromium + chromium-driver")
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu",
                "--enable-unsafe-swiftshader", "--use-angle=swiftshader", "--no-first-run",
                "--disable-background-networking", "--disable-component-update",
                "--disable-sync", "--window-size=1000,700",
                f"--force-device-scale-factor={SCALE}"):
        opts.add_argument(arg)
    return webdriver.Chrome(service=Service(CHROMEDRIVER), options=opts)


def _shot(driver) -> np.ndarray:
    from io import BytesIO

    from PIL import Image

    return np.asarray(Image.open(BytesIO(driver.get_screenshot_as_png())).convert("RGB"),
                      dtype=np.int16)


def _near(image: np.ndarray, rgb, tol: int = 40) -> int:
    return int(np.sum(np.all(np.abs(image - np.array(rgb)) < tol, axis=-1)))


def _changed(a: np.ndarray, b: np.ndarray) -> float:
    """Fraction of pixels that differ by more than 30 levels in some channel."""
    return float(np.any(np.abs(a - b) > 30, axis=-1).mean())


PAYLOAD_RED = (200, 20, 20)
# Chromium renders at half resolution (software WebGL: a screenshot of the live 3D view takes
# 2 s so, 7 s at full size); the payload's sphere then covers about 20 pixels at the first
# frame, 50 after the seek
SCALE = 0.5
RED_PIXELS = 8
TRACE_COLOURS = ((76, 114, 176), (221, 132, 82), (85, 168, 104))  # ImPlot's first three


@pytest.mark.slow
def test_the_browser_shows_the_run_seeks_from_the_plot_and_shows_the_panel(short_log, tmp_path):
    started = time.monotonic()
    env = dict(os.environ, HOME=str(tmp_path))  # Studio's saved window layout starts fresh
    proc, _, url = _start(short_log, env=env)
    driver = None
    try:
        driver = _browser()
        driver.get(url.split("?")[0])  # without the token: refused, no page
        assert "403 Forbidden" in driver.find_element("tag name", "body").text
        driver.get(url)
        # the page's own requests (scripts, WASM, model, WebSockets) carry the cookie
        # (read until it shows: a loaded machine has been seen to return from get() first)
        cookie, deadline = None, time.monotonic() + 15
        while cookie is None and time.monotonic() < deadline:
            cookie = driver.get_cookie(f"hdfrms_view_{_port(url)}")
            time.sleep(0 if cookie else 0.2)
        assert cookie and cookie["value"] == url.split("token=")[1], "no cookie within 15 s"
        assert cookie["httpOnly"] and cookie["sameSite"] == "Strict"
        w, h = driver.execute_script("return [window.innerWidth, window.innerHeight]")
        # The 3D view: right of Studio's Options pane, above our panel (placed at 0.58 h).
        def view_of(image):  # (fractions of the image: SCALE device pixels per CSS pixel)
            ih, iw = image.shape[:2]
            return image[int(0.06 * ih):int(0.56 * ih), int(0.2 * iw):int(0.95 * iw)]

        # Wait for a rendered, non-blank and settled 3D view of the first frame.
        previous, first = None, None
        while time.monotonic() - started < 75:
            image = _shot(driver)
            view = view_of(image)
            rendered = view.std() > 10 and _near(view, PAYLOAD_RED) > RED_PIXELS
            # settled: Filament's dithering aside, no pixel moved since the last shot
            if rendered and previous is not None and _changed(view, previous) < 1e-3:
                first = image
                break
            previous = view if rendered else None
            time.sleep(1.0)
        assert first is not None, "no rendered, settled 3D view within 75 s"

        ih, iw = first.shape[:2]
        panel = first[int(0.6 * ih):int(0.88 * ih), int(0.2 * iw):int(0.8 * iw)]
        for colour in TRACE_COLOURS:  # the three joint-error traces
            assert _near(panel, colour, 30) > 20, colour

        # Click in the middle of the plot: the run seeks there and the view changes.
        from selenium.webdriver.common.actions.action_builder import ActionBuilder

        actions = ActionBuilder(driver)
        actions.pointer_action.move_to_location(int(0.5 * w), int(0.8 * h))
        actions.pointer_action.click()
        actions.perform()
        changed = None
        while time.monotonic() - started < 110:
            image = _shot(driver)
            if _changed(view_of(image), view_of(first)) > 0.005:
                changed = image
                break
            time.sleep(1.0)
        assert changed is not None, "the 3D view did not change after seeking"
        assert _near(view_of(changed), PAYLOAD_RED) > RED_PIXELS  # still the arm, moved
    finally:
        if driver is not None:
            driver.quit()
        code = _stop(proc)
    assert code == 0
    assert time.monotonic() - started < 120
