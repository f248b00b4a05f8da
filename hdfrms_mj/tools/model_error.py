"""Model error: the controller designed from one preset, the plant built from another.

An internal harness for the physical servo's robustness (docs/controller.md, "The servo under
model error"): :func:`plant_preset` scales named parameters of the designer's preset,
:func:`run_model_error` runs a scenario with the controller built from the designer's preset
(a :class:`~hdfrms_mj.runs.closed_loop.RunConfig` of its own) on a plant built from the
scaled one, and :func:`summary` reduces the log to the bounds the study checks (RMS and peak
from 3 s, pressure-limited and clipped fractions). Errors are named by TOML path
(``cylinder2.discharge_coefficient``), ``*`` for the field of every actuator
(``*.discharge_coefficient``: the motor and both cylinders), or by a group of
:data:`GROUPS` (``friction``: every viscous, Coulomb and Stribeck coefficient).

    python -m hdfrms_mj.tools.model_error            # the single-error table (CPU: minutes)
    python -m hdfrms_mj.tools.model_error --random 50
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from hdfrms_mj.errors import HdfrmsError
from hdfrms_mj.params import Preset
from hdfrms_mj.plant_errors import apply_errors
from hdfrms_mj.runs import spec
from hdfrms_mj.runs.closed_loop import ClosedLoop, make_controller
from hdfrms_mj.runs.execute import run_config
from hdfrms_mj.runs.metrics import STEADY_FROM_S
from hdfrms_mj.runs.scenarios import load_scenario

ACTUATORS = ("motor", "cylinder2", "cylinder3")
GROUPS = {
    "friction": ("motor.viscous_friction_nms", "motor.coulomb_friction_nm",
                 "*.viscous_friction_ns_m", "*.coulomb_friction_n", "*.stribeck_friction_n"),
    "leakage": ("*.leakage_coeff_m3_pa_s",),
    "flow_gain": ("*.discharge_coefficient",),
    "spool": ("*.spool_bandwidth_hz",),
    "bulk": ("fluid.bulk_modulus_pa",),
    "supply": ("fluid.supply_pa",),
}
# the ranges (the designer keeps the preset's values); spool: 25-100 Hz around 50
RANGES = {"flow_gain": (0.8, 1.2), "bulk": (0.5, 1.5), "friction": (0.5, 2.0),
          "leakage": (0.0, 10.0), "spool": (0.5, 2.0), "supply": (0.9, 1.1)}
BOUNDS = {"rms": 2e-3, "peak": 5e-3, "pressure_limited": 0.0, "clipped": 0.01}


def _paths(errors: dict) -> dict:
    """The plant errors of the run specification (``table.key`` or ``*.key`` to factor) of
    ``errors``, whose names may also be groups of :data:`GROUPS`."""
    out = {}
    for name, factor in errors.items():
        for path in GROUPS.get(name, (name,)):
            if "." not in path:
                raise HdfrmsError(f"model error '{name}': name a TOML path table.field or a "
                                  f"group ({', '.join(GROUPS)})")
            out[path] = factor
    return out


def plant_preset(design: Preset, errors: dict) -> Preset:
    """The designer's preset with each named parameter multiplied by its factor (the run
    specification's plant errors, :func:`hdfrms_mj.plant_errors.apply_errors`)."""
    return apply_errors(design, tuple(_paths(errors).items()))


def run_model_error(scenario: str, errors: dict, preset: str = "feasible",
                    duration_s: float | None = None, designer_payload_kg=None,
                    servo: dict | None = None, **options):
    """(log, controller) of ``scenario`` in physical fidelity: the controller designed from
    ``preset`` (and ``designer_payload_kg``, default the scenario's), the plant with the plant
    errors ``errors``; ``options`` are the run specification's (e.g. ``xi``); ``servo``
    overrides the servo's design constants (a study of its own design)."""
    s = load_scenario(scenario).with_overrides(
        fidelity="physical", preset=preset, duration_s=duration_s,
        plant_errors=_paths(errors), designer_payload_kg=designer_payload_kg, **options)
    cfg = run_config(s)
    ctl = make_controller(s.controller, cfg, spec.composite_config(s, "adp"))
    if servo:
        ctl.servo = ctl.servo._replace(**servo)
    return ClosedLoop(cfg, ctl).run(), ctl


