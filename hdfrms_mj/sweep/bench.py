"""Throughput of the sweep engine (``hdfrms bench --sweep``): runs per second on 1 and 2
workers, and what the engine costs per run, all in one Ray instance started once.

The same ``runs`` short runs (``uncertain-300kg``, composite controller, ``duration_s`` of
simulated time, seeds from their run ids) go through the engine with at most 1, then at
most 2 tasks in flight, after a warm-up that starts both workers (Ray's start and the
workers' first imports are excluded). Engine overhead per run:

    overhead = (T_1 - sum_i w_i) / runs,

T_1 the elapsed time on one worker and w_i each run's own wall time measured inside the
worker (model, controller and simulation); it holds the task submission, the streaming of
rows back and the driver's atomic row writes. It is set against a 10 s run's cost
c_10 = b + 10 s (l / d), b the build time and l the simulated loop's time of a run of d s.
"""

from __future__ import annotations

import statistics
import tempfile
import time

from hdfrms_mj.sweep.engine import execute, local_cpus, session
from hdfrms_mj.sweep.spec import sweep_from_dict
from hdfrms_mj.sweep.store import RUNS, RowWriter


def bench_runs(runs: int, duration_s: float) -> list:
    """``runs`` runs of ``duration_s`` s of uncertain-300kg, each with its own seed."""
    raw = {"sweep": {"scenario": "uncertain-300kg", "duration_s": duration_s,
                     "repeats": runs, "seed": 1}, "axes": {}}
    return sweep_from_dict(raw, "bench", "bench").runs()


def _timed(specs: list, workers: int, chunk_runs: int) -> tuple[float, list[dict]]:
    rows = []
    with tempfile.TemporaryDirectory(prefix="hdfrms-bench-") as folder:
        writer = RowWriter(folder, set())
        (writer.out / RUNS).mkdir()

        def keep(row):
            writer(row)  # the driver's atomic write, as in a sweep
            rows.append(row)

        stats = execute(specs, workers=workers, on_row=keep, chunk_runs=chunk_runs,
                        progress=False)
    return stats["elapsed_s"], sorted(rows, key=lambda r: r["run_id"])


def _same_results(a: list[dict], b: list[dict]) -> bool:
    def strip(row):
        return {k: v for k, v in (row["metrics"] or {}).items() if k != "wall_time_s"}
    return [strip(r) for r in a] == [strip(r) for r in b]


def bench_sweep(runs: int = 16, duration_s: float = 3.0) -> dict:
    """Runs per second on 1 and 2 workers, speed-up, and the engine's overhead per run."""
    specs = bench_runs(runs, duration_s)
    chunk = max(1, runs // 4)  # 4 tasks: 4 in turn on 1 worker, 2 rounds on 2
    started = time.perf_counter()
    with session(workers=2):
        ray_start = time.perf_counter() - started
        execute(bench_runs(2, 0.05), workers=2, on_row=lambda _row: None, chunk_runs=1,
                progress=False)  # both workers up, kernels loaded
        t1, rows1 = _timed(specs, 1, chunk)
        t2, rows2 = _timed(specs, 2, chunk)
    walls = [r["wall_time_s"] for r in rows1]
    loops = [r["metrics"]["wall_time_s"] for r in rows1]
    build = statistics.fmean(w - lp for w, lp in zip(walls, loops, strict=True))
    cost_10s = build + 10.0 * statistics.fmean(loops) / duration_s
    overhead = (t1 - sum(walls)) / runs
    return {"runs": runs, "duration_s": duration_s, "cpus": local_cpus(),
            "ray_start_s": ray_start, "elapsed_1_s": t1, "elapsed_2_s": t2,
            "runs_per_s_1": runs / t1, "runs_per_s_2": runs / t2, "speedup": t1 / t2,
            "run_cost_s": statistics.fmean(walls), "overhead_per_run_s": overhead,
            "cost_10s_run_s": cost_10s, "overhead_fraction_10s": overhead / cost_10s,
            "identical_on_1_and_2": _same_results(rows1, rows2),
            "statuses": sorted({r["status"] for r in rows1 + rows2})}


def bench_text(r: dict) -> str:
    """What ``hdfrms bench --sweep`` prints of :func:`bench_sweep`'s ``r``."""
    lines = [f"sweep engine, {r['runs']} runs of {r['duration_s']:g} s "
             f"({r['run_cost_s']:.2f} s each alone):"]
    lines += [f"  {w} worker{'s' if w > 1 else ' '}: {r[f'runs_per_s_{w}']:.3f} runs/s"
              for w in (1, 2)]
    lines.append(f"  speed-up {r['speedup']:.2f}x on {r['cpus']} cores; engine overhead "
                 f"{1e3 * r['overhead_per_run_s']:.1f} ms per run = "
                 f"{100 * r['overhead_fraction_10s']:.2f} % of a 10 s run "
                 f"({r['cost_10s_run_s']:.2f} s); Ray start {r['ray_start_s']:.1f} s (excluded)")
    return "\n".join(lines)
