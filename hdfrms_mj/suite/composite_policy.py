"""The composite controller (ADP + LQR + load-pressure-compensated servo) as a suite policy.

:class:`CompositePolicy` acts through the suite's action interface: every agent step (1 ms)
it reads the observation of a track task built with ``measurements=True`` (joint angles and
rates, the chamber pressures, the link-3 hinge angles and rates), runs one step of
:class:`controllers.composite.CompositeController` at dt = 1 ms on the measurement it makes
of them, and returns its valve currents normalised by the action's scale (I = a I_max,
:mod:`hdfrms_mj.suite.hydraulic_arm`), clipped to [-1, 1]. The controller sees a designer's
model (the preset, a design payload) and these readings, never the simulation.

What differs from the closed loop of ``hdfrms run`` (which steps the controller every 0.1 ms
substep with a known payload), and why:

- the payload is drawn per episode (0-600 kg) and not observed: the policy estimates it once,
  at the episode's start, from the pressures that hold the arm at rest (the load pressure
  of cylinder 2 against the designer's rigid model at 0 and 600 kg), and designs for it;
- the controller runs at the agent's 1 ms step, so the force servo's boundary layer is
  slower (``xi`` of :data:`SUITE_XI`) and the reference blend shorter than in the closed
  loop's defaults (:data:`SUITE_OPTIONS`);
- on the v1 track tasks (:mod:`hdfrms_mj.suite.tasks_v1`) the episode starts ``phase_s``
  into the reference (the task draws it; the observed reference follows from it), which the
  policy is given at construction;
- the critic's online learning is off (frozen at the paper's start weights): an episode is
  10 s, and a learning controller would make the table depend on the episode length.
"""

from __future__ import annotations

import numpy as np

from controllers.composite import FIDELITY_DEFAULTS, CompositeConfig, CompositeController
from controllers.measurement import Measurement, SinusoidReference
from hdfrms_mj.design.actuator_model import actuator_model
from hdfrms_mj.design.decomposition import peak_flow_currents
from hdfrms_mj.design.payload_estimate import PAYLOAD_RANGE_KG, estimate_payload

SUITE_XI = (2.7, 1.8, 0.7)
SUITE_OPTIONS = {"xi": SUITE_XI, "start_blend_s": 0.05, "schedule_every": 50, "learn": False}


def shifted_reference(phase_s: float) -> SinusoidReference:
    """The paper's sinusoid started ``phase_s`` seconds in (the v1 tasks' episode phase,
    ``task.phase_s``): theta_d(t + phase_s)."""
    ref = SinusoidReference.paper()
    return SinusoidReference(ref.offset, ref.amplitude, ref.omega,
                             tuple(p + w * phase_s for p, w in zip(ref.phase, ref.omega,
                                                                   strict=True)))


class CompositePolicy:
    """The composite controller on observations of a track task with ``measurements``."""

    def __init__(self, preset, segments: int = 8, dt: float = 1e-3, phase_s: float = 0.0,
                 **options):
        self.preset, self.segments, self.dt = preset, segments, dt
        self.reference = shifted_reference(phase_s)
        self.options = dict(FIDELITY_DEFAULTS["physical"], **SUITE_OPTIONS)
        self.options.update(options)
        self.actuators = actuator_model(preset)
        self.i_max = 2.0 * peak_flow_currents(preset)
        self.supply = preset.fluid.supply_pa
        self.controller = None
        self.payload_kg = None
        self.steps = 0

    def estimate_payload(self, theta, chamber) -> float:
        """The payload (kg) whose holding force at theta matches cylinder 2's measured force,
        interpolated between the designer's rigid models at the ends of the range (the run
        specification's designer payload ``estimate``, hdfrms_mj.design.payload_estimate)."""
        act = self.actuators
        force = act.area1[1] * chamber[1, 0] - act.area2[1] * chamber[1, 1]
        return estimate_payload(self.preset, theta, force, PAYLOAD_RANGE_KG)

    def reset(self) -> None:
        """A new episode: the controller is designed at its first observation."""
        self.controller = None
        self.steps = 0

    def _measure(self, obs) -> Measurement:
        chamber = np.asarray(obs["chamber_pressures"], float).reshape(3, 2) * self.supply
        act = self.actuators
        force = act.area1 * chamber[:, 0] - act.area2 * chamber[:, 1]
        return Measurement(np.asarray(obs["joint_angles"], float),
                           np.asarray(obs["joint_rates"], float), force,
                           np.asarray(obs["hinge_angles"], float),
                           np.asarray(obs["hinge_rates"], float), chamber)

    def __call__(self, obs) -> np.ndarray:
        """The action (3,) in [-1, 1] for the observation Dict ``obs``."""
        m = self._measure(obs)
        if self.controller is None:
            self.payload_kg = self.estimate_payload(m.theta, m.chamber_pressures)
            self.controller = CompositeController(
                self.preset, self.payload_kg, self.segments,
                CompositeConfig(**self.options), reference=self.reference, dt=self.dt)
            self.controller.reset(m.theta)
        current = self.controller(self.steps * self.dt, m)
        self.steps += 1
        return np.clip(current / self.i_max, -1.0, 1.0)
