"""A controller's compiled step, as handed to a simulation loop.

A controller's step has the signature

    step(t, first, theta, theta_dot, actuator_force, hinge_angles, hinge_rates,
         chamber_pressures, state)

(t in s, ``first`` true on the run's first step, the measurements of
:class:`controllers.measurement.Measurement` as float arrays, ``chamber_pressures`` (3, 2) Pa
in physical fidelity and any 2-D array, unread, in paper fidelity; ``state`` the
controller's compiled record) and writes its results into ``state``. :class:`CompiledStep`
holds it in the two forms a loop needs:

- called from Python, it runs the numba-compiled function (``njit``);
- passed to an ``@njit`` loop, it is a first-class function typed by its signature alone
  (numba's wrapper-address protocol, backed by a ``numba.cfunc`` of the same Python
  function), so the loop is compiled once and cached whatever controller instance it is
  given, and calls the step without returning to Python.

Both forms compile the same Python function with the same flags: they give the same bits.
"""

from __future__ import annotations

import numba
from numba import cfunc, types
from numba.extending import typeof_impl

_ARRAY = types.float64[:]  # any layout: the loop's views need not be contiguous
_ARRAY2 = types.float64[:, :]
_CACHE: dict = {}


class CompiledStep(types.WrapperAddressProtocol):
    """``step(t, first, theta, theta_dot, actuator_force, hinge_angles, hinge_rates,
    chamber_pressures, state)`` from Python or from compiled code; see the module
    docstring."""

    def __init__(self, function, jitted, state_type):
        self.function = function  # the Python function both forms compile
        self.jitted = jitted
        self.state_type = state_type
        self._signature = types.void(types.float64, types.boolean, _ARRAY, _ARRAY, _ARRAY,
                                     _ARRAY, _ARRAY, _ARRAY2, state_type)
        self.numba_type = types.FunctionType(self._signature)
        self._cfunc = cfunc(self._signature, cache=True)(function)

    def __wrapper_address__(self) -> int:
        return self._cfunc.address

    def signature(self):
        return self._signature

    def __call__(self, t, first, theta, theta_dot, actuator_force, hinge_angles, hinge_rates,
                 chamber_pressures, state):
        self.jitted(t, first, theta, theta_dot, actuator_force, hinge_angles, hinge_rates,
                    chamber_pressures, state)


@typeof_impl.register(CompiledStep)
def _typeof_compiled_step(val, _context):
    # the type built once (numba's generic path builds a FunctionType on every call)
    return val.numba_type


def compiled_step(function, jitted, state) -> CompiledStep:
    """The CompiledStep of ``function`` (with its ``njit`` form ``jitted``) for states of
    ``state``'s numba type; built once per process and type."""
    state_type = numba.typeof(state)
    key = (function, state_type)
    if key not in _CACHE:
        _CACHE[key] = CompiledStep(function, jitted, state_type)
    return _CACHE[key]
