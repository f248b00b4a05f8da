"""Ray starts only where a command asks for workers or an address, and never with its
dashboard unless asked (issue 25, item 2): ``hdfrms table4`` and ``api.table4()`` run their
cases in this process; ``--workers`` / ``--address`` send them through the sweep engine."""

import json
import subprocess
import sys
import types
from pathlib import Path

import pytest

from hdfrms_mj import api
from hdfrms_mj.errors import DivergenceError, HdfrmsError

ROOT = Path(__file__).resolve().parents[1]

# a child process that runs `hdfrms table4 ARGS` and reports whether Ray was imported and
# which processes it left as its own children (a local Ray instance's gcs_server, raylet,
# workers, dashboard are); FAKE replaces each case's run with made-up metrics
_CHILD = """
import json, os, sys
FAKE = {fake}
if FAKE:
    import hdfrms_mj.runs.results as results
    keys = ("rmse", "ise", "iae", "rmse_steady", "ise_steady", "iae_steady", "settling_time_s")
    results.run_once = lambda s, **kw: types.SimpleNamespace(metrics={{k: [1e-3] * 3
                                                                      for k in keys}})
import types
from hdfrms_mj.cli import main
rc = main({args})
children = []
for stat in os.listdir("/proc"):
    try:
        fields = open(f"/proc/{{stat}}/stat").read().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        continue
    if stat.isdigit() and int(fields[1]) == os.getpid():
        children.append(int(stat))
print(json.dumps({{"rc": rc, "ray": "ray" in sys.modules, "children": children}}))
"""


def _table4_in_a_child(args, fake=True, timeout=600):
    code = _CHILD.format(fake=fake, args=["table4", *args])
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, timeout=timeout)
    assert out.returncode == 0, out.stderr[-2000:]
    return json.loads(out.stdout.strip().splitlines()[-1]), out.stdout


def test_table4_runs_its_cases_in_this_process_without_ray():
    report, text = _table4_in_a_child(["--duration", "6.5"])
    assert report == {"rc": 0, "ray": False, "children": []}
    assert "cut to 6.5 s" in text and "uncertain-600kg:" in text


@pytest.mark.slow  # the six cases for 6.5 s each, for real: about 30 s here
def test_hdfrms_table4_starts_no_ray_for_real():
    """The shortest table4 (6.5 s: payload-ramp's ramp ends at 6 s): no Ray imported, no
    process of its own left or running at the end (a Ray instance's would be children)."""
    report, text = _table4_in_a_child(["--duration", "6.5"], fake=False)
    assert report == {"rc": 0, "ray": False, "children": []}
    assert "(1.29e-03)" in text


def test_asked_for_workers_table4_goes_through_the_engine(monkeypatch):
    from hdfrms_mj.sweep import cases

    calls = []

    def rows(specs, workers, address, progress):
        calls.append((workers, address, progress))
        keys = ("rmse", "ise", "iae", "rmse_steady", "ise_steady", "iae_steady",
                "settling_time_s")
        return {s.run_id: {"status": "ok", "metrics": {k: [0.0] * 3 for k in keys}}
                for s in specs}

    monkeypatch.setattr(cases, "_rows_with_ray", rows)
    table = api.table4(duration_s=6.5, workers=2)
    assert calls == [(2, None, False)] and table.duration_s == 6.5
    api.table4(duration_s=6.5, address="auto", progress=lambda *_: None)
    assert calls[-1] == (None, "auto", True)
    with pytest.raises(HdfrmsError, match="in this process only"):
        api.table4(duration_s=6.5, workers=2, fused=False)
    with pytest.raises(HdfrmsError, match="must be a whole number"):
        cases.run_cases(["nominal-0kg"], workers=0)
    assert len(calls) == 2


def test_a_case_that_diverges_on_a_worker_keeps_its_fields(monkeypatch):
    """The engine's row carries the DivergenceError's fields; the driver's error has them."""
    from hdfrms_mj.sweep import cases

    row = {"status": "diverged", "message": "simulation 0 diverged at t = 0.0123 s (step "
           "123): ...", "diverged_at_s": 0.0123, "diverged_step": 123,
           "diverged_where": "cylinder2", "diverged_state": {"theta": [1.0, None, 0.0]}}
    monkeypatch.setattr(cases, "_rows_with_ray",
                        lambda specs, *_: {s.run_id: row for s in specs})
    with pytest.raises(DivergenceError) as info:
        cases.run_cases(["nominal-0kg"], workers=1)
    exc = info.value
    assert str(exc).startswith("nominal-0kg: simulation 0 diverged at t = 0.0123 s")
    assert exc.fields() == {"time_s": 0.0123, "step": 123, "where": "cylinder2",
                            "state": {"theta": [1.0, None, 0.0]}}


def test_a_local_ray_starts_without_its_dashboard_unless_asked(monkeypatch):
    from hdfrms_mj.sweep import engine

    inits = []
    fake = types.SimpleNamespace(is_initialized=lambda: False, shutdown=lambda: None,
                                 init=lambda **kw: inits.append(kw))
    monkeypatch.setitem(sys.modules, "ray", fake)
    with engine.session(2):
        pass
    with engine.session(2, dashboard=True):
        pass
    assert [kw["include_dashboard"] for kw in inits] == [False, True]
    assert inits[0]["address"] == "local" and inits[0]["num_cpus"] == 2
