"""The ``hdfrms`` command line: it parses arguments, calls :mod:`hdfrms_mj.api` (or the tool a
command names) and prints.

Arguments are converted and checked by the parser (``type=`` functions and ``choices=``): a
bad value ends in one line ``hdfrms: error: argument --steps: ...`` and exit status 2. Every
other problem (:class:`~hdfrms_mj.errors.HdfrmsError`) ends the same way, without a traceback
and without partial output files.
"""

from __future__ import annotations

import argparse
import json
import sys

from hdfrms_mj import inputs
from hdfrms_mj.arguments import (
    add_output_options,
    add_warmup_parser,
    duration,
    exaggeration,
    json_file,
    mp4_file,
    nonnegative,
    output_dir,
    payload_kg,
    port,
    positive,
    seed,
    segments,
    steps,
    xml_file,
)
from hdfrms_mj.baselines_cli import TASKS, add_baselines_parser
from hdfrms_mj.errors import HdfrmsError
from hdfrms_mj.outputs.files import check_output_dir, own_folder
from hdfrms_mj.outputs.progress import ProgressBars

CONTROLLERS = ("composite", "asmc", "pid")
FIDELITIES = ("paper", "physical")
PLANTS = ("mujoco", "amm")
DEMO_OUT = "videos/demo"
CLOSED_LOOP = ("run", "demo", "learning", "table4", "bench", "baselines", "warmup")


# -- printing --------------------------------------------------------------------------------

def _print_run(result) -> None:
    from hdfrms_mj.outputs.reports import metrics_text

    for c in result.comparisons:
        if c.diverged:
            print(f"comparator {c.metrics['controller']}: {c.diverged}")
    s, m = result.scenario, result.metrics
    print(f"{s.name}: controller {m['controller']}, {s.preset} preset, {s.fidelity} fidelity")
    print(metrics_text(m, s.fidelity))
    _print_written(result.files)


def _print_written(paths) -> None:
    """The last line of a command that wrote files: which (nothing printed for none)."""
    if paths:
        print("wrote " + ", ".join(str(p) for p in paths))


# -- commands --------------------------------------------------------------------------------

def cmd_scenarios(args) -> int:
    """List the shipped scenarios."""
    from hdfrms_mj import api

    del args
    for name, s in api.scenarios().items():
        print(f"{name:<18} {s.description}")
    print("(a path to your own scenario TOML works wherever a name does)")
    return 0


def cmd_run(args) -> int:
    """One scenario with the comparisons asked for: :func:`hdfrms_mj.api.study`."""
    from hdfrms_mj import api

    options = {"switching": "sgn"} if args.sgn else {}
    options.update({k: getattr(args, k) for k in ("critic_init", "critic_law", "learning_rate")
                    if getattr(args, k, None) is not None})
    with ProgressBars() as bars:
        result = api.study(
            args.scenario, controller=args.controller, fidelity=args.fidelity,
            preset=args.preset, payload_kg=args.payload, segments=args.segments,
            duration_s=args.duration, seed=args.seed, plant=args.plant,
            compare_amm=args.compare_amm, compare_switching=args.compare_switching,
            out_dir=args.out, video=args.video, exaggeration=args.exaggeration,
            progress=bars, **options)
    _print_run(result)
    return 0


def cmd_demo(args) -> int:
    """The headline run: uncertain-600kg, video, sat against sgn."""
    from hdfrms_mj import api
    from hdfrms_mj.runs.results import run_file_names

    print("demo: scenario uncertain-600kg (composite control, 600 kg, uncertainties), then "
          "the same run with sgn switching for currents_sat_vs_sgn.png, then video.mp4",
          flush=True)
    # a re-run into the default folder replaces a previous demo's files (nothing else there)
    again = own_folder(args.out, DEMO_OUT, run_file_names(True, ["currents_sat_vs_sgn.png"]))
    if again:
        print(f"demo: replacing the previous demo's files in {args.out}", flush=True)
    with ProgressBars() as bars:
        result = api.study("uncertain-600kg", compare_switching=True, out_dir=args.out,
                           video=True, exaggeration=args.exaggeration, progress=bars,
                           duration_s=args.duration, overwrite=again)
    _print_run(result)
    return 0


