"""The one-cylinder test rig against closed forms and a SciPy reference (issue 8)."""

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from hdfrms_mj.cli import main
from hdfrms_mj.errors import DivergenceError
from hdfrms_mj.plant import mjstep
from hdfrms_mj.tools import bench, rig

pytestmark = pytest.mark.xdist_group("rig")  # module fixtures once

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "rig_boom.toml"
TEXT = EXAMPLE.read_text()


def _spec(tmp_path, text, name="rig.toml"):
    path = tmp_path / name
    path.write_text(text)
    return rig.load_rig(path)


@pytest.fixture(scope="module")
def example():
    return rig.load_rig(EXAMPLE)


def test_closed_valve_holds_the_initial_angle(tmp_path):
    spec = _spec(tmp_path, TEXT.replace(
        "schedule = [[0.0, 0.0], [0.5, 0.4], [2.0, -0.4], [3.5, 0.2], [4.5, 0.0]]",
        "schedule = [[0.0, 0.0]]").replace("duration_s = 5.0", "duration_s = 1.0"))
    run = rig.simulate(spec)
    assert np.abs(run.theta - spec.boom["angle0_rad"]).max() < 1e-9


def test_cap_pressure_step_rings_at_the_oil_column_frequency(tmp_path):
    spec = _spec(tmp_path, TEXT.replace(
        "schedule = [[0.0, 0.0], [0.5, 0.4], [2.0, -0.4], [3.5, 0.2], [4.5, 0.0]]",
        "schedule = [[0.0, 0.0]]").replace("duration_s = 5.0", "duration_s = 1.0"))
    p1, _ = rig.initial_pressures(spec)
    run = rig.simulate(spec, p_cap0=1.01 * p1)
    c, b = spec.cylinder, spec.boom
    th0 = b["angle0_rad"]
    y_of, arm_of, *_ = rig.rig_geometry(spec)
    y0, j0 = y_of(th0), arm_of(th0)
    v_cap = c["dead_volume_cap_m3"] + c["cap_area_m2"] * (y0 - c["length_min_m"])
    v_rod = c["dead_volume_rod_m3"] + c["rod_area_m2"] * (c["length_max_m"] - y0)
    inertia = b["mass_kg"] * b["length_m"] ** 2 / 3 + b["tip_mass_kg"] * b["length_m"] ** 2
    omega = math.sqrt(c["bulk_modulus_pa"] * (c["cap_area_m2"] ** 2 / v_cap
                                              + c["rod_area_m2"] ** 2 / v_rod)
                      / (inertia / j0**2))
    s = run.theta_dot
    idx = np.nonzero((s[:-1] < 0) & (s[1:] >= 0))[0]
    tc = run.t[idx] - s[idx] * (run.t[idx + 1] - run.t[idx]) / (s[idx + 1] - s[idx])
    measured = 2 * math.pi / np.mean(np.diff(tc))
    assert measured == pytest.approx(omega, rel=0.01)


@pytest.mark.slow
def test_rig_agrees_with_the_scipy_reference(example):
    ref = rig.reference(example)
    fine = rig.simulate(example, dt=1e-4)
    assert np.abs(fine.theta - ref.theta).max() < 2e-5
    assert max(np.abs(fine.p1 - ref.p1).max(), np.abs(fine.p2 - ref.p2).max()) < 10e3
    coarse = rig.simulate(example, dt=1e-3)
    assert np.abs(coarse.theta - ref.theta).max() < 2e-4
    # the boom really moves and the spool really reverses
    assert np.ptp(ref.theta) > 0.05 and np.ptp(ref.p1) > 3e6


@pytest.mark.slow
def test_rig_command_writes_its_outputs(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["rig", str(EXAMPLE), "--out", str(out), "--reference", "--json",
                 str(tmp_path / "rig-summary.json")]) == 0
    said = capsys.readouterr().out.splitlines()[-1]
    assert said == "  wrote " + ", ".join(str(p) for p in (
        out / "rig.npz", out / "rig.json", out / "rig.png", out / "reference.npz",
        tmp_path / "rig-summary.json"))  # every file it wrote, and only those
    assert (out / "reference.npz").is_file() and (tmp_path / "rig-summary.json").is_file()
    data = np.load(out / "rig.npz")
    assert set(data.files) == {"t", "theta", "theta_dot", "y", "y_dot", "p1", "p2"}
    assert np.allclose(np.diff(data["t"]), 1e-3)
    summary = json.loads((out / "rig.json").read_text())
    assert {"steps", "dt_s", "wall_time_s", "us_per_step"} <= set(summary)
    assert summary["steps"] == 50000
    assert summary["max_angle_error_rad"] < 2e-5
    assert (out / "rig.png").stat().st_size > 10000


