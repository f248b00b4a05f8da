"""Payload schedules: the tip mass as a function of time, applied without recompiling.

A schedule is constant, a linear ramp between two times, or a step at a time (paper
section 5.3: 600 -> 0 kg over 0-6 s; 600 -> 200 kg at 2 s or 6 s). Applying it writes
``body_mass`` and ``body_inertia`` of the body ``payload`` (a point mass: zero rotary
inertia) and calls ``mj_setConst`` on a scratch MjData (it uses its data argument as
workspace, so the running simulation's data is left alone). A ramp is applied every
``ramp_update_s`` (1 ms by default: 0.1 kg per update for the paper's ramp), not every
0.1 ms step, which keeps mj_setConst off the hot path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco

from hdfrms_mj.errors import HdfrmsError
from hdfrms_mj.params import check_payload

CONSTANT = "constant"
RAMP = "ramp"
STEP = "step"
KINDS = (CONSTANT, RAMP, STEP)


@dataclass(frozen=True)
class PayloadSchedule:
    """Payload mass M(t) in kg.

    ``constant``: M = initial_kg. ``ramp``: initial_kg until start_s, linear to final_kg at
    end_s, then final_kg. ``step``: initial_kg before start_s, final_kg from start_s on.
    """

    kind: str = CONSTANT
    initial_kg: float = 0.0
    final_kg: float = 0.0
    start_s: float = 0.0
    end_s: float = 0.0

    def __post_init__(self):
        if self.kind not in KINDS:
            raise HdfrmsError(f"payload schedule kind '{self.kind}' must be one of {KINDS}")
        check_payload(self.initial_kg, "payload initial_kg")
        check_payload(self.final_kg, "payload final_kg")
        for name in ("start_s", "end_s"):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0:
                raise HdfrmsError(f"payload {name} = {value!r} must be finite and >= 0")
        if self.kind == RAMP and not self.end_s > self.start_s:
            raise HdfrmsError("payload ramp needs end_s > start_s")

    @classmethod
    def constant(cls, mass_kg: float) -> PayloadSchedule:
        return cls(CONSTANT, mass_kg, mass_kg)

    @classmethod
    def ramp(cls, initial_kg: float, final_kg: float, start_s: float, end_s: float):
        return cls(RAMP, initial_kg, final_kg, start_s, end_s)

    @classmethod
    def step(cls, initial_kg: float, final_kg: float, at_s: float) -> PayloadSchedule:
        return cls(STEP, initial_kg, final_kg, at_s, at_s)

    def mass_at(self, t: float) -> float:
        if self.kind == CONSTANT:
            return self.initial_kg
        if self.kind == STEP:
            return self.final_kg if t >= self.start_s else self.initial_kg
        if t <= self.start_s:
            return self.initial_kg
        if t >= self.end_s:
            return self.final_kg
        w = (t - self.start_s) / (self.end_s - self.start_s)
        return self.initial_kg + w * (self.final_kg - self.initial_kg)

    def check_within(self, duration_s: float) -> None:
        """A change scheduled after the end of the run is a user error."""
        if self.kind != CONSTANT and self.start_s > duration_s:
            raise HdfrmsError(
                f"payload change at {self.start_s:g} s lies outside the run (0-{duration_s:g} s)"
            )
        if self.kind == RAMP and self.end_s > duration_s:
            raise HdfrmsError(
                f"payload ramp ends at {self.end_s:g} s, after the run (0-{duration_s:g} s)"
            )

    @property
    def max_kg(self) -> float:
        return max(self.initial_kg, self.final_kg)


class PayloadDriver:
    """Applies a schedule to one MjModel as time goes on."""

    def __init__(self, model: mujoco.MjModel, schedule: PayloadSchedule,
                 ramp_update_s: float = 1e-3):
        self.model = model
        self.schedule = schedule
        self.body = model.body("payload").id
        self.ramp_update_s = ramp_update_s
        self._scratch = mujoco.MjData(model)
        self._applied = None
        self._next_update = -math.inf

    def set_mass(self, mass_kg: float) -> None:
        """Write the payload's mass (point mass) and refresh the model's constants."""
        if self._applied is not None and mass_kg == self._applied:
            return
        self.model.body_mass[self.body] = mass_kg
        self.model.body_inertia[self.body] = 0.0
        mujoco.mj_setConst(self.model, self._scratch)
        self._applied = mass_kg

    def update(self, t: float) -> float:
        """Apply the schedule at time t (seconds); return the mass in force."""
        s = self.schedule
        if s.kind == CONSTANT and self._applied is not None:
            return self._applied
        if s.kind == RAMP and s.start_s < t < s.end_s:
            if t + 1e-12 >= self._next_update:
                self.set_mass(s.mass_at(t))
                self._next_update = t + self.ramp_update_s
        else:
            self.set_mass(s.mass_at(t))
        return self._applied

    def changes_at(self, t: float) -> bool:
        """Whether ``update(t)`` would change anything (the mass or, during a ramp, the time
        of the next update): a compiled loop runs up to such an instant and hands back."""
        s = self.schedule
        if self._applied is None:
            return True
        if s.kind == CONSTANT:
            return False
        if s.kind == RAMP and s.start_s < t < s.end_s:
            return t + 1e-12 >= self._next_update
        return s.mass_at(t) != self._applied

    @property
    def mass_kg(self) -> float:
        return self.model.body_mass[self.body]
