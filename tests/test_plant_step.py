"""The one plant step (issue 13): its state in MjData, the MjModel as scratch, the compiled
path against its fallback, and the divergence check."""

import mujoco
import numpy as np
import pytest

from hdfrms_mj.errors import DivergenceError
from hdfrms_mj.params import load_preset
from hdfrms_mj.plant import mjstep, step
from hdfrms_mj.plant.actuators import ActuatorSet
from hdfrms_mj.plant.geometry import moment_arm
from hdfrms_mj.plant.payload import PayloadSchedule
from hdfrms_mj.plant.plant import Plant
from hdfrms_mj.plant.state import FIELDS, VALVE_FIELDS, userdata_size
from hdfrms_mj.runs.closed_loop import ClosedLoop, RunConfig, make_controller


def _wiggle(hold, n):
    return hold * (1.0 + 0.5 * np.sin(n * 1e-2))


@pytest.mark.parametrize("fidelity,preset", [("paper", "paper"), ("physical", "feasible")])
def test_userdata_layout_is_what_the_model_declares(fidelity, preset):
    """Every field a view onto the simulation's userdata, none overlapping; paper fidelity's
    model has no room for the physical valves' state (its layout, and MJCF, as before the
    valves had one) and gets zero stand-ins of their own."""
    physical = fidelity == "physical"
    plant = Plant(load_preset(preset), fidelity, 5, 0.0)
    assert plant.model.nuserdata == userdata_size(3, physical)
    assert userdata_size(3, False) + 9 == userdata_size(3, True)  # spool, valve, clipped
    v = plant.views(0)
    assert v.pressure.shape == (1, 3, 2) and v.payload_schedule.shape == (5,)
    held = [name for name, _ in FIELDS if physical or name not in VALVE_FIELDS]
    assert sum(getattr(v, name).size for name in held) == userdata_size(3, physical)
    for name, _ in FIELDS:
        assert np.shares_memory(getattr(v, name), plant.datas[0].userdata) == (name in held), \
            name


def test_mujocos_c_step_equals_the_bindings(paper):
    plant = Plant(paper, "paper", 5, 300.0)
    plant.reset()
    assert mjstep.check(plant.model, plant.datas[0], steps=20)
    assert plant.steppers[0].fused  # this machine runs the compiled path


@pytest.mark.parametrize("fidelity,preset", [("paper", "paper"), ("physical", "feasible")])
def test_the_fallback_steps_bitwise_like_the_compiled_step(monkeypatch, fidelity, preset):
    """Where MuJoCo's C mj_step is not available to compiled code, the plant steps its two
    compiled halves around mujoco.mj_step: the same results, bit for bit."""
    fused = Plant(load_preset(preset), fidelity, 5, 300.0)
    monkeypatch.setattr(mjstep, "available", lambda *_: False)
    fallback = Plant(load_preset(preset), fidelity, 5, 300.0)
    assert fused.steppers[0].fused and not fallback.steppers[0].fused
    holds = [p.reset() for p in (fused, fallback)]
    for n in range(300):
        for p, hold in zip((fused, fallback), holds, strict=True):
            p.step(_wiggle(hold, n))
    for a, b in zip(fused.datas[0].userdata, fallback.datas[0].userdata, strict=True):
        assert a.tobytes() == b.tobytes()
    assert fused.datas[0].qpos.tobytes() == fallback.datas[0].qpos.tobytes()


@pytest.mark.parametrize("fidelity,preset", [("paper", "paper"), ("physical", "feasible")])
def test_simulations_sharing_one_model_step_like_separate_ones(fidelity, preset):
    """Two runs with different payloads (600 kg; 600 -> 100 kg at 20 ms) on one shared MjModel,
    stepped in turn, match the same runs each on its own model: what the step writes into the
    model (the joints' implicit damping, the payload mass) is scratch, and a run's state is
    its MjData (copying qpos, qvel and userdata copies the run)."""
    p = load_preset(preset)
    schedules = (PayloadSchedule.constant(600.0), PayloadSchedule.step(600.0, 100.0, 0.02))
    alone = [Plant(p, fidelity, 5, s) for s in schedules]
    theta = ([1.0, 0.1, 0.2], [0.5, 0.3, 0.4])
    holds = [a.reset(theta[b])[0] for b, a in enumerate(alone)]
    shared = Plant(p, fidelity, 5, 600.0, batch=2)
    assert shared.models[0] is shared.models[1]
    for b, data in enumerate(shared.datas):
        source = alone[b].datas[0]
        data.qpos[:], data.qvel[:], data.userdata[:] = source.qpos, source.qvel, source.userdata
    for n in range(400):
        for b in range(2):
            shared.steppers[b].step(_wiggle(holds[b], n))
            alone[b].step(_wiggle(holds[b], n))
    for b in range(2):
        assert shared.datas[b].qpos.tobytes() == alone[b].datas[0].qpos.tobytes()
        assert shared.datas[b].userdata.tobytes() == alone[b].datas[0].userdata.tobytes()
    assert shared.payload_mass().tolist() == [600.0, 100.0]


