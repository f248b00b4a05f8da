import os
import subprocess
import sys

import golden  # (first: it pins OpenBLAS's and numpy's code paths, see golden.PINS)
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")


# the warm-up's two halves, run side by side, split where they share the fewest kernels (a
# kernel both need is compiled in both): the closed loops (fused, general, the AMM plant and
# the rig: about 33 s on a cold checkout here) and the plant stepped from Python (the suite
# and the batch: about 18 s)
_PYTHON_STEPPED = [n for n in golden.CASES if n.startswith("suite-") or n.startswith("batch-")]
WARM_UP = (f"golden.compute([n for n in golden.CASES if n not in {_PYTHON_STEPPED!r}])",
           f"golden.compute({_PYTHON_STEPPED!r})")


@pytest.hookimpl(tryfirst=True)
def pytest_sessionstart(session):
    """Under pytest-xdist, the controller compiles numba's cached kernels before the workers
    start: every shipped path's short golden run (tests/golden.py), in two processes side by
    side (numba writes each cache file whole, so they may race). Without it each worker, and
    each CLI subprocess started before the cache is written, compiles the same kernels (about
    40 s of CPU each on a cold checkout, as in CI). (Run while the workers collect instead, it
    saved nothing measurable: their collection takes the idle core.)"""
    if getattr(session.config.option, "numprocesses", None) and not hasattr(session.config,
                                                                             "workerinput"):
        procs = [subprocess.Popen([sys.executable, "-c", f"import golden; {code}"],
                                  cwd=os.path.dirname(__file__), stdout=subprocess.DEVNULL,
                                  stderr=subprocess.PIPE, text=True) for code in WARM_UP]
        for proc in procs:
            _, err = proc.communicate(timeout=900)
            if proc.returncode != 0:  # the tests themselves will say what is wrong
                print("numba warm-up failed:", err[-2000:])


def _groups(item) -> set:
    """The names of the item's xdist_group marks (its own and its module's)."""
    return {str(m.args[0] if m.args else m.kwargs.get("name", "default"))
            for m in item.iter_markers("xdist_group")}


def pytest_addoption(parser):
    parser.addoption("--studies", action="store_true",
                     help="also run the studies (tests marked study: minutes each; outside the "
                          "default run)")


def pytest_collection_modifyitems(config, items):
    """One xdist_group per test: pytest-xdist runs a test with two group marks (a module's and
    its own) in a third group of their joined names, not in either.

    The slow tests outside groups run first: under ``--dist loadgroup`` the groups go out
    first (most tests first), then single tests in collection order, so a long one collected
    late (the browser's, 25 s) ran alone at the end while the other worker idled."""
    study = pytest.mark.skip(reason="a study outside the default run: pytest --studies")
    for item in items:
        if item.get_closest_marker("study") and not config.getoption("--studies"):
            item.add_marker(study)
        names = _groups(item)
        if len(names) > 1:
            raise pytest.UsageError(f"{item.nodeid} has the xdist groups {sorted(names)}: "
                                    "give it one")
    items.sort(key=lambda item: not (item.get_closest_marker("slow")
                                     and not item.get_closest_marker("xdist_group")))


@pytest.fixture(scope="session")
def paper():
    from hdfrms_mj.params import load_preset

    return load_preset("paper")


def _saved_run(tmp_path_factory, scenario: str, duration_s: str):
    """The log.npz of `hdfrms run SCENARIO --duration S`, in a fresh folder (in this
    process: the command's own process is tested in tests/test_cli.py)."""
    from hdfrms_mj.cli import main

    out = tmp_path_factory.mktemp("run") / "out"
    assert main(["run", scenario, "--duration", duration_s, "--out", str(out)]) == 0
    return out / "log.npz"


@pytest.fixture(scope="session")
def run_log(tmp_path_factory):
    """The log.npz of a 0.2 s `hdfrms run nominal-0kg`, shared read-only by the log and viewer
    tests (they copy it before changing anything)."""
    return _saved_run(tmp_path_factory, "nominal-0kg", "0.2")


@pytest.fixture(scope="session")
def short_log(tmp_path_factory):
    """The log.npz of a 2.5 s run whose payload drops from 600 to 200 kg at 2 s (the arm moves
    a lot), shared read-only by the viewer tests."""
    return _saved_run(tmp_path_factory, "payload-drop-2s", "2.5")


@pytest.fixture(scope="session")
def local_ray():
    """One local Ray instance of 2 workers for the in-process sweeps (the tests of the xdist
    group "ray" run in one process): the engine uses a Ray that its process already runs
    (:func:`hdfrms_mj.sweep.engine.session`), so a test does not pay Ray's start and its
    workers' first imports, about 15 s each here. Stopped after the group's last test
    (:func:`pytest_runtest_teardown`), or at the end of the session."""
    pytest.importorskip("ray", reason="Ray is not installed (pip install -e '.[sweep]')")
    from hdfrms_mj.sweep.engine import session

    with session(workers=2) as ray:
        _LOCAL_RAY.append(ray)
        yield ray


_LOCAL_RAY: list = []  # the module ray of a running local_ray


def _group(item) -> str | None:
    """The item's xdist group (one only: :func:`pytest_collection_modifyitems`)."""
    names = _groups(item)
    return names.pop() if names else None


def pytest_runtest_teardown(item, nextitem):
    """The local Ray stops after the last test of the group "ray" (the group's tests run one
    after another in one process): idle, its processes take about 13 % of a core, 20 s of CPU
    over the rest of a session here."""
    if _LOCAL_RAY and _group(item) == "ray" and (nextitem is None or _group(nextitem) != "ray"):
        _LOCAL_RAY.pop().shutdown()
