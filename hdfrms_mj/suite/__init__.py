"""A dm_control task suite for the hydraulic flexible arm.

>>> from hdfrms_mj import suite
>>> env = suite.load("track", task_kwargs={"random": 0})
>>> time_step = env.reset()

``ALL_TASKS`` and ``BENCHMARKING`` list (domain, task) pairs as dm_control's suite does.
Gymnasium, through shimmy's dm_control compatibility (``pip install -e ".[gym]"``)::

    from shimmy import DmControlCompatibilityV0
    env = DmControlCompatibilityV0(suite.load("track"), render_mode="rgb_array")
"""

from __future__ import annotations

from hdfrms_mj.errors import HdfrmsError
from hdfrms_mj.suite import hydraulic_arm

DOMAIN = "hydraulic_arm"
_DOMAINS = {DOMAIN: hydraulic_arm}
ALL_TASKS = tuple((DOMAIN, name) for name in hydraulic_arm.SUITE)
BENCHMARKING = tuple((DOMAIN, name) for name in hydraulic_arm.SUITE.tagged("benchmarking"))
TASKS = tuple(name for _, name in ALL_TASKS)


def load(task_name: str, task_kwargs=None, environment_kwargs=None):
    """A task of the hydraulic_arm domain as a dm_control ``Environment``.

    ``task_kwargs`` may hold ``random`` (seed or RandomState), ``time_limit``, ``fidelity``
    ("physical" or "paper") and ``preset``.
    """
    if task_name not in hydraulic_arm.SUITE:
        raise HdfrmsError(f"unknown task '{task_name}' (known: {', '.join(TASKS)})")
    task_kwargs = dict(task_kwargs or {})
    if environment_kwargs is not None:
        task_kwargs["environment_kwargs"] = environment_kwargs
    return hydraulic_arm.SUITE[task_name](**task_kwargs)
