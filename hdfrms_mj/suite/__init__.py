"""A dm_control task suite for the hydraulic flexible arm.

>>> from hdfrms_mj import suite
>>> env = suite.load("track", task_kwargs={"random": 0})
>>> time_step = env.reset()

``ALL_TASKS`` and ``BENCHMARKING`` list (domain, task) pairs as dm_control's suite does.
With Gymnasium installed (``pip install -e ".[gym]"``), importing this package registers one
id per task (``ENV_IDS``: ``hdfrms/Track-v0`` ...; :mod:`hdfrms_mj.suite.gym`), each with the
project's vector environment (:mod:`hdfrms_mj.suite.vector`) for ``gymnasium.make_vec``::

    import gymnasium, hdfrms_mj.suite
    env = gymnasium.make("hdfrms/Track-v0", render_mode="rgb_array")
    envs = gymnasium.make_vec("hdfrms/Track-v0", num_envs=16)

shimmy's ``DmControlCompatibilityV0(suite.load("track"))`` keeps working.
"""

from __future__ import annotations

import inspect

from hdfrms_mj import inputs
from hdfrms_mj.errors import DivergenceError, HdfrmsError
from hdfrms_mj.suite import checks, hydraulic_arm, tasks_v1  # tasks_v1 adds the v1 tasks

SuiteInputError = checks.SuiteInputError  # a bad seed, task argument or action
DOMAIN = "hydraulic_arm"
_DOMAINS = {DOMAIN: hydraulic_arm}
ALL_TASKS = tuple((DOMAIN, name) for name in hydraulic_arm.SUITE)
BENCHMARKING = tuple((DOMAIN, name) for name in hydraulic_arm.SUITE.tagged("benchmarking"))
TASKS = tuple(name for _, name in ALL_TASKS)
ENV_IDS = {"track": "hdfrms/Track-v0",
           "track_payload_change": "hdfrms/TrackPayloadChange-v0",
           "suppress_vibration": "hdfrms/SuppressVibration-v0",
           "reach": "hdfrms/Reach-v0",
           # version 1 (hdfrms_mj.suite.tasks_v1): kernel rewards, targets observed, phases
           "track_v1": "hdfrms/Track-v1",
           "track_payload_change_v1": "hdfrms/TrackPayloadChange-v1",
           "suppress_vibration_v1": "hdfrms/SuppressVibration-v1",
           "reach_v1": "hdfrms/Reach-v1"}
V1_TASKS = tasks_v1.V1_TASKS


def load(task_name: str, task_kwargs=None, environment_kwargs=None):
    """A task of the hydraulic_arm domain as a dm_control ``Environment``.

    ``task_kwargs`` may hold ``random`` (seed or RandomState), ``time_limit``, ``fidelity``
    ("physical" or "paper") and ``preset``; a bad one (or a bad preset) raises
    :class:`~hdfrms_mj.suite.checks.SuiteInputError`, a ValueError.
    """
    if not isinstance(task_name, str) or task_name not in hydraulic_arm.SUITE:
        raise checks.SuiteInputError(
            f"unknown task {inputs.safe_repr(task_name)}{inputs.did_you_mean(task_name, TASKS)}"
            f" (known: {', '.join(TASKS)})")
    known = tuple(inspect.signature(hydraulic_arm.SUITE[task_name]).parameters)
    task_kwargs = checks.task_kwargs(task_name, task_kwargs, known)
    if environment_kwargs is not None:
        task_kwargs["environment_kwargs"] = environment_kwargs
    try:
        return hydraulic_arm.SUITE[task_name](**task_kwargs)
    except HdfrmsError as exc:  # a preset's file or values: the caller's argument
        if isinstance(exc, ValueError | DivergenceError):
            raise
        raise checks.SuiteInputError(str(exc)) from None


def register_envs() -> bool:
    """Register the Gymnasium ids of ``ENV_IDS`` (once); False when Gymnasium is absent."""
    try:
        import gymnasium
    except ImportError:
        return False
    for task, env_id in ENV_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point="hdfrms_mj.suite.gym:HdfrmsEnv",
                               vector_entry_point="hdfrms_mj.suite.vector:HdfrmsVectorEnv",
                               kwargs={"task": task})
    return True


register_envs()
