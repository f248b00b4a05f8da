"""The project's one error type.

Every problem a user can cause (a bad preset, an unknown scenario, an unwritable folder, a run
that diverges) raises :class:`HdfrmsError` with a message that names the problem in one line.
The command line turns it into that line on stderr and a non-zero exit, without a traceback.
"""

from __future__ import annotations

import math


class HdfrmsError(Exception):
    """A user-facing error whose message is one actionable line."""


def _plain(values) -> list:
    """Floats of ``values``, non-finite ones (and None) as None, so that a sweep's row stays
    valid JSON."""
    return [None if v is None or not math.isfinite(float(v)) else float(v) for v in values]


class DivergenceError(HdfrmsError):
    """A simulation left its physical range; the message says when and where, and so do the
    fields every raiser sets:

    - ``time_s``: the simulated time the message names (s);
    - ``step``: the index of that step (0.1 ms steps from the start);
    - ``where``: the actuator (``motor``, ``cylinder2``, ...) or joint that left its range,
      ``""`` where the simulation cannot tell;
    - ``state``: a few readings of the simulation at that step, name -> list of floats
      (``theta`` rad, ``theta_dot`` rad/s, ``current`` A, ``force`` N or N m; None where a
      value is not finite);
    - ``log``: the run's log up to its last row before the divergence (schema keys to
      arrays), where a closed loop ran it; None from a bare plant step.
    """

    def __init__(self, message: str, *, time_s: float | None, step: int | None, where: str,
                 state: dict | None, log: dict | None = None):
        super().__init__(message)
        self.time_s = None if time_s is None else float(time_s)
        self.step = None if step is None else int(step)
        self.where = str(where)
        self.state = {k: _plain(v) for k, v in (state or {}).items()}
        self.log = log

    def fields(self) -> dict:
        """time_s, step, where and state (what a sweep's row records of the divergence)."""
        return {"time_s": self.time_s, "step": self.step, "where": self.where,
                "state": self.state}

    def again(self, message: str, log: dict | None = None) -> DivergenceError:
        """The same divergence (its fields) under ``message``, with ``log`` if given."""
        return DivergenceError(message, **self.fields(),
                               log=self.log if log is None else log)

    def __reduce__(self):  # keyword fields survive pickling (a Ray worker's error)
        return _rebuild, (str(self), self.fields(), self.log)


def _rebuild(message: str, fields: dict, log) -> DivergenceError:
    return DivergenceError(message, **fields, log=log)
