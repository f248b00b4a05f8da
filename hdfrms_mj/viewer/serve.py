"""Serving a run log in MuJoCo Studio's web viewer, on loopback unless told otherwise.

Studio's ``WebViewer`` binds every interface (its host is fixed to ``::`` in mujoco 4.0);
``hdfrms view`` must not expose a run to the network by default, so while it serves, the
viewer's socket binding takes our host instead (127.0.0.1 unless ``--host``), and Studio's
own URL banner (which would advertise a remote address) gives way to ours. Both hooks are
module attributes of ``mujoco.studio``; ``tests/test_viewer.py`` checks the listening
address, so an upstream change that bypasses them fails there, not silently.
"""

from __future__ import annotations

import contextlib
import ipaddress
import os
import socket
import threading
import time
import webbrowser

from mujoco.studio import app as studio_app
from mujoco.studio import launch_web, messages, plugin, viewer_protocol

from hdfrms_mj.errors import HdfrmsError
from hdfrms_mj.viewer.panel import PlotPanel
from hdfrms_mj.viewer.playback import PlaybackSim

LOOPBACK = "127.0.0.1"


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def url_for(host: str, port: int) -> str:
    if host in ("0.0.0.0", "::"):
        host = "localhost"
    return f"http://[{host}]:{port}/" if ":" in host else f"http://{host}:{port}/"


class _Ready(plugin.ViewerPlugin):
    """Sets ``event`` once the web viewer is up (its socket bound, its server started)."""

    def __init__(self, event: threading.Event):
        self.event = event

    @messages.handler
    def on_init(self, _: viewer_protocol.ViewerInitEvent) -> None:
        self.event.set()


def _check_host(host: str) -> None:
    """A host this machine cannot listen on ends here, in one line (Studio would try twenty
    ports on it and report them all taken)."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    try:
        with socket.socket(family, socket.SOCK_STREAM) as probe:
            probe.bind((host, 0))
    except OSError as exc:
        raise HdfrmsError(f"--host {host}: cannot listen there "
                          f"({exc.strerror or exc})") from None


@contextlib.contextmanager
def _bound_to(host: str, bound: list):
    """While inside, Studio's web viewer binds ``host`` and records its socket in ``bound``."""
    from mujoco.studio import web_viewer
    from mujoco.studio.web import web_server

    original_bind, original_banner = web_server.bind_public_socket, web_viewer._print_url_banner

    def bind(_studio_host: str, port: int = 0):
        sock = original_bind(host, port)
        bound.append(sock)
        return sock

    web_server.bind_public_socket = bind
    web_viewer._print_url_banner = lambda *_: None
    try:
        yield
    finally:
        web_server.bind_public_socket = original_bind
        web_viewer._print_url_banner = original_banner


def _announce(bound: list, host: str, path: str, open_browser: bool, ready: threading.Event):
    if not ready.wait(60) or not bound:
        return
    port = bound[0].getsockname()[1]
    # Studio's server thread starts listening on the bound socket a moment later: announce
    # the URL once it answers
    probe = {"0.0.0.0": LOOPBACK, "::": "::1"}.get(host, host)
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        try:
            socket.create_connection((probe, port), timeout=1).close()
            break
        except OSError:
            time.sleep(0.05)
    url = url_for(host, port)
    where = ("loopback only" if is_loopback(host) else
             f"listening on {host}: anyone who can reach this port can watch and control "
             "the viewer, without authentication")
    print(f"hdfrms view: {path} at {url} ({where}); Ctrl-C stops", flush=True)
    if open_browser and (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        webbrowser.open(url, new=2)


def serve(log: dict, path: str, host: str = LOOPBACK, port: int = 0,
          open_browser: bool = True, playing: bool = True) -> None:
    """Serve the checked run ``log`` (from ``load_run_log``) until Ctrl-C or the viewer
    quits. ``port`` 0 takes the first free port from 8080."""
    if not 0 <= port <= 65535:
        raise HdfrmsError(f"--port {port} is not a port number (0-65535; 0 picks a free one)")
    _check_host(host)
    bound: list = []
    ready = threading.Event()

    title = os.path.basename(os.path.dirname(os.path.abspath(path))) or "run"
    config = viewer_protocol.ViewerConfig(title=f"hdfrms view: {title}", http_port=port,
                                          open_browser=False)
    plugins = [studio_app.App(studio_app.Config(show_inspector=False)),
               PlaybackSim(log, playing=playing), PlotPanel(log, title=title), _Ready(ready)]
    announcer = threading.Thread(target=_announce, daemon=True,
                                 args=(bound, host, path, open_browser, ready))
    announcer.start()
    with _bound_to(host, bound):
        try:
            launch_web.run(config, model=log["model"], plugins=plugins)
        except (RuntimeError, OSError) as exc:  # port taken, host not on this machine
            raise HdfrmsError(f"cannot serve on {host}:{port} ({exc})") from None
        finally:
            for sock in bound:
                sock.close()
