"""The assumed-mode model as a closed-loop plant (issue 5, build item 3: "the same loop runs
the AMM plant for comparison")."""

import numpy as np
import pytest

from hdfrms_mj.design.amm import simulate_hydraulic
from hdfrms_mj.plant.payload import PayloadSchedule
from hdfrms_mj.runs.amm_plant import AmmPlant
from hdfrms_mj.runs.closed_loop import ClosedLoop, RunConfig, make_controller

THETA0 = (1.0, 0.1, 0.2)


def test_the_plant_rests_at_its_equilibrium(paper):
    plant = AmmPlant(paper, 10, PayloadSchedule.constant(600.0))
    hold = plant.reset(THETA0)
    y0 = plant.y.copy()
    for _ in range(2000):  # 0.2 s under the holding currents
        plant.step(hold)
    assert np.abs(plant.y[:3] - y0[:3]).max() < 1e-6
    assert np.abs(plant.y[3:5] - y0[3:5]).max() < 1e-6 * max(1.0, np.abs(y0[3:5]).max())


@pytest.mark.slow
def test_the_stepper_follows_scipy_on_the_same_equations(paper):
    """Against simulate_hydraulic (LSODA, rtol 1e-5: its angles differ from those at rtol 1e-8
    by 3e-10 rad, six decades below the bound) with a current step at 600 kg: 0.3 s in
    which the joints move 0.06-0.08 rad. At 0 kg the same check passes at ten times the cost
    of the stiff reference; the 0 kg closed loop is compared with MuJoCo below. The hydraulic
    coupling is backward Euler (first order: it must damp the motor's 10 kHz oil column), so
    the tolerance is 0.3 % of the motion for the angles, 3 % for q1 and the cylinder forces."""
    plant = AmmPlant(paper, 10, PayloadSchedule.constant(600.0))
    hold = plant.reset(THETA0)[0]
    x0, f0 = plant.y[:5].copy(), plant.y[10:13].copy()
    current = hold + np.array([2e-3, 1e-3, -1e-3])
    for _ in range(3000):
        plant.step(current[None])
    ref = simulate_hydraulic(plant.amm, paper, x0, 0.3, lambda *_: current,
                             force0=f0, t_eval=[0.3], rtol=1e-5, atol=1e-10).y[:, -1]
    moved = np.abs(ref[:3] - x0[:3]).max()
    assert moved > 0.05
    assert np.abs(plant.y[:3] - ref[:3]).max() < 3e-3 * moved
    assert abs(plant.y[3] - ref[3]) < 0.03 * abs(ref[3])
    np.testing.assert_allclose(plant.y[11:13], ref[11:13], rtol=0.03)


@pytest.mark.slow
def test_the_same_loop_runs_the_amm_plant_and_agrees_with_mujoco(paper):
    """Composite controller, 0 kg, 3 s of the paper's trajectory on both plants: the joint
    angles agree to 1e-3 rad and the first modal coordinate to 15 % of its peak (the chain of
    10 pieces against two assumed modes)."""
    logs = {}
    for plant in ("mujoco", "amm"):
        cfg = RunConfig(preset=paper, payload=PayloadSchedule.constant(0.0), duration_s=3.0,
                        plant=plant)
        logs[plant] = ClosedLoop(cfg, make_controller("composite", cfg)).run()
    a, b = logs["mujoco"], logs["amm"]
    assert a["t"].shape == b["t"].shape and a["qpos"].shape == b["qpos"].shape
    assert np.abs(a["theta"] - b["theta"]).max() < 1e-3
    peak = np.abs(a["q"][:, 0]).max()
    assert peak > 0.01
    assert np.abs(a["q"][:, 0] - b["q"][:, 0]).max() < 0.15 * peak
    # the AMM run's qpos is the arm's: its hinge angles project back onto its own q
    assert np.isfinite(b["qpos"]).all()


def test_the_amm_plant_is_paper_fidelity_only(paper):
    from hdfrms_mj.errors import HdfrmsError

    cfg = RunConfig(preset=paper, fidelity="physical", plant="amm")
    with pytest.raises(HdfrmsError, match="paper-fidelity"):
        ClosedLoop(cfg, make_controller("composite", cfg))


@pytest.mark.slow
def test_run_compares_the_plants_on_request(tmp_path, capsys):
    import json

    from hdfrms_mj.cli import main

    out = tmp_path / "cmp"
    assert main(["run", "nominal-0kg", "--duration", "0.5", "--compare-amm", "--out",
                 str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    amm = metrics["amm_plant"]
    assert max(amm["max_theta_difference_rad"]) < 1e-3
    assert (out / "plants.png").stat().st_size > 10000
    assert main(["run", "nominal-0kg", "--plant", "amm", "--fidelity", "physical", "--out",
                 str(tmp_path / "x")]) == 2
    assert "paper-fidelity hydraulics only" in capsys.readouterr().err