def test_rig_runs_in_the_compiled_step_at_a_few_bare_steps_cost(example):
    """The rig is stepped by the arm's compiled plant step; its cost per step is reported
    beside a bare mj_step of the same model timed in the same call. The hydraulics (a
    Newton solve of both chambers a step) cost about one bare step: under 3 bare steps on a
    quiet machine, 4 leaves room for a loaded one."""
    summary = rig.summary(rig.simulate(example))
    assert summary["compiled"] and summary["steps"] == 50000
    assert summary["ratio_to_bare"] == pytest.approx(summary["us_per_step"]
                                                     / summary["bare_us_per_step"])
    assert summary["ratio_to_bare"] < 4.0
    cost = bench.rig_cost(EXAMPLE)  # what hdfrms bench reports (its "rig" entry)
    assert cost["compiled"] and cost["ratio"] < 4.0
    assert {"us_per_step", "bare_us_per_step", "ratio"} <= set(cost)


def test_the_python_fallback_steps_the_rig_bitwise_alike(example, monkeypatch):
    compiled_run = rig.simulate(example, dt=1e-3)
    monkeypatch.setattr(mjstep, "available", lambda *_: False)
    fallback = rig.simulate(example, dt=1e-3)
    assert compiled_run.compiled and not fallback.compiled
    for key, value in compiled_run.as_arrays().items():
        assert value.tobytes() == fallback.as_arrays()[key].tobytes(), key


@pytest.mark.parametrize("p_cap0,what", [
    (math.nan, r"MuJoCo reset it: non-finite or huge acceleration at joint boom_angle "
               r"\(actuator cylinder\)"),
    (1e30, r"the force of actuator cylinder \(5e\+27\) is non-finite or beyond 1e\+10"),
])
def test_a_diverging_rig_ends_in_a_divergence_error(example, p_cap0, what):
    """A NaN pressure (MuJoCo resets on the NaN acceleration it gives) or one MuJoCo would
    silently drop (its force beyond mjMAXVAL) is a DivergenceError with time and actuator."""
    with pytest.raises(DivergenceError, match=r"the rig diverged at t = 0\.0000 s "
                                              r"\(step 0\): " + what):
        rig.simulate(example, p_cap0=p_cap0)


BAD = {
    "missing key": (("cap_area_m2 = 0.005\n", ""), r"missing key 'cap_area_m2'"),
    "unknown key": (("laminar_pa = 1e5", "laminar_pa = 1e5\ncolour = 3"),
                    r"\[valve\] unknown key 'colour'"),
    "negative area": (("rod_area_m2 = 0.003", "rod_area_m2 = -0.003"),
                      r"rod_area_m2 = -0.003 must be positive"),
    "schedule order": (("[2.0, -0.4], [3.5, 0.2]", "[3.5, -0.4], [2.0, 0.2]"),
                       r"schedule times must increase strictly"),
    "non-finite": (("bulk_modulus_pa = 1e9", "bulk_modulus_pa = nan"),
                   r"bulk_modulus_pa = nan must be a finite number"),
    "spool range": (("[0.5, 0.4]", "[0.5, 1.4]"), r"spool 1.4 must lie in \[-1, 1\]"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_rig_files_fail_with_one_line(tmp_path, capsys, case):
    (old, new), pattern = BAD[case]
    assert old in TEXT
    path = tmp_path / "bad.toml"
    path.write_text(TEXT.replace(old, new, 1))
    out = tmp_path / "out"
    assert main(["rig", str(path), "--out", str(out)]) != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and re.search(pattern, err[0]), err
    assert not out.exists()


def test_mujocos_warnings_join_the_one_line_of_a_diverging_command(tmp_path, capfd,
                                                                    monkeypatch):
    """A supply of 1e300 Pa (let past the file's size check, which refuses it): MuJoCo warns
    (non-finite control and acceleration) and resets; the command prints one line with the
    time, the joint and MuJoCo's own words, no raw WARNING lines, and writes nothing."""
    from hdfrms_mj.tools import rig_spec

    monkeypatch.setitem(rig_spec.SIZES, "supply_pa", (1e4, math.inf, "Pa"))
    bad = tmp_path / "bad.toml"
    bad.write_text(re.sub(r"(?m)^supply_pa = .*$", "supply_pa = 1e300", TEXT))
    code = main(["rig", str(bad), "--out", str(tmp_path / "out")])
    err = capfd.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert "diverged at t = 0.0000 s" in err[0] and "MuJoCo: Nan, Inf or huge value" in err[0]
    assert not (tmp_path / "out").exists()
