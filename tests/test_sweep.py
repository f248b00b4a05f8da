"""hdfrms sweep: sweep files, the Ray engine (local and a loopback cluster), resumption,
fault tolerance, divergence rows, one-line errors.

Runs are 0.25 s of simulated time (about 0.2 s of work each) so the file stays near two
minutes on 2 cores; equality of results is bitwise (floats go through JSON as their shortest
repr, which reads back to the same double), so no tolerance applies. The measured columns
(``wall_time_s``; ``node_id`` and ``pid`` of the rows) differ between any two sweeps and are
left out of the comparisons.
"""

from __future__ import annotations

import csv
import importlib.util
import json
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from hdfrms_mj.cli import main as cli_main
from hdfrms_mj.errors import HdfrmsError
from hdfrms_mj.sweep import store
from hdfrms_mj.sweep.engine import plan_chunks
from hdfrms_mj.sweep.runner import run_one
from hdfrms_mj.sweep.spec import load_sweep, sweep_from_dict


def sweep_main(argv: list[str]) -> int:
    """``hdfrms sweep ARGV`` in this process: its exit code."""
    return cli_main(["sweep", *argv])

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
       "RAY_USAGE_STATS_ENABLED": "0"}
# under pytest-xdist (`-n 2 --dist loadgroup`) every test here runs in one worker, one after
# another: never two Ray clusters at once on two cores, and the cluster test's two nodes get
# the machine's second core
pytestmark = pytest.mark.xdist_group("ray")
needs_ray = pytest.mark.skipif(importlib.util.find_spec("ray") is None,
                               reason="Ray is not installed (pip install -e '.[sweep]')")

# 24 runs: 2 controllers x 3 payloads x 4 seeds of uncertain-300kg (uncertainty on), 0.25 s
SWEEP_24 = """
[sweep]
scenario = "uncertain-300kg"
duration_s = 0.25
seed = 11
repeats = 4
chunk_runs = {chunk}

[axes]
controller = ["composite", "asmc"]
payload_kg = [0, 300, 600]
"""


