"""``hdfrms view`` against web pages (issue 16, item 1).

The tests talk to a real ``hdfrms view`` on 127.0.0.1 with raw, bounded HTTP requests (a
socket timeout on every one, at most 64 KiB read): the token, the Host header, the Origin
of a WebSocket upgrade, and no ``Access-Control-Allow-Origin`` anywhere; and the server must
not announce itself when its request guard is not in place. Hostile logs:
``tests/test_untrusted_logs.py``.
"""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from hdfrms_mj.viewer.guard import Guard

pytestmark = pytest.mark.xdist_group("viewer_security")  # module fixtures once

HDFRMS = [sys.executable, "-m", "hdfrms_mj.cli"]
WS_KEY = "dGhlIHNhbXBsZSBub25jZQ=="


def _start(log: Path, *args):
    """(process, url, port, token) of a running ``hdfrms view``, once it printed its URL."""
    env = dict(os.environ, HOME=tempfile.mkdtemp(prefix="hdfrms-view-home-"))
    proc = subprocess.Popen([*HDFRMS, "view", str(log), "--no-browser", "--paused", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env)
    deadline, line = time.monotonic() + 60, ""
    while time.monotonic() < deadline and "hdfrms view:" not in line:
        line = proc.stdout.readline()
        if not line and proc.poll() is not None:
            break
    match = re.search(r"http://127\.0\.0\.1:(\d+)/\?token=([\w-]+)", line)
    if not match:
        proc.kill()
        raise AssertionError(f"no URL with a token: {line!r} {proc.stderr.read()}")
    return proc, match.group(0), int(match.group(1)), match.group(2)


def _stop(proc) -> int:
    proc.send_signal(signal.SIGINT)
    try:
        return proc.wait(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()


@pytest.fixture(scope="module")
def server(run_log):
    proc, url, port, token = _start(run_log)
    yield {"url": url, "port": port, "token": token}
    assert _stop(proc) == 0


def _get(port: int, path: str, headers: list[tuple[str, str]]) -> tuple[int, list]:
    """(status, [(name, value), ...]) of one raw ``GET`` to 127.0.0.1:``port``: a 5 s
    timeout on the socket, the head read up to 64 KiB."""
    lines = [f"GET {path} HTTP/1.1", *(f"{k}: {v}" for k, v in headers), "", ""]
    with socket.create_connection(("127.0.0.1", port), timeout=5) as sock:
        sock.sendall("\r\n".join(lines).encode())
        data = b""
        while b"\r\n\r\n" not in data and len(data) < 65536:
            chunk = sock.recv(4096)
            if not chunk:
                break
            data += chunk
    head = data.split(b"\r\n\r\n", 1)[0].decode("latin-1").split("\r\n")
    status = int(head[0].split()[1])
    fields = [tuple(part.strip() for part in h.split(":", 1)) for h in head[1:] if ":" in h]
    return status, fields


def _host(server) -> tuple[str, str]:
    return ("Host", f"127.0.0.1:{server['port']}")


def _upgrade(origin: str | None) -> list[tuple[str, str]]:
    headers = [("Upgrade", "websocket"), ("Connection", "Upgrade"),
               ("Sec-WebSocket-Key", WS_KEY), ("Sec-WebSocket-Version", "13")]
    return headers + ([("Origin", origin)] if origin is not None else [])


# -- the token -------------------------------------------------------------------------------

@pytest.mark.parametrize("path", ["/", "/index.html", "/model", "/model?total_bytes",
                                  "/web_client.js", "/favicon.ico"])
def test_a_request_without_the_token_gets_403(server, path):
    assert _get(server["port"], path, [_host(server)])[0] == 403


@pytest.mark.parametrize("wrong", ["query", "prefix", "empty", "cookie"])
def test_a_wrong_token_gets_403(server, wrong):
    token, headers = server["token"], [_host(server)]
    path = {"query": "/?token=" + "x" * len(token), "prefix": "/?token=" + token[:-1],
            "empty": "/?token=", "cookie": "/"}[wrong]
    if wrong == "cookie":
        headers.append(("Cookie", f"hdfrms_view_{server['port']}={token[::-1]}"))
    assert _get(server["port"], path, headers)[0] == 403


def test_the_token_serves_the_page_and_a_strict_cookie_serves_its_assets(server):
    port, token = server["port"], server["token"]
    status, fields = _get(port, f"/?token={token}", [_host(server)])
    assert status == 200
    cookie = [v for k, v in fields if k.lower() == "set-cookie"]
    assert len(cookie) == 1 and cookie[0].startswith(f"hdfrms_view_{port}={token};")
    assert "HttpOnly" in cookie[0] and "SameSite=Strict" in cookie[0]
    for path in ("/model", "/web_client.js"):  # what the page fetches without the query
        assert _get(port, path, [_host(server), ("Cookie", f"hdfrms_view_{port}={token}")]
                    )[0] == 200


@pytest.mark.slow
def test_each_start_makes_a_new_token_that_only_its_own_server_takes(run_log, server):
    proc, _, port, token = _start(run_log)
    try:
        assert token != server["token"] and len(token) >= 40 and port != server["port"]
        assert _get(port, f"/?token={server['token']}", [("Host", f"127.0.0.1:{port}")]
                    )[0] == 403
        assert _get(port, f"/?token={token}", [("Host", f"127.0.0.1:{port}")])[0] == 200
    finally:
        assert _stop(proc) == 0


# -- Host (DNS rebinding) --------------------------------------------------------------------

@pytest.mark.parametrize("host", ["attacker.example:{port}", "attacker.example",
                                  "127.0.0.1:1", "127.0.0.1", "localhost.attacker.example:{port}",
                                  "", "two"])
def test_a_foreign_host_header_gets_403_even_with_the_token(server, host):
    port = server["port"]
    headers = ([("Host", f"127.0.0.1:{port}"), ("Host", "attacker.example")]
               if host == "two" else [("Host", host.format(port=port))])
    assert _get(port, f"/?token={server['token']}", headers)[0] == 403


@pytest.mark.parametrize("host", ["127.0.0.1:{port}", "localhost:{port}", "LOCALHOST:{port}",
                                  "[::1]:{port}"])
def test_the_loopback_names_with_the_port_are_served(server, host):
    headers = [("Host", host.format(port=server["port"]))]
    assert _get(server["port"], f"/?token={server['token']}", headers)[0] == 200


# -- Origin (the WebSocket upgrade) ----------------------------------------------------------

@pytest.mark.parametrize("origin", ["http://attacker.example", None, "null",
                                    "http://localhost:{port}", "http://127.0.0.1:1",
                                    "https://127.0.0.1:{port}"])
@pytest.mark.parametrize("endpoint", ["/state", "/ui", "/drop"])
def test_a_websocket_upgrade_without_a_same_origin_origin_is_refused(server, origin, endpoint):
    port = server["port"]
    headers = [_host(server), *_upgrade(origin and origin.format(port=port))]
    assert _get(port, f"{endpoint}?token={server['token']}", headers)[0] == 403


def test_a_websocket_upgrade_needs_the_token_too(server):
    port = server["port"]
    headers = [_host(server), *_upgrade(f"http://127.0.0.1:{port}")]
    assert _get(port, "/state", headers)[0] == 403


@pytest.mark.parametrize("carrier", ["query", "cookie"])
def test_a_same_origin_upgrade_with_the_token_switches_protocols(server, carrier):
    port, token = server["port"], server["token"]
    headers = [_host(server), *_upgrade(f"http://127.0.0.1:{port}")]
    path = f"/state?token={token}" if carrier == "query" else "/state"
    if carrier == "cookie":
        headers.append(("Cookie", f"other=1; hdfrms_view_{port}={token}"))
    status, fields = _get(port, path, headers)
    assert status == 101
    assert not [v for k, v in fields if k.lower() == "access-control-allow-origin"]


def test_a_foreign_origin_gets_403_on_plain_requests_too(server):
    headers = [_host(server), ("Origin", "http://attacker.example")]
    assert _get(server["port"], f"/model?token={server['token']}", headers)[0] == 403


# -- response headers ------------------------------------------------------------------------

@pytest.mark.parametrize("path", ["/", "/model", "/model?total_bytes", "/web_client.js",
                                  "/nosuchfile"])
@pytest.mark.parametrize("with_token", [True, False])
def test_no_response_allows_other_origins(server, path, with_token):
    headers = [_host(server)]
    if with_token:
        headers.append(("Cookie", f"hdfrms_view_{server['port']}={server['token']}"))
    status, fields = _get(server["port"], path, headers)
    assert status == ((404 if path == "/nosuchfile" else 200) if with_token else 403)
    names = {k.lower(): v for k, v in fields}
    assert "access-control-allow-origin" not in names
    assert names.get("cross-origin-resource-policy") == "same-origin"


# -- the policy itself -----------------------------------------------------------------------

def test_the_guard_takes_loopback_names_and_on_a_wildcard_bind_only_ip_literals():
    local = Guard("127.0.0.1", 8080)
    assert local.host_ok("127.0.0.1:8080") and local.host_ok("[::1]:8080")
    assert not local.host_ok("10.0.0.5:8080") and not local.host_ok("127.0.0.1:8081")
    wild = Guard("0.0.0.0", 8080)
    assert wild.host_ok("10.0.0.5:8080") and wild.host_ok("[fe80::1]:8080")
    assert not wild.host_ok("rebind.attacker.example:8080") and not wild.host_ok("10.0.0.5:1")
    assert Guard("127.0.0.1", 80).host_ok("localhost")  # the default port may be left out
    assert Guard("127.0.0.1", 8080).token != Guard("127.0.0.1", 8080).token


@pytest.mark.slow
def test_the_server_is_not_announced_when_the_guard_is_not_in_place(run_log, tmp_path):
    """Fail closed: with the request guard removed (as an upstream change to Studio could
    do), the self-check before the URL is printed finds a 200 and the command ends in one
    line, exit 2, and never prints a URL."""
    code = ("import sys; from hdfrms_mj.viewer import serve as s; "
            "s.guarded = lambda serve, state: serve; "  # the guard never goes in
            "from hdfrms_mj.cli import main; sys.exit(main(sys.argv[1:]))")
    done = subprocess.run([sys.executable, "-c", code, "view", str(run_log), "--no-browser",
                           "--paused"], capture_output=True, text=True, timeout=120,
                          env=dict(os.environ, HOME=str(tmp_path)))
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1, done.stderr
    assert "did not refuse a request without the token" in lines[0]
    assert "http://" not in done.stdout