def test_the_payload_changes_at_the_step_index_whoever_steps(paper):
    """The general and the fused loop apply a payload step at the same step n (t_n = n dt,
    n = round(time / dt)): their logs are identical."""
    schedule = PayloadSchedule.step(600.0, 200.0, 0.05)
    logs = []
    for fused in (True, False):
        cfg = RunConfig(paper, "paper", 10, schedule, duration_s=0.1, fused=fused)
        loop = ClosedLoop(cfg, make_controller("composite", cfg))
        logs.append(loop.run())
        assert loop.path == ("fused" if fused else "general")  # two paths compared
    with pytest.raises((AttributeError, TypeError)):  # a frozen, slotted configuration
        cfg.fast_path = True
    for key in ("theta", "current", "payload", "qpos", "load_pressure"):
        assert logs[0][key].tobytes() == logs[1][key].tobytes(), key
    changed = np.nonzero(logs[0]["payload"] == 200.0)[0][0]
    assert logs[0]["t"][changed] == pytest.approx(0.05, abs=1e-12)


def test_a_non_finite_state_names_the_time_and_the_actuator(paper):
    plant = Plant(paper, "paper", 5, 300.0)
    hold = plant.reset()
    for _ in range(30):
        plant.step(hold)
    plant.views(0).force[0, 2] = np.nan
    with pytest.raises(DivergenceError, match=r"simulation 0 diverged at t = 0\.0030 s "
                                              r"\(step 30\): .*actuator cylinder3"):
        plant.step(hold)


def test_a_reset_by_mujoco_names_the_joint(paper):
    plant = Plant(paper, "paper", 5, 300.0)
    hold = plant.reset()
    plant.step(hold)
    plant.datas[0].qvel[plant.arm.joint_dof[1]] = 1e12  # MuJoCo resets on a huge velocity
    with pytest.raises(DivergenceError, match=r"t = 0\.0001 s \(step 1\): MuJoCo reset it: "
                                              r".*velocity at joint theta2 \(actuator "
                                              r"cylinder2\)"):
        plant.step(hold)


def test_a_state_cleared_by_a_reset_is_not_stepped(paper):
    plant = Plant(paper, "paper", 5, 300.0)
    hold = plant.reset()
    mujoco.mj_resetData(plant.model, plant.datas[0])
    with pytest.raises(DivergenceError, match="not initialised"):
        plant.step(hold)


def test_equilibrium_holds_the_load_in_both_fidelities():
    act = ActuatorSet.from_preset(load_preset("feasible"))
    torque = np.array([[0.0, 4e4, 1e4]])
    theta = np.array([[0.0, 0.5, 0.3]])
    arm = np.array([[1.0, *(moment_arm(theta[0, j], act.mount_a[j], act.mount_b[j],
                                       act.offset[j]) for j in (1, 2))]])
    for fidelity in step.FIDELITIES:
        _, force, pressure = step.equilibrium(act, fidelity, torque, theta)
        if fidelity == "paper":
            np.testing.assert_allclose(arm * force, torque, rtol=1e-12)
        else:  # A1 p1 - A2 p2 = tau / J with p1 + p2 = P_s + P_t
            held = act.area1 * pressure[:, :, 0] - act.area2 * pressure[:, :, 1]
            np.testing.assert_allclose(arm * held, torque, rtol=1e-9, atol=1e-6)
            np.testing.assert_allclose(pressure.sum(axis=2)[0, 1:],
                                       act.fluid.supply + act.fluid.tank, rtol=1e-12)
            assert step.holdable(act, fidelity, pressure).all()
