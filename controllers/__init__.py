"""Control laws of the composite controller (Wei et al. 2023) and comparators.

A controller sees measurements (:class:`controllers.measurement.Measurement`, what sensors
give) and a designer's model (:mod:`hdfrms_mj.design`); it never imports MuJoCo or the runner.
Each law has a pure design step (matrices in, gains out) and a small stateful run step with
``reset()`` and ``__call__(t, measurement, reference) -> currents``.
"""

CONTROLLERS = ("composite", "asmc", "pid")
