"""One run of a sweep, on whatever process runs it: ``run_one(spec) -> row``.

The row is the run's metrics (the ``metrics.json`` of ``hdfrms run``) with its axis values and
a status: ``ok``; ``diverged`` (a :class:`~hdfrms_mj.errors.DivergenceError`, with the time
``diverged_at_s`` and the place ``diverged_where`` taken from its message); ``error`` (an
:class:`~hdfrms_mj.errors.HdfrmsError`); or ``failed`` (any other exception, with its type),
so that one bad run never stops a sweep. ``wall_time_s`` is the run's whole cost in s
(building the model and the controller included).
"""

from __future__ import annotations

import dataclasses
import re
import time

from hdfrms_mj.errors import DivergenceError, HdfrmsError
from hdfrms_mj.sweep import presets
from hdfrms_mj.sweep.scenario import RunSpec

OK, DIVERGED, ERROR, FAILED = "ok", "diverged", "error", "failed"
_TIME = re.compile(r"\bt = ([-+0-9.eE]+) s")
_WHERE = re.compile(r"actuator (\w+)|huge [\w ]+? at ([\w ]+?)(?: \(|$)")


def execute(scenario) -> dict:
    """The metrics of one run through the project's Python API (``hdfrms_mj.api.run``): the
    one adapter between the engine and the simulator (every option is in the scenario)."""
    from hdfrms_mj.api import run

    return run(scenario).metrics


def divergence_place(message: str) -> tuple[float | None, str]:
    """(time in s, actuator or joint) named by a DivergenceError's message."""
    t = _TIME.search(message)
    where = _WHERE.search(message)
    return (float(t.group(1)) if t else None,
            (where.group(1) or where.group(2)) if where else "")


def _one_line(text: str) -> str:
    return " ".join(text.split())


def run_one(spec: RunSpec) -> dict:
    """Run ``spec`` alone and return its row (never raises for a run's own failure)."""
    started = time.perf_counter()
    scenario = spec.scenario
    row = {"run_id": spec.run_id, "values": spec.values, "repeat": spec.repeat,
           "seed": scenario.seed, "controller": scenario.controller,
           "preset": spec.preset_label, "status": OK, "message": "",
           "diverged_at_s": None, "diverged_where": "", "metrics": None}
    try:
        if spec.preset_toml:
            scenario = dataclasses.replace(scenario,
                                           preset=presets.write_variant(spec.preset_toml))
        metrics = execute(scenario)
        metrics["preset"] = spec.preset_label  # not the variant's temporary path
        row["metrics"] = metrics
    except DivergenceError as exc:
        row["status"], row["message"] = DIVERGED, _one_line(str(exc))
        row["diverged_at_s"], row["diverged_where"] = divergence_place(str(exc))
    except HdfrmsError as exc:
        row["status"], row["message"] = ERROR, _one_line(str(exc))
    except Exception as exc:  # a bug in one run must not stop the others; it is reported
        row["status"], row["message"] = FAILED, _one_line(f"{type(exc).__name__}: {exc}")
    row["wall_time_s"] = time.perf_counter() - started
    return row