def cmd_render(args) -> int:
    """Replay a saved run into a video."""
    from hdfrms_mj import api

    with ProgressBars() as bars:
        frames = api.render(args.log, args.out, args.exaggeration, progress=bars)
    print(f"wrote {args.out} ({frames} frames)")
    return 0


def cmd_table4(args) -> int:
    """The six Table 4 cases beside the paper's."""
    from hdfrms_mj import api
    from hdfrms_mj.outputs.reports import table4_text

    with ProgressBars() as bars:
        table = api.table4(progress=bars, fidelity=args.fidelity, preset=args.preset,
                           duration_s=args.duration)
    print(table4_text(table.as_dict()))
    if args.json:
        _print_written([table.save(args.json)])
    return 0


def cmd_bench(args) -> int:
    """Closed-loop cost against bare mj_step (or, with --sweep, the sweep engine's)."""
    if args.sweep:
        from hdfrms_mj.sweep.cli import cmd_bench_sweep

        return cmd_bench_sweep(args)
    if args.suite:
        from hdfrms_mj.tools.bench import report_suite

        return report_suite(args.task, args.steps, args.json)
    from hdfrms_mj.tools.bench import report

    return report(args.steps, args.json)


def cmd_model(args) -> int:
    """Write the generated MJCF and print a summary."""
    import mujoco

    from hdfrms_mj.design.beam import CLAMPED, PINNED
    from hdfrms_mj.outputs.files import all_or_nothing, write_text
    from hdfrms_mj.params import load_preset
    from hdfrms_mj.plant.linear import link3_frequencies_hz
    from hdfrms_mj.plant.model import build

    preset = load_preset(args.preset)
    arm = build(preset, args.segments, args.payload)
    with all_or_nothing():
        write_text(args.xml, arm.xml)
        try:
            mujoco.MjModel.from_xml_path(str(args.xml))  # what a user will do with it
        except ValueError as exc:
            raise HdfrmsError("the written model does not load back ("
                              + "; ".join(str(exc).split("\n")) + ")") from None
    n = min(2, arm.segments) if arm.segments > 1 else 1
    free = link3_frequencies_hz(arm, PINNED, n)
    locked = link3_frequencies_hz(arm, CLAMPED, n)
    m = arm.model
    summary = {
        "preset": preset.name,
        "segments": arm.segments,
        "payload_kg": float(m.body_mass[arm.payload_body]),
        "total_mass_kg": float(m.body_mass.sum()),
        "dof": int(m.nv),
        "timestep_s": float(m.opt.timestep),
        "link3_hz_theta3_free": [round(float(f), 4) for f in free],
        "link3_hz_theta3_locked": [round(float(f), 4) for f in locked],
        "xml": str(args.xml),
    }
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(f"wrote {args.xml}  (preset {preset.name}, N = {arm.segments} segments)")
        print(f"  total mass        {summary['total_mass_kg']:.3f} kg "
              f"(payload {summary['payload_kg']:g} kg)")
        print(f"  degrees of freedom {m.nv}  (theta1-3 + {arm.segments} link-3 hinges)")
        print("  link 3 bending, theta3 free   " + " / ".join(f"{f:.3f}" for f in free) + " Hz")
        print("  link 3 bending, theta3 locked " + " / ".join(f"{f:.3f}" for f in locked) + " Hz")
    return 0


def cmd_feasibility(args) -> int:
    """Actuator demand against capacity along the paper's trajectory (H4)."""
    from hdfrms_mj.outputs.files import write_json
    from hdfrms_mj.params import load_preset
    from hdfrms_mj.tools.feasibility import feasibility, report_lines

    report = feasibility(load_preset(args.preset), args.payload)
    print("\n".join(report_lines(report)))
    if args.json:
        _print_written([write_json(args.json, report.as_dict())])
    return 0


def cmd_validate(args) -> int:
    """MuJoCo chain against the assumed-mode model and exact beam theory."""
    from hdfrms_mj.outputs.files import write_json
    from hdfrms_mj.params import load_preset
    from hdfrms_mj.tools import validate

    preset = load_preset(args.preset)
    if args.report:
        check_output_dir(args.report)  # new or empty (or --overwrite), before the work
    result = validate.run(preset, args.report, progress=lambda msg: print(f"  {msg}",
                                                                          flush=True))
    from hdfrms_mj.outputs.validation_report import REPORT_FILES, summary_markdown

    print(summary_markdown(result))
    written = [args.report / name for name in REPORT_FILES] if args.report else []
    if args.json:
        written.append(write_json(args.json, result))
    _print_written(written)
    return 0


