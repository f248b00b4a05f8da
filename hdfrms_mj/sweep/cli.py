"""``hdfrms sweep FILE.toml --out DIR [--workers N] [--address ADDR] [--resume]`` and
``hdfrms bench --sweep``: the command-line side of the sweep engine.

``add_sweep_parser(subparsers)`` registers the subcommand; ``cmd_sweep(args)`` runs it. Order
of the checks, so that a bad input writes nothing: Ray installed, the sweep file (every run
built), ``--workers``, the output folder (another sweep there is refused), the cluster's
address (reached within seconds); only then the folder is created and runs start.
"""

from __future__ import annotations

from pathlib import Path

from hdfrms_mj.errors import HdfrmsError


def add_sweep_parser(subparsers):
    """Register ``hdfrms sweep`` on an argparse subparsers object; return its parser."""
    p = subparsers.add_parser(
        "sweep", help="parameter and Monte-Carlo sweeps on Ray (local, or a cluster)")
    p.add_argument("file", help="sweep file (TOML), or a shipped study: robustness, segments, "
                   "critic-starts")
    p.add_argument("--out", required=True, help="output folder (rows, results.csv, plots)")
    p.add_argument("--workers", help="local Ray workers (default: this machine's cores); with "
                                     "--address, tasks in flight (default: the cluster's CPUs)")
    p.add_argument("--address", help="a running Ray cluster: auto, HOST:PORT or "
                                     "ray://HOST:PORT (default: start a local instance)")
    p.add_argument("--resume", action="store_true",
                   help="go on with the sweep in --out, skipping the runs already written")
    p.set_defaults(func=cmd_sweep)
    return p


def _workers(text) -> int | None:
    if text is None:
        return None
    try:
        value = int(text)
    except ValueError:
        raise HdfrmsError(f"--workers {text!r} must be a whole number") from None
    if value < 1:
        raise HdfrmsError(f"--workers {value} must be at least 1")
    return value


def _counts(rows: list[dict]) -> str:
    counts = {}
    for row in rows:
        counts[row["status"]] = counts.get(row["status"], 0) + 1
    return ", ".join(f"{n} {status}" for status, n in sorted(counts.items()))


def cmd_sweep(args) -> int:
    """Run a sweep file into ``args.out`` (see the module docstring for the checks)."""
    from hdfrms_mj.sweep import engine, report, store
    from hdfrms_mj.sweep.spec import describe, load_sweep

    engine.require_ray()
    sweep = load_sweep(args.file)
    runs = sweep.runs()
    fingerprint = sweep.fingerprint(runs)
    workers = _workers(getattr(args, "workers", None))
    address = getattr(args, "address", None)
    out = Path(args.out)
    done = store.check_out(out, fingerprint, bool(getattr(args, "resume", False)))
    pending = [r for r in runs if r.run_id not in done]
    stats = {"elapsed_s": 0.0, "received": 0, "failures": [], "workers": 0}
    if pending:
        with engine.session(workers, address) as ray:
            n = workers or (engine.cluster_cpus(ray) if address else engine.local_cpus())
            store.start(out, describe(sweep) | {"fingerprint": fingerprint})
            writer = store.RowWriter(out, done)
            print(f"sweep {sweep.name}: {sweep.count} runs, {len(done)} already done "
                  f"(skipped), {len(pending)} to run on {n} workers "
                  f"({'cluster ' + address if address else 'local Ray'})", flush=True)
            stats.update(engine.execute(pending, workers=n, on_row=writer,
                                        chunk_runs=sweep.chunk_runs, label=sweep.name,
                                        done=len(done), streaming=engine.streams(address)))
            stats["workers"], stats["written"] = n, writer.written
    rows = store.load_rows(out, sweep.count)
    missing = [i for i, row in enumerate(rows) if row is None]
    if missing:
        why = stats["failures"][0] if stats["failures"] else "their tasks did not return"
        raise HdfrmsError(f"{len(missing)} of {sweep.count} runs did not finish ({why}); "
                          f"run again with --resume to finish them")
    written = [store.write_results(out, rows, sweep.axis_names)]
    written += report.write_report(out, sweep, rows, stats)
    print(f"sweep {sweep.name}: {_counts(rows)}; {stats.get('written', 0)} runs done now in "
          f"{stats['elapsed_s']:.1f} s; wrote " + ", ".join(str(p) for p in written))
    return 0


def cmd_bench_sweep(args) -> int:
    """``hdfrms bench --sweep``: runs per second on 1 and 2 workers and the engine's cost."""
    from hdfrms_mj.outputs.files import write_json
    from hdfrms_mj.sweep.bench import bench_sweep

    json_path = getattr(args, "json", None)
    if json_path and not Path(json_path).parent.is_dir():
        raise HdfrmsError(f"cannot write {json_path}: its folder does not exist")
    r = bench_sweep()
    print(f"sweep engine, {r['runs']} runs of {r['duration_s']:g} s "
          f"({r['run_cost_s']:.2f} s each alone):")
    for w in (1, 2):
        print(f"  {w} worker{'s' if w > 1 else ' '}: {r[f'runs_per_s_{w}']:.3f} runs/s")
    print(f"  speed-up {r['speedup']:.2f}x on {r['cpus']} cores; engine overhead "
          f"{1e3 * r['overhead_per_run_s']:.1f} ms per run = "
          f"{100 * r['overhead_fraction_10s']:.2f} % of a 10 s run "
          f"({r['cost_10s_run_s']:.2f} s); Ray start {r['ray_start_s']:.1f} s (excluded)")
    if json_path:
        print(f"wrote {write_json(json_path, r)}")
    return 0
