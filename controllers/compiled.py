"""A controller's compiled step, as handed to a simulation loop.

A controller's step has the signature

    step(t, first, theta, theta_dot, actuator_force, hinge_angles, hinge_rates,
         chamber_pressures, state)

(t in s, ``first`` true on the run's first step, the measurements of
:class:`controllers.measurement.Measurement` as float arrays, ``chamber_pressures`` (3, 2) Pa
in physical fidelity and any 2-D array, unread, in paper fidelity; ``state`` the
controller's compiled record) and writes its results into ``state``. :class:`CompiledStep`
holds it in the two forms a loop needs:

- called from Python, it runs the numba-compiled function (``njit``, compiled for the same
  signature, so the two forms share every compiled callee: one compile of the controller's
  parts per process);
- passed to an ``@njit`` loop, it is a first-class function typed by its signature alone
  (numba's wrapper-address protocol, backed by a ``numba.cfunc`` of the same Python
  function), so the loop is compiled once and cached whatever controller instance it is
  given, and calls the step without returning to Python.

Both forms compile the same Python function with the same flags: they give the same bits.
"""

from __future__ import annotations

from types import FunctionType

import numba
from numba import cfunc, njit, types
from numba.extending import typeof_impl

_ARRAY = types.float64[:]  # any layout: the loop's views need not be contiguous
_ARRAY2 = types.float64[:, :]
_CACHE: dict = {}


class CompiledStep(types.WrapperAddressProtocol):
    """``step(t, first, theta, theta_dot, actuator_force, hinge_angles, hinge_rates,
    chamber_pressures, state)`` from Python or from compiled code; see the module
    docstring."""

    def __init__(self, function, state_type):
        self.function = function  # the Python function both forms compile
        self.state_type = state_type
        self._signature = types.void(types.float64, types.boolean, _ARRAY, _ARRAY, _ARRAY,
                                     _ARRAY, _ARRAY, _ARRAY2, state_type)
        self.numba_type = types.FunctionType(self._signature)
        self._cfunc = cfunc(self._signature, cache=True)(_cache_twin(function, "cfunc"))
        self._jitted = None

    @property
    def jitted(self):
        """The ``njit`` form, compiled (or loaded from numba's cache) on first use."""
        if self._jitted is None:
            self._jitted = njit(self._signature, cache=True)(self.function)
        return self._jitted

    def __wrapper_address__(self) -> int:
        return self._cfunc.address

    def signature(self):
        return self._signature

    def __call__(self, t, first, theta, theta_dot, actuator_force, hinge_angles, hinge_rates,
                 chamber_pressures, state):
        self.jitted(t, first, theta, theta_dot, actuator_force, hinge_angles, hinge_rates,
                    chamber_pressures, state)


def _cache_twin(function, tag: str):
    """``function`` under the name ``<name>_<tag>``: numba files a function's cached code by
    its name and keys it by signature only, so a ``cfunc`` and an ``njit`` of one function for
    one signature would overwrite each other's entries (and load the wrong kind: a crash)."""
    twin = FunctionType(function.__code__, function.__globals__, function.__name__,
                        function.__defaults__, function.__closure__)
    twin.__qualname__ = f"{function.__qualname__}_{tag}"
    return twin


@typeof_impl.register(CompiledStep)
def _typeof_compiled_step(val, _context):
    # the type built once (numba's generic path builds a FunctionType on every call)
    return val.numba_type


def compiled_step(function, state) -> CompiledStep:
    """The CompiledStep of ``function`` for states of ``state``'s numba type; built once per
    process and type."""
    state_type = numba.typeof(state)
    key = (function, state_type)
    if key not in _CACHE:
        _CACHE[key] = CompiledStep(function, state_type)
    return _CACHE[key]
