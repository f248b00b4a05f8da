"""Scenarios as data: shipped TOML files (``hdfrms_mj/scenarios``) or a user's file.

A scenario fixes the controller (and an optional comparator), preset, fidelity, duration,
time step, seed, segments, initial state, reference, payload schedule and uncertainty.
Unknown or missing keys, bad values and a schedule outside the run end with one line.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path

from hdfrms_mj import inputs
from hdfrms_mj.errors import HdfrmsError
from hdfrms_mj.params import check_payload, check_segments
from hdfrms_mj.plant.payload import KINDS, PayloadSchedule
from hdfrms_mj.references.table import ReferenceSpec, parse_reference

_KEYS = {"name", "description", "controller", "comparator", "preset", "fidelity", "duration_s",
         "dt_s", "seed", "segments", "theta0_rad", "reference", "payload", "uncertainty",
         "critic"}
# [critic]: the critic's learning options (controllers/critic_learning.py), optional
_CRITIC_KEYS = {"critic_init", "critic_law", "learning_rate", "probe_amplitude", "probe_end_s",
                "probe_seed"}
_PAYLOAD_KEYS = {"kind", "initial_kg", "final_kg", "start_s", "end_s"}
_UNC_KEYS = {"enabled", "scale"}
CONTROLLERS = ("composite", "asmc", "pid")


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    controller: str
    comparator: str
    preset: str
    fidelity: str
    duration_s: float
    dt_s: float
    seed: int
    segments: int
    theta0_rad: tuple
    reference: ReferenceSpec  # the checked [reference] table (docs/scenarios.md)
    payload: PayloadSchedule
    uncertainty: bool
    uncertainty_scale: float
    critic: tuple = ()  # (key, value) pairs of the optional [critic] table

    def with_overrides(self, **kw) -> Scenario:
        """A copy with overrides (None values are ignored), re-validated; ``payload_kg`` is a
        constant payload (kg) in place of the schedule."""
        kw = {k: v for k, v in kw.items() if v is not None}
        where = f"scenario {self.name} with overrides"
        if "payload_kg" in kw:
            mass = check_payload(kw.pop("payload_kg"), "payload_kg")
            kw["payload"] = PayloadSchedule.constant(mass)
        if "duration_s" in kw:
            kw["duration_s"] = inputs.duration_s(kw["duration_s"], f"{where}: duration_s")
        if "seed" in kw:
            kw["seed"] = inputs.seed(kw["seed"], f"{where}: seed")
        if "segments" in kw:
            kw["segments"] = inputs.segments(kw["segments"], f"{where}: segments")
        for key in ("controller", "fidelity", "preset"):
            if key in kw:
                kw[key] = inputs.name(kw[key], f"{where}: {key}")
        out = replace(self, **kw)
        _validate(out, where)
        return out


def shipped_scenarios() -> list[str]:
    folder = resources.files("hdfrms_mj.scenarios")
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def scenario_text(name: str) -> str:
    """The TOML text of the shipped scenario ``name`` (``hdfrms scenarios --show``)."""
    if name not in shipped_scenarios():
        raise HdfrmsError(f"unknown scenario '{inputs.printable(name)}' (shipped: "
                          f"{', '.join(shipped_scenarios())})")
    return (resources.files("hdfrms_mj.scenarios") / f"{name}.toml").read_text()


def _number(where, key, value, positive=False, integer=False):
    return inputs.number(value, f"{where} {key}", lo=0 if positive else None,
                         lo_open=positive, integer=integer)


def _validate(s: Scenario, where: str) -> None:
    if s.controller not in CONTROLLERS:
        raise HdfrmsError(f"{where}: unknown controller '{inputs.printable(s.controller)}'"
                          f"{inputs.did_you_mean(s.controller, CONTROLLERS)} "
                          f"(known: {', '.join(CONTROLLERS)})")
    if s.comparator and s.comparator not in CONTROLLERS:
        raise HdfrmsError(f"{where}: unknown comparator '{inputs.printable(s.comparator)}'")
    if s.fidelity not in ("paper", "physical"):
        raise HdfrmsError(f"{where}: fidelity '{inputs.printable(s.fidelity)}' must be paper "
                          "or physical")
    check_segments(s.segments, f"{where}: segments")
    inputs.duration_s(s.duration_s, f"{where}: duration_s")
    inputs.seed(s.seed, f"{where}: seed")
    inputs.name(s.name, f"{where}: name")
    if s.dt_s != 1e-4:
        raise HdfrmsError(f"{where}: dt_s must be 1e-4 (the model's timestep)")
    if not isinstance(s.reference, ReferenceSpec):
        raise HdfrmsError(f"{where}: reference must be a checked [reference] table")
    s.payload.check_within(s.duration_s)


def load_scenario(name_or_path: str) -> Scenario:
    if name_or_path in shipped_scenarios():
        text = (resources.files("hdfrms_mj.scenarios") / f"{name_or_path}.toml").read_text()
        source, folder = f"scenario {name_or_path}", None
    else:
        path = Path(name_or_path)
        if not name_or_path or len(name_or_path) > 4096 or not os.path.lexists(path):
            raise HdfrmsError(f"unknown scenario '{inputs.printable(name_or_path)}'"
                              f"{inputs.did_you_mean(name_or_path, shipped_scenarios())} (shipped: "
                              f"{', '.join(shipped_scenarios())}; or a path to a TOML file)")
        text = inputs.read_text(path, "scenario")
        source, folder = f"scenario {inputs.printable(str(path))}", path.parent
    raw = inputs.parse_toml(text, source)
    for key in raw:
        if key not in _KEYS:
            raise HdfrmsError(f"{source}: unknown key '{inputs.printable(key)}'")
    critic = raw.get("critic", {})
    if not isinstance(critic, dict) or not set(critic) <= _CRITIC_KEYS:
        raise HdfrmsError(f"{source}: [critic] takes only the keys {sorted(_CRITIC_KEYS)}")
    for key in _KEYS - {"comparator", "description", "critic"}:
        if key not in raw:
            raise HdfrmsError(f"{source}: missing key '{key}'")
    pay = raw["payload"]
    if not isinstance(pay, dict):
        raise HdfrmsError(f"{source}: [payload] must be a table")
    for key in pay:
        if key not in _PAYLOAD_KEYS:
            raise HdfrmsError(f"{source}: [payload] unknown key '{inputs.printable(key)}'")
    for key in _PAYLOAD_KEYS:
        if key not in pay:
            raise HdfrmsError(f"{source}: [payload] missing key '{key}'")
    if pay["kind"] not in KINDS:
        raise HdfrmsError(f"{source}: [payload] kind {inputs.safe_repr(pay['kind'])} must be "
                          f"one of {KINDS}")
    schedule = PayloadSchedule(pay["kind"], *(_number(f"{source}: [payload]", k, pay[k])
                                              for k in ("initial_kg", "final_kg", "start_s",
                                                        "end_s")))
    unc = raw["uncertainty"]
    if not isinstance(unc, dict) or set(unc) != _UNC_KEYS:
        raise HdfrmsError(f"{source}: [uncertainty] needs exactly the keys enabled, scale")
    if not isinstance(unc["enabled"], bool):
        raise HdfrmsError(f"{source}: [uncertainty] enabled must be true or false")
    theta0 = raw["theta0_rad"]
    if not isinstance(theta0, list) or len(theta0) != 3:
        raise HdfrmsError(f"{source}: theta0_rad must be a list of 3 angles")
    scenario = Scenario(
        name=str(raw["name"]), description=str(raw.get("description", "")),
        controller=str(raw["controller"]), comparator=str(raw.get("comparator", "")),
        preset=str(raw["preset"]), fidelity=str(raw["fidelity"]),
        duration_s=_number(source, "duration_s", raw["duration_s"], positive=True),
        dt_s=_number(source, "dt_s", raw["dt_s"], positive=True),
        seed=_number(source, "seed", raw["seed"], integer=True),
        segments=_number(source, "segments", raw["segments"], integer=True),
        theta0_rad=tuple(_number(source, "theta0_rad", v) for v in theta0),
        reference=parse_reference(raw["reference"], source, folder), payload=schedule,
        uncertainty=unc["enabled"],
        uncertainty_scale=_number(source, "[uncertainty] scale", unc["scale"]),
        critic=tuple(sorted(critic.items())))
    _validate(scenario, source)
    return scenario
