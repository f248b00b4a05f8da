"""Named scenarios as they are, through the sweep engine: what ``hdfrms table4`` runs.

``run_cases(names)`` gives each scenario's ``metrics.json`` dict, each case one Ray task on a
local instance (or a cluster with ``address``), with the scenario's own seed, so the
numbers are those of ``hdfrms run NAME``. Without Ray it runs the same ``run_one`` in this
process, one case after the other (Ray is an extra; ``hdfrms table4`` must not need it).
"""

from __future__ import annotations

from hdfrms_mj.errors import DivergenceError, HdfrmsError
from hdfrms_mj.sweep.runner import DIVERGED, OK, run_one
from hdfrms_mj.sweep.spec import table_runs


def _rows_with_ray(specs: list, workers: int | None, address: str | None,
                   progress: bool) -> dict[int, dict]:
    from hdfrms_mj.sweep.engine import cluster_cpus, execute, local_cpus, session, streams

    rows = {}
    with session(workers or min(local_cpus(), len(specs)), address) as ray:
        n = workers or (cluster_cpus(ray) if address else min(local_cpus(), len(specs)))
        execute(specs, workers=n, on_row=lambda row: rows.setdefault(row["run_id"], row),
                chunk_runs=1, progress=progress, label="cases", streaming=streams(address))
    return rows


def run_cases(names, *, workers: int | None = None, address: str | None = None,
              progress: bool = True, duration_s: float | None = None,
              fidelity: str | None = None, preset: str | None = None) -> dict[str, dict]:
    """{scenario name: metrics} of the named scenarios (``duration_s``, ``fidelity`` and
    ``preset`` override theirs); a case that diverges raises :class:`DivergenceError` (its
    message), any other failure :class:`HdfrmsError`."""
    specs = table_runs(tuple(names), duration_s, fidelity, preset)
    try:
        import ray  # noqa: F401
    except ImportError:
        rows = {spec.run_id: run_one(spec) for spec in specs}
    else:
        rows = _rows_with_ray(specs, workers, address, progress)
    out = {}
    for spec in specs:
        name = spec.values["scenario"]
        row = rows.get(spec.run_id)
        if row is None:
            raise HdfrmsError(f"{name}: its task did not return (a worker died repeatedly)")
        if row["status"] == DIVERGED:
            raise DivergenceError(f"{name}: {row['message']}")
        if row["status"] != OK:
            raise HdfrmsError(f"{name}: {row['message']}")
        out[name] = row["metrics"]
    return out
