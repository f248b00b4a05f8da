"""``hdfrms warmup``: compile (or load from numba's cache) every kernel of the package, by a
very short run of each shipped path, so that the first real run starts at once.

numba caches each compiled kernel on disk (``NUMBA_CACHE_DIR``, or ``__pycache__`` beside the
package's sources: :func:`hdfrms_mj.outputs.progress.cache_location`); a warm-up on a cold
cache takes about a minute here, on a warm one a few seconds.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

RUN_S = 0.02  # simulated seconds of each closed-loop path
RIG = """[boom]
length_m = 3.0
mass_kg = 200.0
tip_mass_kg = 300.0
angle0_rad = 0.6
[cylinder]
base_point_m = [0.6, 0.0]
boom_point_m = 1.2
cap_area_m2 = 0.005
rod_area_m2 = 0.003
length_min_m = 0.6
length_max_m = 1.4
dead_volume_cap_m3 = 2e-4
dead_volume_rod_m3 = 2e-4
bulk_modulus_pa = 1e9
viscous_damping_ns_m = 2000.0
rod_pressure0_pa = 1e6
[valve]
flow_coefficient = 2e-7
supply_pa = 10e6
tank_pa = 0.0
laminar_pa = 1e5
schedule = [[0.0, 0.0], [0.01, 0.4]]
[run]
duration_s = 0.02
dt_s = 1e-4
gravity_m_s2 = 9.81
"""


def _loop(scenario: str, **kwargs):
    from hdfrms_mj import api

    return lambda: api.run(scenario, duration_s=RUN_S, **kwargs)


def _rig():
    from hdfrms_mj.tools.rig import load_rig, simulate

    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "rig.toml"
        path.write_text(RIG, encoding="utf-8")
        simulate(load_rig(path))


def _suite():
    from hdfrms_mj import suite

    env = suite.load("track", task_kwargs={"random": 0})
    env.reset()
    for _ in range(3):
        env.step(np.zeros(3))


def _batch():
    from hdfrms_mj.params import load_preset
    from hdfrms_mj.plant.plant import Plant

    plant = Plant(load_preset("feasible"), "physical", 10, 300.0, batch=2)
    hold = plant.reset(np.array([[1.0, 0.1, 0.2], [0.5, 0.3, 0.4]]))
    for _ in range(3):
        plant.step(hold)


PHYSICAL = {"fidelity": "physical", "preset": "feasible"}
PATHS = (
    ("closed loop, paper fidelity (fused)", _loop("uncertain-600kg")),
    ("closed loop, paper fidelity (general)", _loop("uncertain-600kg", fused=False)),
    ("closed loop, physical fidelity (fused)", _loop("nominal-600kg", **PHYSICAL)),
    ("closed loop, physical fidelity (general)", _loop("nominal-600kg", fused=False,
                                                        **PHYSICAL)),
    ("the learning critic (fused)", _loop("adp-learning")),
    ("the learning critic, physical fidelity", _loop("adp-learning", **PHYSICAL)),
    ("the ASMC comparator", _loop("compare-450kg", controller="asmc")),
    ("the PID baseline", _loop("nominal-300kg", controller="pid", **PHYSICAL)),
    ("the assumed-mode plant", _loop("nominal-600kg", plant="amm")),
    ("the test rig", _rig),
    ("the dm_control suite", _suite),
    ("the batched plant", _batch),
)


def warmup(say=print) -> float:
    """Run every path of :data:`PATHS` once (``say`` a line each); returns the seconds."""
    started = time.perf_counter()
    for name, path in PATHS:
        t0 = time.perf_counter()
        path()
        say(f"  {name}: {time.perf_counter() - t0:.1f} s")
    return time.perf_counter() - started