def _check_rig_steps(duration_s: float, dt_s: float) -> None:
    """A rig run of at most inputs.MAX_DURATION_S and inputs.MAX_STEPS steps of dt_s."""
    inputs.duration_s(duration_s, "rig [run] duration_s")
    if duration_s / dt_s > inputs.MAX_STEPS:
        raise HdfrmsError(f"rig run of {duration_s:g} s in steps of {dt_s:g} s would take "
                          f"{duration_s / dt_s:.3g} steps (at most {inputs.MAX_STEPS}): "
                          "a larger dt_s")


def cmd_rig(args) -> int:
    """The one-cylinder test rig (issue 8)."""
    import numpy as np

    from hdfrms_mj.outputs.files import atomic_write, output_folder, write_json
    from hdfrms_mj.tools import rig

    inputs.parse_toml(inputs.read_text(args.file, "rig file"), f"rig file {args.file}")
    spec = rig.load_rig(args.file)
    dt = args.dt
    if dt is not None and dt > spec.run["duration_s"]:
        raise HdfrmsError(f"--dt {dt:g} must be shorter than the run")
    _check_rig_steps(spec.run["duration_s"], spec.run["dt_s"] if dt is None else dt)
    if args.reference and not spec.ideal:
        raise HdfrmsError("--reference solves the ideal rig only: remove the optional effects")
    names = ["rig.npz", "rig.json", "rig.png"] + (["reference.npz"] if args.reference else [])
    check_output_dir(args.out, names)  # before the run
    run = rig.simulate(spec, dt)
    summary = rig.summary(run)  # us per step beside a bare mj_step of the same model
    ref = None
    if args.reference:
        ref = rig.reference(spec, run.t)
        summary["reference_wall_time_s"] = ref.wall_time_s
        summary["max_angle_error_rad"] = float(np.abs(run.theta - ref.theta).max())
        summary["max_pressure_error_pa"] = float(max(np.abs(run.p1 - ref.p1).max(),
                                                     np.abs(run.p2 - ref.p2).max()))
    from hdfrms_mj.outputs.rig_plot import plot_rig

    with output_folder(args.out, names) as out:
        if ref is not None:
            atomic_write(out / "reference.npz", lambda p: np.savez(p, **ref.as_arrays()))
        atomic_write(out / "rig.npz", lambda p: np.savez(p, **run.as_arrays()))
        write_json(out / "rig.json", summary)
        if args.json:
            write_json(args.json, summary)
        plot_rig(run, ref, out / "rig.png")
    print(f"rig {spec.source}: {run.steps} steps of {run.dt_s:g} s in {run.wall_time_s:.2f} s "
          f"({summary['us_per_step']:.2f} us/step against {summary['bare_us_per_step']:.2f} us "
          f"for a bare mj_step of the same model: x{summary['ratio_to_bare']:.2f})")
    if ref is not None:
        print(f"  against the SciPy reference: angle {summary['max_angle_error_rad']:.2e} rad, "
              f"pressure {summary['max_pressure_error_pa'] / 1e3:.2f} kPa (max)")
    written = [out / name for name in names] + ([args.json] if args.json else [])
    print("  wrote " + ", ".join(str(p) for p in written))
    return 0


def cmd_view(args) -> int:
    """Serve a saved run in MuJoCo Studio's web viewer (playback, no simulation)."""
    from hdfrms_mj.outputs.run_log import load_run_log
    from hdfrms_mj.viewer.serve import serve

    log = load_run_log(args.log)  # every problem with the file ends here, before serving
    serve(log, args.log, host=args.host, port=args.port, open_browser=not args.no_browser,
          playing=not args.paused)
    return 0


# -- the parser ------------------------------------------------------------------------------

