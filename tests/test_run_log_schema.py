"""The run-log schema: what the runner writes, what log.npz holds and what a reader accepts;
the link-3 tip deflection against independent results (issue 13, item 4)."""

import mujoco
import numpy as np
import pytest

from hdfrms_mj import api
from hdfrms_mj.errors import HdfrmsError
from hdfrms_mj.outputs.run_log import load_run_log
from hdfrms_mj.plant.linear import static_tip_deflection
from hdfrms_mj.plant.model import build
from hdfrms_mj.runs import run_log_schema as schema
from hdfrms_mj.runs.metrics import link3_tip_deflection

pytestmark = pytest.mark.xdist_group("run_log_schema")  # module fixtures once


def _tip_in_root_frame(arm, data):
    """The MuJoCo tip site's position in link 3's body frame (its root section)."""
    body = arm.model.body("link3").id
    rotation = data.xmat[body].reshape(3, 3)
    return rotation.T @ (data.site_xpos[arm.tip_site] - data.xpos[body])


@pytest.mark.parametrize("segments", [1, 3, 10, 20])
def test_tip_deflection_is_the_mujoco_tip_site_in_the_root_frame(paper, segments):
    """Large random hinge angles and joint angles: the chain's geometry evaluated two ways
    (the sum of s_i sin(phi_i) against MuJoCo's forward kinematics). Only rounding separates
    them: a few ulp of 6 m (8.9e-16 m) per piece, so 1e-12 m is generous and still a
    millionth of a millimetre; the transverse offset itself reaches metres here."""
    arm = build(paper, segments, 300.0)
    data = mujoco.MjData(arm.model)
    rng = np.random.default_rng(segments)
    for _ in range(5):
        data.qpos[:] = 0.0
        data.qpos[arm.joint_qpos] = rng.uniform(-1.0, 1.0, 3)
        data.qpos[arm.hinge_qpos] = rng.uniform(-0.3, 0.3, segments)
        mujoco.mj_kinematics(arm.model, data)
        tip = _tip_in_root_frame(arm, data)
        w = link3_tip_deflection(data.qpos[arm.hinge_qpos], paper.mechanism.link3_length_m)
        assert abs(tip[1]) < 1e-12  # bending in the x-z plane of the root section only
        assert w == pytest.approx(tip[0], abs=1e-12)


@pytest.mark.parametrize("segments", [5, 10, 40])
def test_static_cantilever_under_a_tip_load(paper, segments):
    """A tip force P on link 3 clamped at its root (theta3 locked, no gravity): hinge i at
    x_i = (i + 1/2) l carries the moment P (L - x_i), so its angle is a_i = P (L - x_i) / k
    with MuJoCo's hinge stiffness k = EI / l. The chain's tip then sits at
    w = (P l / k) sum (L - x_i)^2 = P L^3 / (3 EI) (1 - 1 / (4 N^2)) (sum of (m + 1/2)^2
    over m < N is N^3 / 3 - N / 12), and at J K^-1 J^T P by MuJoCo's tip Jacobian
    (plant.linear.static_tip_deflection). P is small (w / L ~ 1e-6), so the sines differ
    from their angles by 1e-12 relative: 1e-9 bounds both comparisons."""
    arm = build(paper, segments, 0.0)
    m = paper.mechanism
    L, EI = m.link3_length_m, m.link3_bending_stiffness_nm2
    force = 1e-6 * 3 * EI / L**2  # w ~ 1e-6 L
    x = (np.arange(segments) + 0.5) * L / segments
    hinges = [arm.model.joint(f"link3_hinge_{i}").id for i in range(segments)]
    k = arm.model.jnt_stiffness[hinges]  # EI / l, written with 12 significant digits
    np.testing.assert_allclose(k, EI / (L / segments), rtol=1e-11)
    w = link3_tip_deflection(force * (L - x) / k, L)
    exact_chain = force * L**3 / (3 * EI) * (1 - 1 / (4 * segments**2))
    assert w == pytest.approx(exact_chain, rel=1e-9)
    assert w == pytest.approx(static_tip_deflection(arm, force), rel=1e-9)


