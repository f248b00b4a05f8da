"""One run of a sweep as data: the scenario with the run's axis values applied.

:class:`RunSpec` carries everything a worker needs, resolved on the driver (the scenario: the
run specification with the run's options applied, and the preset's text when it is not a
shipped preset used as is), so that a worker on another machine needs only the installed
package, not the user's files.
"""

from __future__ import annotations

import dataclasses
import tomllib
from dataclasses import dataclass
from functools import lru_cache

from hdfrms_mj.params import load_preset, preset_from_dict, shipped_presets
from hdfrms_mj.plant_errors import apply_errors
from hdfrms_mj.runs.scenarios import Scenario, load_scenario
from hdfrms_mj.sweep import presets
from hdfrms_mj.sweep.axes import is_preset_path


@dataclass(frozen=True)
class RunSpec:
    """A run of a sweep: its id, axis values, repeat index, and the resolved scenario."""

    run_id: int
    values: dict  # axis name -> value, as in the sweep file
    repeat: int
    scenario: Scenario  # every option applied; preset: a shipped name or a label
    preset_label: str  # the preset and its swept parameters, for the tables
    preset_toml: str  # the preset as TOML text when it must travel ("" for a shipped one)

    @property
    def controller(self) -> str:
        return self.scenario.controller

    @property
    def seed(self) -> int:
        return self.scenario.seed

    def to_json(self) -> dict:
        """The whole definition as JSON-able data (what a sweep's fingerprint hashes)."""
        return {"run_id": self.run_id, "values": self.values, "repeat": self.repeat,
                "scenario": dataclasses.asdict(self.scenario),
                "preset_label": self.preset_label, "preset_toml": self.preset_toml}


@lru_cache(maxsize=64)
def _base(name: str) -> Scenario:
    return load_scenario(name)


def _preset(values: dict, base: str) -> tuple[str, str]:
    """(label, TOML text or "") of the run's preset with its swept parameters."""
    name = values.get("preset", base)
    paths = {k: v for k, v in values.items() if is_preset_path(k)}
    label = name + "".join(f" {k}={v!r}" for k, v in sorted(paths.items()))
    if not paths and name in shipped_presets():
        return label, ""
    return label, presets.variant_toml(name, paths)


def build_run(run_id: int, base: str, values: dict, repeat: int, seed: int | None,
              duration_s: float | None) -> RunSpec:
    """The run with ``values`` applied to scenario ``base`` (or the value of a scenario
    axis); ``seed`` None keeps the scenario's (or the seed axis's) seed."""
    s = _base(values.get("scenario", base))
    over = {key: v for key, v in values.items() if key not in ("scenario", "preset",
            "uncertainty_scale", "seed") and not is_preset_path(key)}
    if "payload_kg" in values:
        over["payload_kg"] = values["payload_kg"]  # a constant payload
    if duration_s is not None:
        over["duration_s"] = duration_s
    if "uncertainty_scale" in values:
        k = values["uncertainty_scale"]  # psi and F of section 5.2 times k; 0: off
        over["uncertainty"] = k > 0
        over["uncertainty_scale"] = k
    over["seed"] = values.get("seed", seed)
    label, toml = _preset(values, s.preset)
    over["preset"] = values.get("preset", s.preset)
    scenario = s.with_overrides(**over)
    if scenario.plant_errors:  # each error's path and effect, checked before anything runs
        preset = preset_from_dict(tomllib.loads(toml), label) if toml \
            else load_preset(over["preset"])
        apply_errors(preset, scenario.plant_errors)
    return RunSpec(run_id=run_id, values=dict(values), repeat=repeat, scenario=scenario,
                   preset_label=label, preset_toml=toml)