def summary(log) -> dict:
    """RMS and peak from 3 s (rad, per joint), the pressure-limited and clipped fractions and
    whether the bounds (:data:`BOUNDS`) hold."""
    t = np.asarray(log["t"])
    e = (np.asarray(log["theta"]) - np.asarray(log["theta_ref"]))[t >= STEADY_FROM_S - 1e-9]
    out = {"rms": np.sqrt(np.mean(e**2, axis=0)).tolist(),
           "peak": np.max(np.abs(e), axis=0).tolist(),
           "pressure_limited": float(np.mean(log["pressure_limited"])),
           "clipped": float(np.max(np.mean(np.asarray(log["valve_clipped"])[1:], axis=0))),
           "estimate": np.asarray(log["servo_flow_gain"])[-1].tolist()
           if "servo_flow_gain" in log else None}
    out["ok"] = bool(max(out["rms"]) <= BOUNDS["rms"] and max(out["peak"]) <= BOUNDS["peak"]
                     and out["pressure_limited"] <= BOUNDS["pressure_limited"]
                     and out["clipped"] <= BOUNDS["clipped"])
    return out


def single_errors() -> list[tuple[str, dict]]:
    """(label, errors): the exact model, then each error group at each end of its range."""
    cases = [("exact", {})]
    for group, ends in RANGES.items():
        cases += [(f"{group} x{f:g}", {group: f}) for f in ends]
    return cases


def random_errors(count: int, seed: int = 0) -> list[tuple[str, dict]]:
    """(label, errors) of ``count`` plants with every error drawn at once: each actuator's
    flow gain on its own, the others per group, uniform in :data:`RANGES` (log-uniform for
    the bulk modulus, friction and spool bandwidth; leakage uniform in x0-x10)."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(count):
        errors = {f"{a}.discharge_coefficient": float(rng.uniform(*RANGES["flow_gain"]))
                  for a in ACTUATORS}
        for group in ("bulk", "friction", "spool"):
            lo, hi = RANGES[group]
            errors[group] = float(math.exp(rng.uniform(math.log(lo), math.log(hi))))
        errors["leakage"] = float(rng.uniform(*RANGES["leakage"]))
        errors["supply"] = float(rng.uniform(*RANGES["supply"]))
        label = ", ".join(f"{name.replace('.discharge_coefficient', ' Cd')} x{f:.2f}"
                          for name, f in errors.items())
        out.append((f"random {k}: {label}", errors))
    return out


def _row(scenario, label, errors, duration_s, options):
    try:
        log, _ = run_model_error(scenario, errors, duration_s=duration_s, **options)
    except HdfrmsError as exc:  # a divergence: reported, not raised
        return f"| {scenario} | {label} | diverged: {exc} | | | | | no |", False
    m = summary(log)
    rms = " / ".join(f"{v:.1e}" for v in m["rms"])
    peak = " / ".join(f"{v:.1e}" for v in m["peak"])
    est = " / ".join(f"{v:.2f}" for v in m["estimate"]) if m["estimate"] else "-"
    return (f"| {scenario} | {label} | {rms} | {peak} | {m['pressure_limited']:.3f} | "
            f"{m['clipped']:.3f} | {est} | {'yes' if m['ok'] else 'NO'} |"), m["ok"]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hdfrms_mj.tools.model_error")
    parser.add_argument("--scenarios", default="nominal-0kg,nominal-300kg,nominal-600kg")
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--random", type=int, default=0, help="plants with every error drawn")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--only", default="", help="labels to run (comma-separated)")
    parser.add_argument("--servo", default="", help="servo design overrides, k=v,k=v")
    parser.add_argument("--xi", default="", help="the servo's xi, a/b/c")
    args = parser.parse_args(argv)
    cases = random_errors(args.random, args.seed) if args.random else single_errors()
    if args.only:
        cases = [c for c in cases if c[0].split(":")[0] in args.only.split(",")]
    scenarios = args.scenarios.split(",")
    options = {"servo": None}
    overrides = {k: np.array([float(x) for x in v.split("/")]) if "/" in v else float(v)
                 for k, v in (kv.split("=") for kv in args.servo.split(",") if kv)}
    options["servo"] = overrides
    if args.xi:
        options["xi"] = tuple(float(x) for x in args.xi.split("/"))
    print("| scenario | plant error | RMS from 3 s (rad), joints 1 / 2 / 3 | peak from 3 s | "
          "pressure-limited | clipped | flow-gain estimates at the end | within bounds |")
    print("|---|---|---|---|---|---|---|---|")
    passed = total = 0
    for k, (label, errors) in enumerate(cases):
        scenario = scenarios[k % len(scenarios)] if args.random else None
        for s in ([scenario] if scenario else scenarios):
            line, ok = _row(s, label, errors, args.duration, options)
            print(line, flush=True)
            passed, total = passed + ok, total + 1
    print(f"\n{passed} / {total} within the bounds")
    return 0


if __name__ == "__main__":
    sys.exit(main())
