"""What the designer's models and the controllers may import (issue 13, items 3 and 7)."""

import ast
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DESIGN_AND_CONTROL = sorted((ROOT / "hdfrms_mj" / "design").glob("*.py")) + sorted(
    (ROOT / "controllers").glob("*.py"))


def test_design_and_controllers_import_neither_mujoco_nor_outputs_nor_the_runner():
    modules = [".".join(p.relative_to(ROOT).with_suffix("").parts) for p in DESIGN_AND_CONTROL]
    code = ("import json, sys\n" + "".join(f"import {m}\n" for m in modules)
            + "print(json.dumps(sorted(sys.modules)))\n")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, check=True).stdout
    loaded = json.loads(out)
    forbidden = ("hdfrms_mj.outputs", "hdfrms_mj.runs", "hdfrms_mj.tools", "hdfrms_mj.viewer",
                 "hdfrms_mj.suite")
    bad = [m for m in loaded if m.split(".")[0] in ("mujoco", "dm_control")
           or m.startswith(forbidden)]
    assert bad == []
    # design -> plant is allowed for the geometry (y, J), the link-3 layout, the exact beam
    # equations (which the plant's model needs for its damping) and the physical valve's laws
    # with their record (the physical servo inverts the plant's orifice law fed the designer's
    # numbers, issue 25 item 5) only
    plant = {m for m in loaded if m.startswith("hdfrms_mj.plant.")}
    assert plant <= {"hdfrms_mj.plant.geometry", "hdfrms_mj.plant.layout",
                     "hdfrms_mj.plant.beam", "hdfrms_mj.plant.hydraulics_physical",
                     "hdfrms_mj.plant.actuators"}
    assert "hdfrms_mj.design.actuator_model" in loaded and "controllers.composite" in loaded


def test_no_design_or_control_module_reads_the_plants_parameter_layout():
    """The plant's coef / fluid column indices (C_*, F_*) stay inside hdfrms_mj/plant."""
    offenders = []
    for path in DESIGN_AND_CONTROL + [ROOT / "hdfrms_mj" / "runs" / "amm_plant.py"]:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module == "hdfrms_mj.plant.actuators":
                # the records (ActuatorSet, Fluid) by name, never the packed column indices
                offenders += [f"{path.name}: {a.name}" for a in node.names
                              if a.name not in ("ActuatorSet", "Fluid")]
    assert offenders == []


def test_the_command_line_builds_its_arguments_without_the_simulation_stack():
    """`hdfrms --help` and every argument error answer at once: the CLI's module loads neither
    MuJoCo, dm_control, numba nor the suite (each command imports what it runs)."""
    code = ("import json, sys\nimport hdfrms_mj.cli as c\nc.build_parser()\n"
            "print(json.dumps(sorted(sys.modules)))\n")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, check=True).stdout
    heavy = ("mujoco", "dm_control", "numba", "scipy", "hdfrms_mj.suite")
    assert [m for m in json.loads(out) if m.startswith(heavy)] == []