def _file(tmp_path: Path, text: str, name: str = "sweep.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def _rows(out: Path) -> list[dict]:
    return [json.loads(p.read_text()) for p in sorted((out / "runs").glob("run-*.json"))]


def _metrics(row: dict) -> dict:
    return {k: v for k, v in (row["metrics"] or {}).items() if k != "wall_time_s"}


def _csv_without_timing(out: Path) -> list[dict]:
    with open(out / "results.csv", newline="") as f:
        return [{k: v for k, v in r.items() if k not in store.TIMING} for r in csv.DictReader(f)]


def _one_error_line(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith("hdfrms: error: ")
    return err


@pytest.fixture(scope="module")
def reference(tmp_path_factory, request):
    """The 24-run sweep on one local worker: (sweep file, output folder)."""
    folder = tmp_path_factory.mktemp("sweep24")
    path = _file(folder, SWEEP_24.format(chunk=0))
    request.getfixturevalue("local_ray")  # skips without Ray
    assert sweep_main([str(path), "--out", str(folder / "one"), "--workers", "1"]) == 0
    return path, folder / "one"


# ---- sweep files, seeds, chunks (no Ray) -------------------------------------------------


def test_seeds_come_from_the_run_id_and_distributions_are_seeded():
    raw = {"sweep": {"scenario": "uncertain-0kg", "duration_s": 0.25, "seed": 5, "repeats": 2},
           "axes": {"payload_kg": {"distribution": "uniform", "low": 0, "high": 600,
                                   "count": 3},
                    "segments": {"distribution": "integers", "low": 5, "high": 40,
                                 "count": 2}}}
    sweep = sweep_from_dict(raw)
    runs = sweep.runs()
    assert [r.run_id for r in runs] == list(range(12))
    for r in runs:
        expect = np.random.SeedSequence(entropy=5, spawn_key=(r.run_id,)).generate_state(
            1, np.uint64)[0]
        assert r.seed == int(expect)
    payloads = sorted({r.values["payload_kg"] for r in runs})
    assert len(payloads) == 3 and all(0 <= p <= 600 for p in payloads)
    assert {r.scenario.payload.initial_kg for r in runs} == set(payloads)
    assert all(5 <= r.scenario.segments <= 40 for r in runs)
    assert [r.to_json() for r in sweep_from_dict(raw).runs()] == [r.to_json() for r in runs]
    # every run in exactly one chunk, in order, whatever the number of workers
    for workers in (1, 2, 7):
        chunks = plan_chunks(runs, workers)
        assert [r.run_id for c in chunks for r in c] == list(range(12))


def test_preset_parameter_axis_goes_through_the_preset_loader(tmp_path):
    from hdfrms_mj.params import load_preset
    from hdfrms_mj.sweep.presets import write_variant

    raw = {"sweep": {"scenario": "nominal-0kg"},
           "axes": {"fluid.bulk_modulus_pa": [2e9], "physical.friction": [False]}}
    (spec,) = sweep_from_dict(raw).runs()
    variant = load_preset(write_variant(spec.preset_toml, tmp_path))
    expect = load_preset("paper").replace(fluid__bulk_modulus_pa=2e9,
                                          physical__friction=False)
    assert variant == expect


@pytest.mark.parametrize("sweep_keys, axes, words", [
    ("", "payload = [0, 300]", "axis 'payload': unknown option 'payload'"),
    ("", "payload_kg = []", "axis 'payload_kg': is empty"),
    ("", "\"fluid.bulk_modulus = [1e9]", "not valid TOML"),
    ("", "\"fluid.bulk_moduls_pa\" = [1e9]", "unknown preset path 'fluid.bulk_moduls_pa'"),
    ("", "\"fluids.bulk_modulus_pa\" = [1e9]", "no table [fluids]"),
    ("", "payload_kg = {distribution = \"uniform\", low = 0, high = 600}", "needs a count"),
    ("", "segments = [5, 7.5]", "segments = 7.5 must be an integer"),
    ("", "payload_kg = [\"heavy\"]", "payload_kg = 'heavy' must be a number"),
    ("", "payload_kg = [-5]", "payload_kg = -5 kg must be at least 0 and at most 2000 kg"),
    ("", "controller = [\"lqr\"]", "unknown controller 'lqr' (known: composite, asmc, pid)"),
    ("", "\"fluid.bulk_modulus_pa\" = [-1e9]", "bulk_modulus_pa = -1000000000.0 must be positive"),
    ("", "payload_kg = {distribution = \"uniform\", low = 0, high = 600, count = 9000}\n"
         "segments = [5, 10]", "18000 runs exceed max_runs = 10000"),
    ("repeats = 3", "seed = [1, 2]", "drop repeats"),
    ("workers = 3", "seed = [1, 2]", "[sweep] unknown key 'workers'"),
])
@needs_ray
def test_bad_sweep_files_end_in_one_line_with_nothing_written(tmp_path, capsys, sweep_keys,
                                                              axes, words):
    path = _file(tmp_path, f"[sweep]\nscenario = \"uncertain-0kg\"\n{sweep_keys}\n"
                           f"[axes]\n{axes}\n")
    out = tmp_path / "out"
    assert sweep_main([str(path), "--out", str(out)]) == 2
    line = _one_error_line(capsys)
    assert words in line and "sweep.toml" in line
    assert not out.exists()


def test_shipped_studies():
    robust = load_sweep("robustness")
    assert robust.count == 300  # 2 controllers x 5 payloads x 6 scales x 5 seeds
    axes = dict(robust.axes)
    assert axes["controller"] == ("composite", "asmc")
    assert min(axes["payload_kg"]) == 0 and max(axes["payload_kg"]) == 600
    assert axes["uncertainty_scale"] == (0.0, 1.0, 2.0, 3.0, 4.0, 5.0)
    assert robust.repeats == 5 and robust.heatmap == ("payload_kg", "uncertainty_scale")
    runs = robust.runs()
    assert all(r.scenario.duration_s == 10.0 for r in runs)
    assert {r.scenario.uncertainty for r in runs if r.values["uncertainty_scale"] == 0} == {False}
    segments = dict(load_sweep("segments").axes)["segments"]
    assert segments[0] == 5 and segments[-1] == 40


# ---- one-line refusals -----------------------------------------------------------------


def test_without_ray_says_how_to_install_it(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError
    path = _file(tmp_path, SWEEP_24.format(chunk=0))
    assert sweep_main([str(path), "--out", str(tmp_path / "out")]) == 2
    assert 'pip install "hdfrms-mj[sweep]"' in _one_error_line(capsys)
    assert not (tmp_path / "out").exists()


@needs_ray
@pytest.mark.parametrize("scheme", ["", "ray://"])
def test_unreachable_address_ends_in_one_line(tmp_path, capsys, scheme):
    (port,) = _free_ports(1)  # a loopback port that nothing listens on
    path = _file(tmp_path, SWEEP_24.format(chunk=0))
    started = time.perf_counter()
    code = sweep_main([str(path), "--out", str(tmp_path / "out"), "--address",
                       f"{scheme}127.0.0.1:{port}"])
    assert code == 2 and time.perf_counter() - started < 10
    assert f"cannot reach a Ray cluster at {scheme}127.0.0.1:{port}" in _one_error_line(capsys)
    assert not (tmp_path / "out").exists()


# ---- the engine ------------------------------------------------------------------------


@pytest.mark.slow
@needs_ray
def test_two_workers_equal_one_worker_and_each_run_alone(reference, tmp_path):
    # reference ran on --workers 1 and this on --workers 2 of the same Ray (local_ray): the
    # engine keeps at most that many tasks in flight
    path, one = reference
    two = tmp_path / "two"
    assert sweep_main([str(path), "--out", str(two), "--workers", "2"]) == 0
    rows1, rows2 = _rows(one), _rows(two)
    assert [r["run_id"] for r in rows2] == list(range(24))
    assert {r["status"] for r in rows1 + rows2} == {"ok"}
    assert len({r["pid"] for r in rows2}) == 2  # both workers ran
    assert [_metrics(r) for r in rows2] == [_metrics(r) for r in rows1]
    assert _csv_without_timing(two) == _csv_without_timing(one)
    runs = load_sweep(path).runs()
    assert [_metrics(run_one(spec)) for spec in runs] == [_metrics(r) for r in rows1]
    from hdfrms_mj.cli import main as hdfrms

    for spec in (runs[5], runs[18]):  # composite at 300 kg, asmc at 0 kg; `hdfrms run`
        out = tmp_path / f"alone{spec.run_id}"
        assert hdfrms(["run", "uncertain-300kg", "--controller", spec.controller,
                       "--payload", str(spec.values["payload_kg"]), "--seed", str(spec.seed),
                       "--duration", "0.25", "--out", str(out)]) == 0
        alone = json.loads((out / "metrics.json").read_text())
        assert _metrics({"metrics": alone}) == _metrics(rows1[spec.run_id])


@pytest.mark.slow
@needs_ray
@pytest.mark.usefixtures("local_ray")
def test_diverging_runs_are_rows_with_time_and_actuator(tmp_path):
    # beta_e = 1e12 Pa (paper: 7e8) puts the oil column's pole far beyond what the 0.1 ms
    # step resolves: the load pressure leaves its range within 0.1 s
    path = _file(tmp_path, """
[sweep]
scenario = "uncertain-300kg"
duration_s = 0.25
[axes]
controller = ["composite", "asmc"]
"fluid.bulk_modulus_pa" = [7e8, 1e12]
""")
    out = tmp_path / "out"
    assert sweep_main([str(path), "--out", str(out), "--workers", "2"]) == 0
    rows = _rows(out)
    for row in rows:
        if row["values"]["fluid.bulk_modulus_pa"] == 7e8:
            assert row["status"] == "ok" and row["metrics"]["steps"] == 2500
        else:
            assert row["status"] == "diverged" and row["metrics"] is None
            assert 0 < row["diverged_at_s"] < 0.1
            assert row["diverged_where"] in ("cylinder2", "cylinder3", "motor", "link 3")
            assert f"t = {row['diverged_at_s']:.4f} s" in row["message"]
    flat = _csv_without_timing(out)
    assert [f["status"] for f in flat] == ["ok", "diverged", "ok", "diverged"]
    assert "## Runs that did not finish (2)" in (out / "summary.md").read_text()


def _start_sweep(path: Path, out: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "hdfrms_mj.cli", "sweep", str(path), "--out",
                             str(out), *extra], cwd=ROOT, env=ENV, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)


def _wait_rows(out: Path, count: int, proc: subprocess.Popen, timeout_s: float) -> list[Path]:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end and proc.poll() is None:
        rows = sorted((out / "runs").glob("run-*.json")) if (out / "runs").is_dir() else []
        if len(rows) >= count:
            return rows
        time.sleep(0.02)
    raise AssertionError(f"fewer than {count} rows within {timeout_s} s ({proc.poll()})")


def _end_group(proc: subprocess.Popen) -> None:
    """SIGKILL what is left of a sweep process's own group (Ray's agents outlive a driver
    killed with SIGKILL)."""
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.communicate(timeout=30)


@needs_ray
@pytest.mark.slow
def test_driver_killed_then_resume_skips_the_rows_written(reference, loopback_cluster,
                                                          tmp_path, capsys):
    # the killed driver on the loopback cluster (a driver of its own, no Ray instance of its
    # own to start), the resumed one in this process on the local Ray
    path, one = reference
    out = tmp_path / "out"
    proc = _start_sweep(path, out, "--workers", "2", "--address", loopback_cluster)
    try:
        _wait_rows(out, 6, proc, timeout_s=120)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        _end_group(proc)
    before = {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in
              (out / "runs").glob("run-*.json")}
    assert 6 <= len(before) < 24, len(before)
    assert not (out / "results.csv").exists()
    capsys.readouterr()
    assert sweep_main([str(path), "--out", str(out), "--workers", "2", "--resume"]) == 0
    said = capsys.readouterr().out
    assert f"{len(before)} already done (skipped), {24 - len(before)} to run" in said
    assert f"{24 - len(before)} runs done now" in said
    after = {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in
             (out / "runs").glob("run-*.json")}
    assert {k: after[k] for k in before} == before  # not run again, not rewritten
    assert len(after) == 24 and not list((out / "runs").glob(".run-*"))
    assert _csv_without_timing(out) == _csv_without_timing(one)
    # without --resume the folder is refused; resuming a finished sweep runs nothing
    assert sweep_main([str(path), "--out", str(out)]) == 2
    assert "already holds sweep" in capsys.readouterr().err
    assert sweep_main([str(path), "--out", str(out), "--resume"]) == 0


def _kill_first_worker(out: Path, timeout_s: float, killed: dict) -> None:
    """Once the first row is written, SIGKILL the Ray worker that wrote it (its pid is in
    the row), which is then in its chunk's next run; the row goes into ``killed``."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        rows = sorted((out / "runs").glob("run-*.json")) if (out / "runs").is_dir() else []
        if rows:
            killed.update(json.loads(rows[0].read_text()))
            os.kill(killed["pid"], signal.SIGKILL)
            return
        time.sleep(0.02)


@needs_ray
@pytest.mark.slow
def test_worker_killed_the_sweep_completes_every_run_once(reference, tmp_path):
    # on the shared local Ray, the sweep in this process: Ray starts a new worker and runs
    # the killed worker's task again
    _, one = reference
    path = _file(tmp_path, SWEEP_24.format(chunk=6))  # 4 tasks of 6 runs
    out = tmp_path / "out"
    first: dict = {}
    killer = threading.Thread(target=_kill_first_worker, args=(out, 120, first), daemon=True)
    killer.start()
    assert sweep_main([str(path), "--out", str(out), "--workers", "2"]) == 0
    killer.join()
    assert first, "no row within 120 s"
    rows = _rows(out)
    assert [r["run_id"] for r in rows] == list(range(24))
    assert [_metrics(r) for r in rows] == [_metrics(r) for r in _rows(one)]
    chunk = [r for r in rows if r["run_id"] // 6 == first["run_id"] // 6]
    assert any(r["pid"] != first["pid"] for r in chunk)  # retried on another worker
    with open(out / "results.csv", newline="") as f:
        assert [int(r["run_id"]) for r in csv.DictReader(f)] == list(range(24))


class _Node:
    """``ray start ... --block`` on loopback as a child process, stopped by its pid."""

    def __init__(self, *args: str):
        ray = Path(sys.executable).with_name("ray")
        self.proc = subprocess.Popen(
            [str(ray), "start", *args, "--num-cpus", "1", "--node-ip-address", "127.0.0.1",
             "--disable-usage-stats", "--block"], cwd=ROOT, env=ENV, text=True,
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True)
        self.lines: list[str] = []
        threading.Thread(target=lambda: self.lines.extend(self.proc.stdout), daemon=True).start()

    def wait_started(self, timeout_s: float) -> None:
        end = time.monotonic() + timeout_s
        while time.monotonic() < end and self.proc.poll() is None:
            if any("Ray runtime started" in line for line in self.lines):
                return
            time.sleep(0.2)
        raise AssertionError("ray start did not come up: " + "".join(self.lines[-10:]))

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=45)
            except subprocess.TimeoutExpired:
                pass
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        self.proc.wait(timeout=30)


def _free_ports(count: int) -> list[int]:
    sockets = [socket.socket() for _ in range(count)]
    for s in sockets:
        s.bind(("127.0.0.1", 0))
    ports = [s.getsockname()[1] for s in sockets]
    for s in sockets:
        s.close()
    return ports


@pytest.fixture(scope="module")
def loopback_cluster():
    """A Ray cluster of two nodes of one CPU each on loopback (``ray start``, children of
    this process), for the tests here: its address."""
    pytest.importorskip("ray")
    (port,) = _free_ports(1)
    # the cluster's own session folder (short: Ray's socket paths are limited to 107 bytes),
    # so that the machine's default /tmp/ray is left alone
    temp = tempfile.mkdtemp(prefix="hdfrms-ray-", dir="/tmp")
    nodes = []
    try:
        # no Ray Client server: it binds the machine's own non-loopback address, and these
        # tests keep all their traffic on loopback (ray:// is supported, not tested here)
        nodes.append(_Node("--head", "--port", str(port), "--include-dashboard", "false",
                           "--temp-dir", temp))
        nodes[0].wait_started(90)
        nodes.append(_Node("--address", f"127.0.0.1:{port}", "--temp-dir", temp))
        nodes[1].wait_started(90)
        yield f"127.0.0.1:{port}"
    finally:
        for node in reversed(nodes):
            node.stop()
        shutil.rmtree(temp, ignore_errors=True)


@needs_ray
@pytest.mark.slow
def test_a_cluster_of_two_nodes_on_loopback_runs_the_sweep(tmp_path, loopback_cluster):
    path = _file(tmp_path, SWEEP_24.format(chunk=1).replace("repeats = 4", "repeats = 1"))
    proc = subprocess.run(
        [sys.executable, "-m", "hdfrms_mj.cli", "sweep", str(path), "--out",
         str(tmp_path / "gcs"), "--address", loopback_cluster, "--workers", "2"],
        cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "on 2 workers (cluster " in proc.stdout
    rows = _rows(tmp_path / "gcs")
    assert [r["run_id"] for r in rows] == list(range(6))
    assert {r["status"] for r in rows} == {"ok"}
    assert len({r["node_id"] for r in rows}) == 2  # both nodes ran tasks
    assert all(math.isfinite(r["metrics"]["rmse"][0]) for r in rows)


def test_a_run_alone_reports_its_own_failure_as_a_row():
    (spec,) = sweep_from_dict({"sweep": {"scenario": "nominal-0kg", "duration_s": 0.05}}).runs()
    row = run_one(spec)
    assert row["status"] == "ok" and row["metrics"]["steps"] == 500
    with pytest.raises(HdfrmsError, match="critic_start needs the composite"):
        sweep_from_dict({"sweep": {"scenario": "nominal-0kg"},
                         "axes": {"controller": ["pid"], "critic_start": ["scaled:0.5"]}})


@pytest.mark.slow
@pytest.mark.parametrize("with_ray", [pytest.param(True, marks=pytest.mark.slow), False])
def test_named_cases_through_the_engine_are_those_of_a_plain_run(monkeypatch, with_ray,
                                                                  request):
    from hdfrms_mj.runs.execute import run_scenario
    from hdfrms_mj.runs.scenarios import load_scenario
    from hdfrms_mj.sweep.cases import run_cases

    if with_ray and importlib.util.find_spec("ray") is None:
        pytest.skip("Ray is not installed")
    if with_ray:
        request.getfixturevalue("local_ray")
    else:
        monkeypatch.setitem(sys.modules, "ray", None)
    names = ["nominal-0kg", "uncertain-600kg"]
    got = run_cases(names, workers=2, duration_s=0.25, progress=False)
    for name in names:
        _, expect = run_scenario(load_scenario(name).with_overrides(duration_s=0.25))
        assert _metrics({"metrics": got[name]}) == _metrics({"metrics": expect})


@needs_ray
@pytest.mark.slow
@pytest.mark.usefixtures("local_ray")
def test_bench_sweep_measures_the_same_runs_on_one_and_two_workers():
    from hdfrms_mj.sweep.bench import bench_sweep

    r = bench_sweep(runs=4, duration_s=0.1)
    assert r["identical_on_1_and_2"] and r["statuses"] == ["ok"]
    # the runs' own time is inside the elapsed time on one worker
    assert 0 < r["overhead_per_run_s"] < r["elapsed_1_s"] / r["runs"]
    assert r["cost_10s_run_s"] > r["run_cost_s"]


@needs_ray
@pytest.mark.slow  # Ray's start
def test_a_ray_the_process_already_runs_is_used_and_left_running(local_ray):
    from hdfrms_mj.sweep.engine import session

    before = local_ray.get_runtime_context().get_job_id()
    with session(workers=1) as ray:
        assert ray is local_ray and ray.get_runtime_context().get_job_id() == before
    assert local_ray.is_initialized()  # not stopped by the inner session
