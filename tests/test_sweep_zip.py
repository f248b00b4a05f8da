"""Axes walked together (``[sweep] zip``) and the shipped model-error studies built on them
(issue 26, item 3): each plant error alone at each end of its range, and plants with every
error drawn at once."""

from __future__ import annotations

import json

import pytest

from hdfrms_mj.errors import HdfrmsError
from hdfrms_mj.sweep.spec import describe, load_sweep, sweep_from_dict


def _sweep(axes: dict, zipped=None, **keys):
    raw = {"sweep": {"scenario": "uncertain-0kg", "duration_s": 0.1, **keys}, "axes": axes}
    if zipped is not None:
        raw["sweep"]["zip"] = zipped
    return sweep_from_dict(raw, "z.toml")


def test_zipped_axes_are_one_level_of_the_product_in_the_place_of_the_first():
    s = _sweep({"controller": ["composite", "pid"], "payload_kg": [0, 300, 600],
                "segments": [5, 10], "uncertainty_scale": [1, 2, 3]},
               ["payload_kg", "uncertainty_scale"])
    assert s.count == 2 * 3 * 2
    points = [(r.values["controller"], r.values["payload_kg"], r.values["segments"],
               r.values["uncertainty_scale"]) for r in s.runs()]
    assert points[:6] == [("composite", 0.0, 5, 1.0), ("composite", 0.0, 10, 1.0),
                          ("composite", 300.0, 5, 2.0), ("composite", 300.0, 10, 2.0),
                          ("composite", 600.0, 5, 3.0), ("composite", 600.0, 10, 3.0)]
    assert describe(s)["zip"] == ["payload_kg", "uncertainty_scale"]
    assert "zip" not in describe(_sweep({"payload_kg": [0, 300]}))


def test_zipped_distributions_draw_one_plant_per_index():
    s = _sweep({"payload_kg": {"distribution": "uniform", "low": 0, "high": 600, "count": 7},
                "plant_errors.fluid.supply_pa": {"distribution": "uniform", "low": 0.9,
                                                 "high": 1.1, "count": 7}},
               ["payload_kg", "plant_errors.fluid.supply_pa"])
    runs = s.runs()
    assert s.count == len(runs) == 7
    axes = dict(s.axes)
    assert [r.values["payload_kg"] for r in runs] == list(axes["payload_kg"])
    assert [r.values["plant_errors.fluid.supply_pa"] for r in runs] == \
        list(axes["plant_errors.fluid.supply_pa"])


@pytest.mark.parametrize("zipped, words", [
    (["payload_kg"], "zip must be a list of two or more axis names"),
    ("payload_kg", "zip must be a list of two or more axis names"),
    (["payload_kg", "segments"], "zip names 'segments', not an axis of this sweep"),
    (["payload_kg", "payload_kg"], "zip names an axis twice"),
    (["payload_kg", "uncertainty_scale"], "as many values each (payload_kg 3, "
                                          "uncertainty_scale 2)"),
])
def test_bad_zip_is_one_line(zipped, words):
    with pytest.raises(HdfrmsError, match="z.toml") as info:
        _sweep({"payload_kg": [0, 300, 600], "uncertainty_scale": [1, 2]}, zipped)
    assert words in str(info.value) and "\n" not in str(info.value)


def test_shipped_model_error_studies_expand_to_their_runs():
    single = load_sweep("model-error")
    runs = single.runs()
    assert single.count == len(runs) == 3 * 13  # 3 payloads x (exact + 6 errors x 2 ends)
    errors = [n for n in single.axis_names if n.startswith("plant_errors.")]
    assert len(errors) == 6 and single.zipped == tuple(errors)
    for run in runs:
        s = run.scenario
        assert (s.fidelity, s.preset, s.duration_s) == ("physical", "feasible", 10.0)
        off = {p: f for p, f in s.plant_errors if f != 1.0}
        assert len(off) <= 1  # each error alone
    ends = sorted({(p, f) for r in runs for p, f in r.scenario.plant_errors if f != 1.0})
    assert ends == sorted([
        ("*.discharge_coefficient", 0.8), ("*.discharge_coefficient", 1.2),
        ("fluid.bulk_modulus_pa", 0.5), ("fluid.bulk_modulus_pa", 1.5),
        ("*.*friction_n*", 0.5), ("*.*friction_n*", 2.0),
        ("*.leakage_coeff_m3_pa_s", 0.0), ("*.leakage_coeff_m3_pa_s", 10.0),
        ("*.spool_bandwidth_hz", 0.5), ("*.spool_bandwidth_hz", 2.0),
        ("fluid.supply_pa", 0.9), ("fluid.supply_pa", 1.1)])
    assert sorted({r.values["scenario"] for r in runs}) == [
        "nominal-0kg", "nominal-300kg", "nominal-600kg"]
    drawn = load_sweep("model-error-random")
    plants = drawn.runs()
    assert drawn.count == len(plants) == 50
    for run in plants:
        factors = dict(run.scenario.plant_errors)
        assert len(factors) == 8  # every error at once, each valve's flow gain on its own
        assert all(0.8 <= factors[f"{a}.discharge_coefficient"] <= 1.2
                   for a in ("motor", "cylinder2", "cylinder3"))
        assert 0.5 <= factors["*.spool_bandwidth_hz"] <= 2.0
        assert 0 <= run.scenario.payload.initial_kg <= 600
    assert len({r.values["plant_errors.fluid.supply_pa"] for r in plants}) == 50


def test_model_error_study_reads_rows_and_sizes_errors(tmp_path):
    from hdfrms_mj.tools.model_error_study import load_rows, random_text, single_table, size

    assert size("*.discharge_coefficient", 0.8) == pytest.approx(1.0)
    assert size("cylinder2.discharge_coefficient", 1.1) == pytest.approx(0.5)
    assert size("*.spool_bandwidth_hz", 0.5) == pytest.approx(1.0)
    assert size("*.leakage_coeff_m3_pa_s", 0.0) == pytest.approx(1.0)
    assert size("fluid.supply_pa", 1.0) == 0.0
    (tmp_path / "runs").mkdir()
    metrics = {"rmse_steady": [1e-4, 3e-3, 1e-4], "pressure_limited_fraction": [0, 0, 0],
               "clipped_fraction": [0, 0.002, 0],
               "servo_flow_gain": {"estimate_end": [0.81, 0.8, 0.79], "true": [0.8] * 3}}
    row = {"run_id": 1, "status": "ok", "metrics": metrics,
           "values": {"scenario": "nominal-0kg", "plant_errors.*.discharge_coefficient": 0.8,
                      "plant_errors.fluid.supply_pa": 1.0}}
    (tmp_path / "runs" / "run-000001.json").write_text(json.dumps(row))
    rows = load_rows(tmp_path)
    assert rows[0]["worst"] == 3e-3 and not rows[0]["ok"]  # RMS above 2e-3 rad
    table = single_table(rows)
    assert "| nominal-0kg | flow gain x0.8 | 1.0e-04 / 3.0e-03 / 1.0e-04 |" in table
    assert "0.81 (0.80)" in table and "0 / 1 within" in table
    assert "| 1 (worst) | 0 | flow gain x0.8 | 1.00 |" in random_text(rows)
