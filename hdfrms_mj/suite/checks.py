"""What the suite refuses: bad task arguments, seeds and actions, before they reach MuJoCo.

Each refusal is a :class:`SuiteInputError`, the project's error (:class:`HdfrmsError`: one
line that names the problem) and a :class:`ValueError`, which Gymnasium and dm_control users
catch for a bad argument. An action must hold finite numbers in the action space's shape
(values beyond [-1, 1] are clipped, as before); a seed is an integer in [0, 2**32 - 1] (what
NumPy's ``RandomState`` takes) or a ``RandomState``.
"""

from __future__ import annotations

import math

import numpy as np

from hdfrms_mj import inputs
from hdfrms_mj.errors import HdfrmsError

MAX_SEED = 2**32 - 1  # numpy.random.RandomState
FIDELITIES = ("physical", "paper")


class SuiteInputError(HdfrmsError, ValueError):
    """A bad argument to the suite: one line, and a ValueError for Gymnasium's users."""


def seed(value, what: str = "seed"):
    """``value`` as dm_control's ``random``: None, a RandomState, or an integer seed in
    [0, :data:`MAX_SEED`]."""
    if value is None or isinstance(value, np.random.RandomState):
        return value
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise SuiteInputError(f"{what} = {inputs.safe_repr(value)} must be an integer seed "
                              f"(0 to {MAX_SEED}), a numpy RandomState or None")
    if not 0 <= int(value) <= MAX_SEED:
        raise SuiteInputError(f"{what} = {inputs.safe_repr(int(value))} is out of range: a "
                              f"seed is an integer from 0 to 2**32 - 1 = {MAX_SEED}")
    return int(value)


def action(value, shape: tuple[int, ...] = (3,), what: str = "action") -> np.ndarray:
    """``value`` as a float64 array of ``shape`` holding finite numbers (three normalised
    valve currents per environment)."""
    try:
        out = np.asarray(value, np.float64)
    except (TypeError, ValueError):
        raise SuiteInputError(f"{what} {inputs.safe_repr(value)} must be numbers of shape "
                              f"{shape} (normalised valve currents)") from None
    if out.shape != tuple(shape):
        raise SuiteInputError(f"{what} of shape {out.shape} must have shape {tuple(shape)} "
                              "(three normalised valve currents in [-1, 1] per environment)")
    if not np.all(np.isfinite(out)):
        bad = np.argwhere(~np.isfinite(out))[0]
        raise SuiteInputError(f"{what} holds {float(out[tuple(bad)])!r} at index "
                              f"{tuple(int(i) for i in bad) if out.ndim > 1 else int(bad[0])}"
                              ": a valve current must be a finite number in [-1, 1]")
    return out


def task_kwargs(task: str, kwargs, known) -> dict:
    """``kwargs`` of ``suite.load(task, task_kwargs=...)`` checked: known names only
    (``known``), ``random`` a seed (:func:`seed`), ``time_limit`` a positive number (inf
    allowed), ``fidelity`` physical or paper, ``preset`` a name."""
    if kwargs is None:
        return {}
    if not isinstance(kwargs, dict):
        raise SuiteInputError(f"task_kwargs must be a dict, not {type(kwargs).__name__}")
    out = dict(kwargs)
    for key in out:
        if key not in known:
            raise SuiteInputError(
                f"task_kwargs of '{task}': unknown key {inputs.safe_repr(key)}"
                f"{inputs.did_you_mean(str(key), known)} (known: {', '.join(known)})")
    if "random" in out:
        out["random"] = seed(out["random"], "task_kwargs['random']")
    if "time_limit" in out:
        limit = out["time_limit"]
        if isinstance(limit, bool) or not isinstance(limit, int | float) \
                or math.isnan(limit) or limit <= 0:
            raise SuiteInputError(f"task_kwargs['time_limit'] = {inputs.safe_repr(limit)} "
                                  "must be a positive number of seconds (inf: no limit)")
    if "effort_cost" in out:
        cost = out["effort_cost"]
        if isinstance(cost, bool) or not isinstance(cost, int | float) \
                or not math.isfinite(cost) or cost < 0:
            raise SuiteInputError(f"task_kwargs['effort_cost'] = {inputs.safe_repr(cost)} "
                                  "must be a finite number >= 0 (v1 tasks' valve-effort weight)")
    if "fidelity" in out and out["fidelity"] not in FIDELITIES:
        raise SuiteInputError(f"task_kwargs['fidelity'] = {inputs.safe_repr(out['fidelity'])}"
                              " must be physical or paper"
                              + inputs.did_you_mean(out["fidelity"], FIDELITIES))
    if "preset" in out:
        try:
            inputs.name(out["preset"], "task_kwargs['preset']")
        except HdfrmsError as exc:
            raise SuiteInputError(str(exc)) from None
    return out