class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line on stderr and exit status 2."""

    def error(self, message):
        print(f"hdfrms: error: {inputs.printable(message, 600)}", file=sys.stderr)
        raise SystemExit(2)


def _preset(p: argparse.ArgumentParser, default: str | None = "paper") -> None:
    p.add_argument("--preset", default=default,
                   help="shipped preset name (paper, feasible) or path to a TOML file"
                   + (" (default: the scenario's)" if default is None else ""))


def _run_options(p: argparse.ArgumentParser, with_scenario: bool = True) -> None:
    if with_scenario:
        p.add_argument("scenario", help="scenario name (hdfrms scenarios) or TOML path")
        p.add_argument("--controller", choices=CONTROLLERS, help="the controller")
        p.add_argument("--fidelity", choices=FIDELITIES, help="hydraulic fidelity")
        _preset(p, None)
        p.add_argument("--payload", type=payload_kg,
                       help="constant payload in kg (overrides the schedule)")
        p.add_argument("--segments", type=segments, help="hinges of link 3")
        p.add_argument("--duration", type=duration, help="simulated seconds")
        p.add_argument("--seed", type=seed, help="random seed of the uncertainty")
        p.add_argument("--video", action="store_true", help="also write video.mp4")
        p.add_argument("--sgn", action="store_true",
                       help="servo switching with sgn instead of sat (paper Figure 11)")
        p.add_argument("--compare-switching", action="store_true",
                       help="also run with sgn and plot the currents against sat")
        p.add_argument("--plant", choices=PLANTS, default="mujoco",
                       help="mujoco (default) or amm: the assumed-mode model in the same loop")
        p.add_argument("--critic-init", help="critic start: optimal, paper, zero, scaled:K, "
                       "random:SEED (controllers/critic_learning.py)")
        p.add_argument("--critic-law", choices=("gradient", "ls"), help="critic learning law")
        p.add_argument("--learning-rate", type=nonnegative,
                       help="critic learning rate (0 freezes)")
        p.add_argument("--compare-amm", action="store_true",
                       help="also run on the AMM plant and plot the two (plants.png)")
    p.add_argument("--exaggeration", type=exaggeration, default=1.0,
                   help="deflection factor in the video (0 < x <= 1000)")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="hdfrms",
                     description="Hydraulic-driven flexible robotic manipulator in MuJoCo.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    p = sub.add_parser("model", help="write the generated MJCF and print its summary")
    _preset(p)
    p.add_argument("--segments", type=segments, default=10,
                   help="hinges of link 3, 1 <= N <= 200 (default 10)")
    p.add_argument("--payload", type=payload_kg, default=0.0,
                   help="payload mass in kg (default 0)")
    p.add_argument("--xml", type=xml_file, required=True, help="where to write the MJCF")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=cmd_model)

    p = sub.add_parser("feasibility", help="actuator demand against capacity along a trajectory")
    _preset(p)
    p.add_argument("--payload", type=payload_kg, default=600.0,
                   help="payload mass in kg (default 600)")
    p.add_argument("--json", type=json_file, help="also write the report as JSON to this file")
    p.set_defaults(func=cmd_feasibility)

    p = sub.add_parser("scenarios", help="list the named scenarios")
    p.set_defaults(func=cmd_scenarios)

    p = sub.add_parser("run", help="run a scenario: metrics.json, log.npz, plots, video")
    _run_options(p)
    p.add_argument("--out", type=output_dir, required=True, help="output folder")
    p.set_defaults(func=cmd_run)

    from hdfrms_mj.learning_cli import add_learning_parser

    add_learning_parser(sub)

    p = sub.add_parser("demo", help="the headline run: 600 kg, uncertainty, composite control")
    _run_options(p, with_scenario=False)
    p.add_argument("--out", type=output_dir, default=DEMO_OUT,
                   help=f"output folder (default {DEMO_OUT}, where a re-run replaces the "
                        "previous demo's files)")
    p.add_argument("--duration", type=duration,
                   help="simulated seconds (default the scenario's 10; shorter for a quick look)")
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser("render", help="replay a saved run into a video")
    p.add_argument("log", help="log.npz of hdfrms run")
    p.add_argument("--out", type=mp4_file, required=True, help="the .mp4 to write")
    p.add_argument("--exaggeration", type=exaggeration, default=1.0,
                   help="deflection factor (0 < x <= 1000)")
    p.set_defaults(func=cmd_render)

    p = sub.add_parser("view", help="play a saved run back in the browser (MuJoCo Studio)")
    p.add_argument("log", help="log.npz of hdfrms run")
    p.add_argument("--host", default="127.0.0.1",
                   help="interface to listen on (default 127.0.0.1: this machine only)")
    p.add_argument("--port", type=port, default=0,
                   help="port (default 0: the first free from 8080)")
    p.add_argument("--no-browser", action="store_true", help="only print the URL")
    p.add_argument("--paused", action="store_true", help="start paused on the first frame")
    p.set_defaults(func=cmd_view)

    p = sub.add_parser("table4", help="the six Table 4 cases, ours beside the paper's")
    p.add_argument("--fidelity", choices=FIDELITIES,
                   help="hydraulic fidelity of every case (default: the cases', paper)")
    _preset(p, None)
    p.add_argument("--duration", type=duration,
                   help="cut every case to this many seconds, past 6 (payload-ramp ends its ramp "
                        "there; default: 10 s, as the paper's values)")
    p.add_argument("--json", type=json_file, help="write the numbers to this file")
    p.set_defaults(func=cmd_table4)

    p = sub.add_parser("bench", help="throughput against bare MuJoCo stepping")
    p.add_argument("--json", type=json_file, help="write the numbers to this file")
    p.add_argument("--steps", type=steps, default=5000,
                   help="steps per measurement, 1 to 10^7 (default 5000)")
    p.add_argument("--sweep", action="store_true",
                   help="the sweep engine instead: runs/s on 1 and 2 Ray workers, overhead per run")
    p.add_argument("--suite", action="store_true",
                   help="the Gymnasium suite instead: agent steps/s of one env and make_vec K = "
                        "2, 16, 64 beside the bare physics")
    p.add_argument("--task", default="track", help="the suite task for --suite (default track)",
                   choices=TASKS)
    p.set_defaults(func=cmd_bench)

    add_baselines_parser(sub)

    from hdfrms_mj.sweep.cli import add_sweep_parser

    add_sweep_parser(sub)

    p = sub.add_parser("rig", help="one cylinder lifting one rigid boom, from a TOML file")
    p.add_argument("file", help="rig description (see examples/rig_boom.toml)")
    p.add_argument("--out", type=output_dir, required=True, help="output folder")
    p.add_argument("--dt", type=positive, help="time step in s (default: the file's [run] dt_s)")
    p.add_argument("--reference", action="store_true",
                   help="also solve the ideal equations with SciPy (Radau) and compare")
    p.add_argument("--json", type=json_file,
                   help="also write the summary (us per step, bare mj_step, ratio) here")
    p.set_defaults(func=cmd_rig)

    p = sub.add_parser("validate", help="MuJoCo chain against the AMM and exact beam theory")
    _preset(p)
    p.add_argument("--json", type=json_file, help="write the records as JSON to this file")
    p.add_argument("--report", type=output_dir, help="folder for plots and a Markdown summary")
    p.set_defaults(func=cmd_validate)
    add_warmup_parser(sub)
    add_output_options(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help (0), or the parser's one-line error (2)
        return int(exc.code or 0)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    from hdfrms_mj.mujoco_warnings import collected
    from hdfrms_mj.outputs.files import overwriting
    from hdfrms_mj.outputs.progress import announce_compiles

    if args.command not in ("scenarios", "view"):  # those compile nothing
        announce_compiles(args.command in CLOSED_LOOP)  # one line when numba compiles

    # MuJoCo's warnings join the one line, not printed raw; --overwrite for this command
    with collected() as warned, overwriting(getattr(args, "overwrite", False)):
        try:
            code = int(args.func(args) or 0)
        except HdfrmsError as exc:
            said = f"; MuJoCo: {warned[-1]}" if warned else ""
            print(f"hdfrms: error: {inputs.printable(str(exc) + said, 700)}", file=sys.stderr)
            return 2
        except KeyboardInterrupt:
            print("hdfrms: interrupted", file=sys.stderr)
            return 130
    if warned:
        print(f"note: MuJoCo warned {len(warned)} time(s); the last: "
              f"{inputs.printable(warned[-1], 300)}", file=sys.stderr)
    return code

if __name__ == "__main__":
    sys.exit(main())
