"""The packaged FMU: validation by two independent checkers, the interface the issue fixes, the
exported symbols, and a rebuild from its sources/ (what an importer on another platform does)."""
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from harness import state_names

STATE_ORDER = [f"leg[{i}].{q}" for i in range(1, 7) for q in ("p_d", "x_pos", "x_pos_dot", "d", "d_dot")]
INPUTS = [f"u[{i}]" for i in range(1, 7)] + [f"F_ext[{k}]" for k in (1, 2, 3)] + [f"M_ext[{k}]" for k in (1, 2, 3)]


def test_fmpy_validation_is_clean(fmu_path):
    assert validate_fmu(str(fmu_path)) == []


def test_fmutool_check_passes(fmu_path):
    exe = Path(sys.executable).parent / "fmutool"
    r = subprocess.run([str(exe), "-input", str(fmu_path), "-check"], capture_output=True, text=True)
    out = r.stdout + r.stderr
    assert r.returncode == 0, out
    assert "compliant with FMI-2.0" in out, out
    assert "No semantic error" in out, out
    assert "ERROR" not in out.upper().replace("NO SEMANTIC ERROR", ""), out


def test_states_and_inputs_are_exactly_the_design(fmu_path):
    md = read_model_description(str(fmu_path))
    assert md.numberOfContinuousStates == 30
    assert state_names(md) == STATE_ORDER
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    assert inputs == INPUTS
    units = {u.name for u in md.unitDefinitions}
    for v in md.modelVariables:
        if v.type == "Real":
            assert v.unit in units, f"{v.name} has no defined unit"
        assert v.description, f"{v.name} has no description"
    # every state has a nominal (the solvers' absolute tolerances scale with it)
    for name in STATE_ORDER:
        var = next(v for v in md.modelVariables if v.name == name)
        assert var.nominal is not None and float(var.nominal) > 0


def test_fmu_archive_layout(fmu_path):
    names = set(zipfile.ZipFile(fmu_path).namelist())
    for n in ["modelDescription.xml", "binaries/linux64/StewartPneumatic.so", "sources/fmi2_glue.c",
              "sources/physics.c", "sources/model_vars.h", "documentation/index.html"]:
        assert n in names


def test_only_fmi2_symbols_are_exported(fmu_path, tmp_path):
    with zipfile.ZipFile(fmu_path) as z:
        z.extract("binaries/linux64/StewartPneumatic.so", tmp_path)
    so = tmp_path / "binaries/linux64/StewartPneumatic.so"
    out = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True, check=True).stdout
    syms = [line.split()[-1] for line in out.splitlines() if line.strip()]
    assert syms, "no exported symbols"
    assert [s for s in syms if not s.startswith("fmi2")] == []
    assert "fmi2GetDerivatives" in syms and "fmi2Instantiate" in syms


SUNDIALS_STATIC = " ".join(f"/usr/lib/x86_64-linux-gnu/lib{n}.a" for n in
                           ("sundials_arkode", "sundials_cvode", "sundials_nvecserial", "sundials_sunlinsoldense", "sundials_sunmatrixdense"))


@pytest.mark.parametrize("fmi_type", ["ModelExchange", "CoSimulation"])
def test_source_fmu_builds_with_fmpy_and_gives_the_same_results(fmu_path, tmp_path, fmi_type):
    """fmpy.build.build_platform_binary compiles sources/ (with SUNDIALS' CVODE from the system,
    as the documentation says: Co-Simulation embeds it); the rebuilt binary must simulate
    like the shipped one (same code, same compiler: agreement to 1e-9 relative allows for
    different optimisation flags, far below any physical difference)."""
    from fmpy import extract
    from fmpy.build import build_platform_binary

    d = tmp_path / "unzipped"
    extract(str(fmu_path), str(d))
    (d / "binaries" / "linux64" / "StewartPneumatic.so").unlink()
    build_platform_binary(str(d), cmake_options={"CMAKE_C_STANDARD_LIBRARIES:STRING": SUNDIALS_STATIC + " -lm"})
    assert (d / "binaries" / "linux64" / "StewartPneumatic.so").exists()
    rebuilt = tmp_path / "rebuilt.fmu"
    shutil.make_archive(str(rebuilt.with_suffix("")), "zip", d)
    rebuilt.with_suffix(".zip").rename(rebuilt)
    sig = np.array([(0.0, 2.0), (0.3, 2.0)], dtype=[("time", float), ("u[1]", float)])
    kw = dict(fmi_type=fmi_type, stop_time=0.3, output_interval=0.01, relative_tolerance=1e-8, input=sig,
              output=["pose.z", "leg[1].d"])
    a = simulate_fmu(str(fmu_path), **kw)
    b = simulate_fmu(str(rebuilt), **kw)
    assert np.allclose(a["leg[1].d"], b["leg[1].d"], rtol=1e-9, atol=0)
