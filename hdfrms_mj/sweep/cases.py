"""Named scenarios as they are, through the sweep engine: ``hdfrms table4 --workers N`` (or
``--address``), ``api.table4(workers=..., address=...)``.

``run_cases(names)`` gives each scenario's ``metrics.json`` dict, with the scenario's own
seed, so the numbers are those of ``hdfrms run NAME``: asked for ``workers`` or a cluster's
``address``, each case one Ray task on a local instance of that many workers (or on that
cluster); asked for neither, the same ``run_one`` in this process, one case after the other,
without importing Ray. :func:`table4_on_workers` is the Table 4 of
:func:`hdfrms_mj.runs.results.table4_runs` through it.
"""

from __future__ import annotations

from hdfrms_mj.errors import DivergenceError, HdfrmsError
from hdfrms_mj.runs.metrics import PAPER_TABLE4, TABLE4_CASES
from hdfrms_mj.runs.results import Table4, table4_cases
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


def _diverged(name: str, row: dict) -> DivergenceError:
    """The DivergenceError of a diverged row, its fields from the row's."""
    return DivergenceError(f"{name}: {row['message']}", time_s=row["diverged_at_s"],
                           step=row.get("diverged_step"), where=row["diverged_where"],
                           state=row.get("diverged_state"))


def run_cases(names, *, workers: int | None = None, address: str | None = None,
              progress: bool = True, duration_s: float | None = None,
              fidelity: str | None = None, preset: str | None = None) -> dict[str, dict]:
    """{scenario name: metrics} of the named scenarios (``duration_s``, ``fidelity`` and
    ``preset`` override theirs), on Ray where ``workers`` or ``address`` asks for it, else
    in this process; a case that diverges raises :class:`DivergenceError` (its message and
    fields), any other failure :class:`HdfrmsError`."""
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):
        raise HdfrmsError(f"workers = {workers!r} must be a whole number of at least 1")
    specs = table_runs(tuple(names), duration_s, fidelity, preset)
    if workers is None and not address:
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
            raise _diverged(name, row)
        if row["status"] != OK:
            raise HdfrmsError(f"{name}: {row['message']}")
        out[name] = row["metrics"]
    return out


def table4_on_workers(*, workers: int | None = None, address: str | None = None,
                      progress: bool = True, fused: bool = True, fidelity: str | None = None,
                      preset: str | None = None, duration_s: float | None = None) -> Table4:
    """The Table 4 cases (checked as :func:`~hdfrms_mj.runs.results.table4_cases` checks
    them), each one Ray task: ``workers`` local workers or the cluster at ``address`` (the
    fused loop only: ``fused=False`` runs in this process)."""
    if not fused:
        raise HdfrmsError("table4 runs the general loop (fused=False) in this process only: "
                          "drop workers and address")
    table4_cases(fidelity, preset, duration_s)  # every check before Ray starts
    metrics = run_cases(TABLE4_CASES, workers=workers, address=address, progress=progress,
                        fidelity=fidelity, preset=preset, duration_s=duration_s)
    return Table4(TABLE4_CASES, metrics, PAPER_TABLE4, fidelity, preset, duration_s)
