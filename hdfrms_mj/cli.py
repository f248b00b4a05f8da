"""The ``hdfrms`` command line.

Every subcommand turns a :class:`~hdfrms_mj.errors.HdfrmsError` into one line on stderr and
exit status 2, without a traceback and without partial output files.
"""

from __future__ import annotations

import argparse
import json
import sys

from hdfrms_mj.errors import HdfrmsError


def _preset_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--preset", default="paper",
                   help="shipped preset name (paper, feasible) or path to a TOML file")


def _payload(text: str) -> float:
    from hdfrms_mj.params import check_payload

    return check_payload(_float(text, "--payload"), "--payload")


def _float(text: str, what: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise HdfrmsError(f"{what} {text!r} is not a number") from None


def _segments(text: str) -> int:
    from hdfrms_mj.params import check_segments

    try:
        value = int(text)
    except ValueError:
        raise HdfrmsError(f"--segments {text!r} must be an integer of at least 1") from None
    return check_segments(value)


def cmd_model(args) -> int:
    """Write the generated MJCF and print a summary."""
    import mujoco

    from hdfrms_mj.design.beam import CLAMPED, PINNED
    from hdfrms_mj.outputs.files import write_text
    from hdfrms_mj.params import load_preset
    from hdfrms_mj.plant.linear import link3_frequencies_hz
    from hdfrms_mj.plant.model import build

    preset = load_preset(args.preset)
    arm = build(preset, _segments(args.segments), _payload(args.payload))
    write_text(args.xml, arm.xml)
    mujoco.MjModel.from_xml_path(str(args.xml))  # what a user will do with it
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
    from hdfrms_mj.design.feasibility import feasibility
    from hdfrms_mj.outputs.files import write_json
    from hdfrms_mj.params import load_preset

    preset = load_preset(args.preset)
    payload = _payload(args.payload)
    if args.json:
        _check_output_file(args.json)
    report = feasibility(preset, payload)
    print(f"preset {preset.name}, payload {payload:g} kg, paper trajectory 0-10 s "
          f"(rigid inverse dynamics; capacity max(A1, A2)(Ps - Pt)|J|)")
    print(f"{'joint':>5} {'max demand':>12} {'max gravity':>12} {'min capacity':>13} "
          f"{'max capacity':>13} {'infeasible':>11} {'(gravity)':>10}")
    for j in report.joints:
        print(f"{j.joint:>5} {j.max_demand_nm / 1e3:>9.1f} kNm {j.max_gravity_nm / 1e3:>9.1f} kNm"
              f" {j.min_capacity_nm / 1e3:>10.1f} kNm {j.max_capacity_nm / 1e3:>10.1f} kNm"
              f" {100 * j.infeasible_fraction:>10.1f}%"
              f" {100 * j.gravity_infeasible_fraction:>9.1f}%")
    print(f"feasible: {str(report.feasible).lower()}")
    if args.json:
        write_json(args.json, report.as_dict())
    return 0


def cmd_validate(args) -> int:
    """MuJoCo chain against the assumed-mode model and exact beam theory."""
    from hdfrms_mj.outputs.files import ensure_writable_dir, write_json
    from hdfrms_mj.params import load_preset
    from hdfrms_mj.tools import validate

    preset = load_preset(args.preset)
    if args.json:
        _check_output_file(args.json)
    if args.report:
        ensure_writable_dir(args.report)
    result = validate.run(preset, args.report, progress=lambda msg: print(f"  {msg}",
                                                                          flush=True))
    from hdfrms_mj.outputs.validation_report import summary_markdown

    print(summary_markdown(result))
    if args.json:
        write_json(args.json, result)
    return 0


def cmd_rig(args) -> int:
    """The one-cylinder test rig (issue 8)."""
    import numpy as np

    from hdfrms_mj.outputs.files import atomic_write, ensure_writable_dir, write_json
    from hdfrms_mj.tools import rig

    spec = rig.load_rig(args.file)
    dt = None
    if args.dt is not None:
        dt = _float(args.dt, "--dt")
        if not dt > 0 or dt > spec.run["duration_s"]:
            raise HdfrmsError(f"--dt {args.dt} must be positive and shorter than the run")
    if args.reference and not spec.ideal:
        raise HdfrmsError("--reference solves the ideal rig only: remove the optional effects")
    out = ensure_writable_dir(args.out)
    run = rig.simulate(spec, dt)
    costs = rig.measure_costs(spec, dt)
    summary = {"steps": run.steps, "dt_s": run.dt_s, "wall_time_s": run.wall_time_s,
               "us_per_step": 1e6 * run.wall_time_s / run.steps, **costs}
    summary["ratio_to_bare_plus_plugin"] = summary["us_per_step"] / (
        costs["bare_us_per_step"] + costs["plugin_us_per_step"])
    ref = None
    if args.reference:
        ref = rig.reference(spec, run.t)
        summary["reference_wall_time_s"] = ref.wall_time_s
        summary["max_angle_error_rad"] = float(np.abs(run.theta - ref.theta).max())
        summary["max_pressure_error_pa"] = float(max(np.abs(run.p1 - ref.p1).max(),
                                                     np.abs(run.p2 - ref.p2).max()))
        atomic_write(out / "reference.npz", lambda p: np.savez(p, **ref.as_arrays()))
    atomic_write(out / "rig.npz", lambda p: np.savez(p, **run.as_arrays()))
    write_json(out / "rig.json", summary)
    from hdfrms_mj.outputs.rig_plot import plot_rig

    plot_rig(run, ref, out / "rig.png")
    print(f"rig {spec.source}: {run.steps} steps of {run.dt_s:g} s in {run.wall_time_s:.2f} s "
          f"({summary['us_per_step']:.1f} us/step; bare mj_step {costs['bare_us_per_step']:.1f}"
          f" + plugin {costs['plugin_us_per_step']:.1f} us)")
    if ref is not None:
        print(f"  against the SciPy reference: angle {summary['max_angle_error_rad']:.2e} rad, "
              f"pressure {summary['max_pressure_error_pa'] / 1e3:.2f} kPa (max)")
    print(f"  wrote {out / 'rig.npz'}, {out / 'rig.json'}, {out / 'rig.png'}")
    return 0


def _check_output_file(path) -> None:
    """Fail early, before any work, if ``path`` cannot be written."""
    import os
    from pathlib import Path

    folder = Path(path).parent if str(Path(path).parent) else Path(".")
    if not folder.is_dir() or not os.access(folder, os.W_OK):
        raise HdfrmsError(f"cannot write {path}: folder {folder} does not exist or is not writable")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hdfrms",
        description="Hydraulic-driven flexible robotic manipulator in MuJoCo.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    p = sub.add_parser("model", help="write the generated MJCF and print its summary")
    _preset_arg(p)
    p.add_argument("--segments", default="10", help="hinges of link 3, N >= 1 (default 10)")
    p.add_argument("--payload", default="0", help="payload mass in kg (default 0)")
    p.add_argument("--xml", required=True, help="where to write the MJCF file")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=cmd_model)

    p = sub.add_parser("feasibility", help="actuator demand against capacity along a trajectory")
    _preset_arg(p)
    p.add_argument("--payload", default="600", help="payload mass in kg (default 600)")
    p.add_argument("--json", help="also write the report as JSON to this file")
    p.set_defaults(func=cmd_feasibility)

    p = sub.add_parser("rig", help="one cylinder lifting one rigid boom, from a TOML file")
    p.add_argument("file", help="rig description (see examples/rig_boom.toml)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--dt", help="time step in s (default: the file's [run] dt_s)")
    p.add_argument("--reference", action="store_true",
                   help="also solve the ideal equations with SciPy (Radau) and compare")
    p.set_defaults(func=cmd_rig)

    p = sub.add_parser("validate", help="MuJoCo chain against the AMM and exact beam theory")
    _preset_arg(p)
    p.add_argument("--json", help="write the records as JSON to this file")
    p.add_argument("--report", help="folder for plots and a Markdown summary")
    p.set_defaults(func=cmd_validate)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse already printed its one-line usage error
        return int(exc.code or 0)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        return int(args.func(args) or 0)
    except HdfrmsError as exc:
        print(f"hdfrms: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("hdfrms: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
