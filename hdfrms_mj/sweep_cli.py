"""``hdfrms sweep FILE.toml --out DIR [--workers N] [--address ADDR] [--resume]``: the
command-line side of :func:`hdfrms_mj.api.sweep` (registered by hdfrms_mj.cli).

``add_sweep_parser(subparsers)`` registers the subcommand; ``cmd_sweep(args)`` runs it. Order
of the checks, so that a bad input writes nothing: Ray installed, the sweep file (every run
built), ``--workers``, the output folder (another sweep there is refused), the cluster's
address (reached within seconds); only then the folder is created and runs start.
"""

from __future__ import annotations


def add_sweep_parser(subparsers):
    """Register ``hdfrms sweep`` on an argparse subparsers object; return its parser."""
    p = subparsers.add_parser(
        "sweep", help="parameter and Monte-Carlo sweeps on Ray (local, or a cluster)")
    p.add_argument("file", help="sweep file (TOML), or a shipped study: robustness, segments, "
                   "critic-starts, model-error, model-error-random")
    p.add_argument("--out", required=True, help="output folder (rows, results.csv, plots)")
    p.add_argument("--workers", help="local Ray workers (default: this machine's cores); with "
                                     "--address, tasks in flight (default: the cluster's CPUs)")
    p.add_argument("--address", help="a running Ray cluster: auto, HOST:PORT or "
                                     "ray://HOST:PORT (default: start a local instance)")
    p.add_argument("--resume", action="store_true",
                   help="go on with the sweep in --out, skipping the runs already written")
    p.set_defaults(func=cmd_sweep)
    return p


def cmd_sweep(args) -> int:
    """Run a sweep file into ``args.out``: :func:`hdfrms_mj.api.sweep` (its docstring gives
    the order of the checks)."""
    from hdfrms_mj import api

    result = api.sweep(args.file, args.out, workers=getattr(args, "workers", None),
                       address=getattr(args, "address", None),
                       resume=bool(getattr(args, "resume", False)),
                       announce=lambda line: print(line, flush=True))
    print(result.text())
    return 0
