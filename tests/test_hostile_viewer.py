"""``hdfrms view`` against hanging clients, and at rest (issue 31): 40 half-open connections
do not stop it answering a tokened request within 1 s; connections that never finish their
request are closed after ``IDLE_TIMEOUT_S``; with no page connected it takes next to no CPU;
it prints no "Model changed" line of Studio's."""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request

import pytest

from hdfrms_mj.viewer import serve as serve_module

pytestmark = pytest.mark.xdist_group("hostile_viewer")  # one server for the module

HDFRMS = [sys.executable, "-m", "hdfrms_mj.cli"]


@pytest.fixture(scope="module")
def server(run_log):
    """(process, url, port, the lines printed up to the URL) of ``hdfrms view``."""
    env = dict(os.environ, HOME=tempfile.mkdtemp(prefix="hdfrms-view-home-"))
    proc = subprocess.Popen([*HDFRMS, "view", str(run_log), "--no-browser"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    deadline, lines = time.monotonic() + 60, []
    while time.monotonic() < deadline and not any("hdfrms view:" in x for x in lines):
        line = proc.stdout.readline()
        if not line and proc.poll() is not None:
            break
        lines.append(line)
    match = re.search(r"http://127\.0\.0\.1:(\d+)/\?token=[\w-]+", "".join(lines))
    if not match:
        proc.kill()
        raise AssertionError(f"no URL: {lines!r} {proc.stderr.read()}")
    yield proc, match.group(0), int(match.group(1)), lines
    proc.send_signal(signal.SIGINT)
    try:
        assert proc.wait(timeout=20) == 0
    finally:
        if proc.poll() is None:
            proc.kill()


def _cpu_seconds(pid: int) -> float:
    fields = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


@pytest.mark.slow  # it watches the idle viewer's CPU time for seconds
@pytest.mark.skipif(not os.path.exists("/proc/self/stat"), reason="Linux /proc")
def test_an_idle_viewer_takes_next_to_no_cpu(server):
    """No page connected, playing: at most 3 % of a core over 5 s (6.5-8 % before, the sim
    loop's 250 syncs a second; 0.9-1.4 % measured here)."""
    proc = server[0]
    time.sleep(1.0)
    start, cpu = time.monotonic(), _cpu_seconds(proc.pid)
    time.sleep(5.0)
    share = (_cpu_seconds(proc.pid) - cpu) / (time.monotonic() - start)
    assert share < 0.03, f"{100 * share:.1f} % of a core while idle"


def test_no_model_changed_line_without_a_browser(server):
    assert not any("Model changed" in line for line in server[3]), server[3]


def _hang(port: int, count: int) -> list[socket.socket]:
    """``count`` connections: half send an unfinished request head, half send nothing."""
    socks = []
    for i in range(count):
        sock = socket.create_connection(("127.0.0.1", port), timeout=5)
        if i % 2:
            sock.sendall(f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n".encode())
        socks.append(sock)
    return socks


def test_a_tokened_request_is_answered_within_1_s_while_40_connections_hang(server):
    _, url, port, _ = server
    socks = _hang(port, 40)
    try:
        time.sleep(0.2)
        for _ in range(3):
            start = time.monotonic()
            with urllib.request.urlopen(url, timeout=5) as page:
                assert page.status == 200 and b"<html" in page.read(4096).lower()
            assert time.monotonic() - start < 1.0
    finally:
        for sock in socks:
            sock.close()


def _silent_websockets(url: str, port: int, count: int) -> list[socket.socket]:
    """``count`` tokened WebSockets on /state that never read nor answer a ping (a peer
    gone without a FIN): each counts as a viewer of Studio's (8 spectators at most)."""
    token = url.split("token=")[1]
    socks = []
    for _ in range(count):
        sock = socket.create_connection(("127.0.0.1", port), timeout=5)
        sock.sendall((f"GET /state?token={token} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n"
                      "Upgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Version: 13"
                      "\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
                      f"Origin: http://127.0.0.1:{port}\r\n\r\n").encode())
        assert sock.recv(12) == b"HTTP/1.1 101"
        socks.append(sock)
    return socks


@pytest.mark.slow
def test_connections_that_hang_are_closed(server):
    """Connections that never finish their request, after IDLE_TIMEOUT_S (10 s), and
    WebSockets that answer no ping, after two (ping every 10 s, 10 s to answer): the server
    closes them (recv ends in b''); Studio sets no timeout, so before they stayed open."""
    _, url, port, _ = server
    socks = _hang(port, 4) + _silent_websockets(url, port, 2)
    deadline = time.monotonic() + 2 * serve_module.IDLE_TIMEOUT_S + 10
    try:
        for sock in socks:
            closed = False
            while not closed and time.monotonic() < deadline:
                sock.settimeout(max(0.1, deadline - time.monotonic()))
                try:  # an error response or state payloads, then the close
                    closed = not sock.recv(65536)
                except TimeoutError:
                    break
            assert closed, (f"a hanging connection is still open after "
                            f"{2 * serve_module.IDLE_TIMEOUT_S + 10:g} s")
    finally:
        for sock in socks:
            sock.close()


def test_the_guarded_server_sets_the_idle_timeouts():
    """What :func:`guarded` hands websockets: Studio's None replaced by IDLE_TIMEOUT_S."""
    seen = {}

    def fake_serve(handler, *args, **kw):
        del handler, args
        seen.update(kw)

    wrapped = serve_module.guarded(fake_serve, {"guard": None})
    wrapped(lambda _: None, open_timeout=None, ping_interval=None, ping_timeout=None)
    timeout = serve_module.IDLE_TIMEOUT_S
    assert (seen["open_timeout"], seen["ping_interval"], seen["ping_timeout"]) == (
        timeout, timeout, timeout)
    assert 1.0 <= timeout <= 30.0