@pytest.fixture(scope="module")
def short_run():
    return api.run("uncertain-600kg", duration_s=0.2)


def test_the_runner_writes_every_schema_key_with_its_shape_and_the_tip_for_real(paper,
                                                                                short_run):
    log = short_run.log
    rows, nq = len(log["t"]), np.shape(log["qpos"])[1]
    assert rows == 201
    assert set(log) == set(schema.series_keys("paper")) | {"steps", "wall_time_s", "model_xml"}
    for key in schema.series_keys("paper"):
        assert log[key].shape == schema.shape_of(key, rows, nq), key
        assert log[key].dtype == schema.BY_KEY[key].dtype, key
    schema.check(log, "run")
    # the logged tip is the MuJoCo tip site of the logged states (to rounding, see above)
    arm = build(paper, 10, 600.0)
    data = mujoco.MjData(arm.model)
    for row in (0, 50, 120, 200):
        data.qpos[:] = log["qpos"][row]
        mujoco.mj_kinematics(arm.model, data)
        assert log["tip_deflection"][row] == pytest.approx(_tip_in_root_frame(arm, data)[0],
                                                           abs=1e-12)
    assert np.abs(log["tip_deflection"]).max() > 1e-3  # the 600 kg link bends millimetres
    assert short_run.metrics["max_tip_deflection_m"] == np.abs(log["tip_deflection"]).max()


def test_physical_fidelity_adds_its_four_series():
    assert set(schema.series_keys("physical")) - set(schema.series_keys("paper")) == {
        "chamber_pressure", "pressure_limited", "spool_current", "valve_clipped"}
    log = schema.allocate(4, 13, "physical")
    assert log["spool_current"].shape == log["valve_clipped"].shape == (4, 3)
    assert log["chamber_pressure"].shape == (4, 3, 2) and log["pressure_limited"].dtype == bool
    assert log["qpos"].shape == (4, 13) and log["current_parts"].shape == (4, 3, 3)


def test_a_saved_log_reads_back_equal_and_holds_the_schema_keys(tmp_path, short_run):
    short_run.save(tmp_path / "out")
    back = api.load_log(tmp_path / "out" / "log.npz")
    assert set(back) == set(schema.series_keys("paper")) | {"model_xml", "scenario", "model",
                                                                  "spec_json"}
    for key in schema.series_keys("paper"):
        np.testing.assert_array_equal(back[key], short_run.log[key], err_msg=key)
    assert str(back["scenario"]) == "uncertain-600kg"


@pytest.mark.parametrize("change,message", [
    (lambda log: log.update(theta=log["theta"].astype(np.int64)), "theta is not a real float"),
    # complex: refused by the archive's header check, before the schema's
    (lambda log: log.update(current=log["current"] + 0j),
     r"member current\.npy holds dtype <c16, not numbers"),
    (lambda log: log.update(q=log["q"][:, :1]), r"q has shape \(201, 1\), expected \(201, 2\)"),
    (lambda log: log.update(payload=log["payload"][:-1]), r"payload has shape \(200,\)"),
    (lambda log: log["load_pressure"].__setitem__((5, 1), np.inf), "load_pressure holds non"),
    (lambda log: log["t"].__setitem__(7, log["t"][6]), "t must be finite and strictly incr"),
    (lambda log: log.update(pressure_limited=np.zeros((201, 3))), "pressure_limited is not b"),
    (lambda log: log.update(model_xml=np.array(3.0)), "model_xml is not text"),
])
def test_a_file_that_breaks_the_schema_is_refused_in_one_line(tmp_path, short_run, change,
                                                              message):
    log = {k: np.array(v) for k, v in schema.saved_arrays(short_run.log, "x").items()}
    change(log)
    path = tmp_path / "bad.npz"
    np.savez(path, **log)
    with pytest.raises(HdfrmsError, match=message) as info:
        load_run_log(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)
