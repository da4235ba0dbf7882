"""The system FMUs' win64 DLLs under Wine against their linux64 binaries, as tests/test_win64.py does
for the plant: the reference trajectory (dist/StewartReference.fmu) and the controller
(dist/StewartController.fmu).

One C host, tests/c/cs_host.c, compiled with gcc (dlopen) and with x86_64-w64-mingw32-gcc
(LoadLibrary, run by Debian's wine64, headless), runs the same case on both binaries of an FMU:
runs chosen by parameters, N Co-Simulation steps with the inputs of each step set before it and the
outputs after it; at step N/2 the FMU state is got, the run finished, the state set back and the
second half replayed.

The reference: every trajectory it offers (the default scenario's heave + roll, a step, a faded
sine on a rotation axis at half amplitude, the demo table resources/table1.csv read from the FMU's
resources with linear and with monotone cubic interpolation), 3000 steps of 2 ms (6 s: past the
table's last row at 4.5 s); a table that is not in the resources (table.index = 7) must be refused
at initialisation on both. The controller: 3000 samples of 1 ms with a moving reference (heave
20 mm and roll 2 deg at 0.7 Hz, its rate) and measured legs that follow it with a lag and fixed-
seed noise, one sample with a leg at 0 m (implausible: that valve closed, a warning) and 200 ms
where a leg lags by 50 mm (the voltage saturates); the default gains and a stiffer set.

Asserted, for both FMUs:
- the same statuses on both platforms, in the same order;
- every output finite on both, and the two platforms within 1e-9 of each output's scale
  (test_win64.py's bound: 1e7 times a last-bit difference, far below anything physical);
- on each platform the replay after the rollback repeats the second half bit for bit;
- each DLL exports the fmi2* functions alone, imports Windows system DLLs only and is stripped.
Then, where the two platforms' C libraries can differ: unlike the plant, which links musl's libm
on both platforms (docs/model.md, tests/test_win64.py), these two FMUs link each platform's own
libm, and glibc's and MinGW-w64's sin/cos differ in the last bit:
- the reference's step and table runs bit for bit (no libm call on their path, and the table's
  numbers parsed by strtod to the same doubles by glibc and by the MinGW-w64 runtime); its
  trigonometric runs (the default scenario, the sine) within 4 eps of each output's scale
  (measured 2.7e-16 and 2.8e-16, about one ulp of the scale): each output is a sin or cos times
  constants plus a sum, two faithfully rounded results (< 1 ulp each) differ by < 2 ulp, and the
  two or three roundings after them add at most one ulp each of the scale;
- the controller (the plant's inverse kinematics, eqs. 15-16, with sin/cos of the reference's
  angles, then the PID) within the 1e-9 above, not bit for bit: measured (printed) bit for bit on
  this case, but a last-bit difference of sin/cos, as the reference's, would move its leg
  references d_ref by ulps and the voltages by that times the PID's gains (Kd/Tf = 4e4 V/m on the
  rate path: 1e-16 m becomes ~4e-12 V, 4e-13 of u_max), well inside the bound.

Skips (with the reason) only where MinGW-w64 or Wine is not installed and CI is not "true"; ./run.sh
installs both.
"""
import math
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from win64_common import (FMI_ERROR, FMI_OK, MINGW_CC, RTOL, SYSTEM_DLLS, compile_hosts, dll_tables, hexd, max_rel,
                          require_tools, run_native, run_wine, series, write_cases)

ROOT = Path(__file__).resolve().parents[1]
DIST = ROOT / "dist"

# the reference: (reals, ints) by name per run; the last one names a table the FMU does not have
REF_N, REF_H = 3000, 2e-3
REF_RUNS = [
    ({}, {}),
    ({"step.time": 0.1, "step.size": 0.01}, {"trajectory": 2, "step.axis": 3}),
    ({"amplitude": 0.5, "sine.amplitude": 0.05, "sine.frequency": 1.3, "sine.fade": 0.2},
     {"trajectory": 3, "sine.axis": 4}),
    ({}, {"trajectory": 4, "table.index": 1, "table.interpolation": 1}),
    ({}, {"trajectory": 4, "table.index": 1, "table.interpolation": 2}),
    ({}, {"trajectory": 4, "table.index": 7, "table.interpolation": 1}),
]
REF_TRIG = {0, 2}           # the runs that call sin and cos (the platform's libm)
TRIG_BOUND = 4 * np.finfo(float).eps

CTRL_N, CTRL_H = 3000, 1e-3
CTRL_RUNS = [({}, {}), ({"Kp": 50.0, "Ki": 5.0, "Kd": 20.0}, {})]


def controller_inputs(md):
    """The controller's inputs at each sample (columns in the order of md's inputs)."""
    byname = {v.name: v for v in md.modelVariables}
    pose0 = np.array([float(byname[f"ref.{a}"].start) for a in ("x", "y", "z", "alpha", "beta", "gamma")])
    d0 = np.array([float(byname[f"d_meas[{i}]"].start) for i in range(1, 7)])
    t = CTRL_H * np.arange(CTRL_N)
    w = 2 * math.pi * 0.7
    off = np.zeros((CTRL_N, 6))
    rate = np.zeros((CTRL_N, 6))
    off[:, 2], rate[:, 2] = 0.02 * np.sin(w * t), 0.02 * w * np.cos(w * t)
    off[:, 3], rate[:, 3] = math.radians(2) * np.sin(w * t), math.radians(2) * w * np.cos(w * t)
    rng = np.random.default_rng(20261222)
    # measured legs: home plus a lagged share of the heave, noise of 0.1 mm
    d = d0 + 0.9 * 0.02 * np.sin(w * (t - 0.02))[:, None] + 1e-4 * rng.standard_normal((CTRL_N, 6))
    d[700, 2] = 0.0                      # an implausible measurement: that valve closed, warned
    d[1500:1700, 4] -= 0.05              # a leg 50 mm behind: its voltage saturates
    cols = {**{f"ref.{a}": pose0[k] + off[:, k] for k, a in enumerate(("x", "y", "z", "alpha", "beta", "gamma"))},
            **{f"ref_dot.{a}": rate[:, k] for k, a in enumerate(("x", "y", "z", "alpha", "beta", "gamma"))},
            **{f"d_meas[{i}]": d[:, i - 1] for i in range(1, 7)}}
    names = [v.name for v in md.modelVariables if v.causality == "input"]
    return names, np.column_stack([cols[n] for n in names])


@pytest.fixture(scope="module")
def hosts(tmp_path_factory):
    wine = require_tools("the system FMUs' win64 test", fail_in_ci=True)
    d = tmp_path_factory.mktemp("cs_host")
    compile_hosts(d, ("gcc", "cs_host.c", "cs_host"), (MINGW_CC, "cs_host.c", "cs_host.exe"))
    return {"dir": d, "wine": wine}


def run_both(hosts, tmp_path_factory, fmu: Path, model_id: str, runs, n, h, inputs=None):
    """The case of `runs` on both binaries of fmu: {"linux", "win", "outputs"}."""
    if not fmu.exists():
        pytest.fail(f"{fmu} missing: build_fmu.py builds it (tools/build_system.py)")
    d = tmp_path_factory.mktemp(model_id)
    with zipfile.ZipFile(fmu) as z:
        z.extractall(d / "fmu")
    dll = d / "fmu" / "binaries" / "win64" / f"{model_id}.dll"
    assert dll.exists(), f"{fmu.name} has no binaries/win64 although MinGW-w64 is installed: rebuild it"
    md = read_model_description(str(d / "fmu"))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    in_names, u = inputs(md) if inputs else ([], np.zeros((n, 0)))
    lines = [f"guid {md.guid}", "resource RESOURCE", f"outputs {len(outputs)} " + " ".join(str(vr[x]) for x in outputs),
             f"inputs {len(in_names)} " + " ".join(str(vr[x]) for x in in_names),
             f"steps {n} h {hexd(h)} mid {n // 2}"]
    lines += [" ".join(hexd(x) for x in row) for row in u if len(row)]
    lines.append(f"runs {len(runs)}")
    for reals, ints in runs:
        lines.append(f"reals {len(reals)} " + " ".join(f"{vr[k]} {hexd(v)}" for k, v in reals.items()))
        lines.append(f"ints {len(ints)} " + " ".join(f"{vr[k]} {v}" for k, v in ints.items()))
    res = d / "fmu" / "resources"
    res.mkdir(exist_ok=True)
    write_cases(d, lines, res)
    lin = run_native(hosts["dir"] / "cs_host", d / "fmu" / "binaries" / "linux64" / f"{model_id}.so",
                     d / "case_linux.txt")
    win = run_wine(hosts["wine"], hosts["dir"] / "cs_host.exe", dll, d / "case_win.txt")
    return {"linux": lin, "win": win, "outputs": outputs, "n": n, "dll": dll}


@pytest.fixture(scope="module")
def reference(hosts, tmp_path_factory):
    return run_both(hosts, tmp_path_factory, DIST / "StewartReference.fmu", "StewartReference", REF_RUNS,
                    REF_N, REF_H)


@pytest.fixture(scope="module")
def controller(hosts, tmp_path_factory):
    return run_both(hosts, tmp_path_factory, DIST / "StewartController.fmu", "StewartController", CTRL_RUNS,
                    CTRL_N, CTRL_H, inputs=controller_inputs)


def statuses_agree(r, n_runs, refused=()):
    lin, win = r["linux"]["status"], r["win"]["status"]
    assert lin == win
    st = dict(lin)
    assert [st[f"made{k}"] for k in range(n_runs)] == [1 if k in refused else 0 for k in range(n_runs)]
    assert [st[f"init{k}"] for k in range(n_runs)] == [FMI_ERROR if k in refused else FMI_OK for k in range(n_runs)]
    for k in range(n_runs):
        if k in refused:
            assert f"steps{k}" not in st
            continue
        # steps<k> twice: the first half, then the second
        assert [v for x, v in lin if x == f"steps{k}"] == [FMI_OK, FMI_OK], k
        assert st[f"replay{k}"] == st[f"rollback{k}"] == FMI_OK, k


def platforms(r, k):
    """The outputs of run k on both platforms, after the checks every comparison shares; returns
    (linux, win, largest difference over each output's scale)."""
    k_lin, a = series(r["linux"], f"y{k}")
    k_win, b = series(r["win"], f"y{k}")
    assert list(k_lin) == list(k_win) == list(range(r["n"]))
    assert np.all(np.isfinite(a)) and np.all(np.isfinite(b))
    assert np.ptp(a, axis=0).max() > 0, "the outputs did not move"
    worst = max_rel(a, b)
    print(f"run {k}: largest |linux64 - win64| / scale = {worst:.3g}")
    assert worst <= RTOL, (k, worst)
    return a, b, worst


def rollbacks_repeat(r, n_runs, refused=()):
    for platform in ("linux", "win"):
        for k in range(n_runs):
            if k in refused:
                continue
            _, y = series(r[platform], f"y{k}")
            kk, z = series(r[platform], f"z{k}")
            assert list(kk) == list(range(r["n"] // 2, r["n"]))
            assert np.array_equal(z, y[r["n"] // 2:]), (platform, k)


def test_reference_statuses_and_rollbacks(reference):
    statuses_agree(reference, len(REF_RUNS), refused={len(REF_RUNS) - 1})
    rollbacks_repeat(reference, len(REF_RUNS), refused={len(REF_RUNS) - 1})


@pytest.mark.parametrize("k", range(len(REF_RUNS) - 1))
def test_reference_win64_equals_linux64(reference, k):
    a, b, worst = platforms(reference, k)
    if k in REF_TRIG:
        assert worst <= TRIG_BOUND, (k, worst)
    else:
        assert np.array_equal(a, b), (k, worst, "within 1e-9 but not bit-identical without a libm call")


def test_controller_statuses_and_rollbacks(controller):
    statuses_agree(controller, len(CTRL_RUNS))
    rollbacks_repeat(controller, len(CTRL_RUNS))
    # the implausible measurement and the saturation are logged, alike on both platforms
    logged = [int(controller[p]["misc"]["logged"]) for p in ("linux", "win")]
    assert logged[0] == logged[1] >= 2, logged


@pytest.mark.parametrize("k", range(len(CTRL_RUNS)))
def test_controller_win64_equals_linux64(controller, k):
    a, b, worst = platforms(controller, k)
    u = [j for j, n in enumerate(controller["outputs"]) if n.startswith("u[")]
    assert np.max(np.abs(a[:, u])) == pytest.approx(10.0)       # the lagging leg saturated its valve


@pytest.mark.parametrize("fmu", ["reference", "controller"])
def test_dll_exports_only_fmi2_and_imports_only_system_dlls(request, fmu):
    """As the plant's (test_win64.py): the export table holds the fmi2* functions alone, the import
    table Windows system DLLs only (no MinGW runtime DLL), and the DLL carries no symbol table
    (stripped, fmi/fmu.cmake)."""
    import subprocess
    dll = request.getfixturevalue(fmu)["dll"]
    exports, imports, _ = dll_tables(dll)
    assert len(exports) >= 40 and "fmi2DoStep" in exports
    assert [e for e in exports if not e.startswith("fmi2")] == []
    assert imports and set(imports) <= SYSTEM_DLLS, imports
    syms = subprocess.run(["x86_64-w64-mingw32-objdump", "-t", str(dll)], capture_output=True, text=True).stdout
    assert "[  0]" not in syms, "the DLL has a symbol table: not stripped"


# --------------------------------------------------------------------------- the container FMU
CONT_N, CONT_H = 1000, 1e-3


@pytest.fixture(scope="module")
def container(hosts, tmp_path_factory):
    """dist/StewartClosedLoop.fmu, its runtime for win64 built from fmu-manipulation-toolbox's
    sources with our fixes (tools/build_container_runtime.py, issue 27) like the linux64 one: 1 s of
    the closed loop (the reference inside, the wrench 0) on both runtimes and their embedded FMUs'
    binaries. The container cannot get and set its state (canGetAndSetFMUstate false), so the
    rollback half of cs_host's case is refused, alike on both."""
    return run_both(hosts, tmp_path_factory, DIST / "StewartClosedLoop.fmu", "StewartClosedLoop", [({}, {})],
                    CONT_N, CONT_H)


def test_container_win64_equals_linux64(container):
    """The win64 container (its runtime, the embedded plant, controller and reference DLLs) under
    Wine runs the closed loop as linux64 does: the same statuses, every output within test_win64.py's
    1e-9 of its scale (the plant is bit for bit across platforms; the reference's and controller's
    sin/cos may differ in the last bit, which the closed loop carries on: measured 7.3e-11, printed), and
    it logs nothing in a normal run but the three refused state calls (fmi2GetFMUstate,
    fmi2SetFMUstate, fmi2FreeFMUstate: "not implemented", fmi2Error), alike on both (before issue 27
    the prebuilt win64 runtime also logged its set-up as two warnings and an error)."""
    lin, win = container["linux"]["status"], container["win"]["status"]
    assert lin == win
    st = dict(lin)
    assert st["made0"] == 0 and st["init0"] == FMI_OK
    assert [v for x, v in lin if x == "steps0"][0] == FMI_OK          # the first half of the run
    k_lin, a = series(container["linux"], "y0")
    k_win, b = series(container["win"], "y0")
    assert list(k_lin) == list(k_win) and len(k_lin) >= CONT_N // 2
    assert np.all(np.isfinite(a)) and np.ptp(a, axis=0).max() > 0
    worst = max_rel(a, b)
    print(f"container: largest |linux64 - win64| / scale = {worst:.3g}")
    assert worst <= RTOL
    logged = [int(container[p]["misc"]["logged"]) for p in ("linux", "win")]
    assert st["rollback0"] == FMI_ERROR and logged[0] == logged[1] == 3, (lin, logged)


def test_container_dll_is_ours(container):
    """The container's win64 runtime is the one built from the sources with our fixes (its
    version string says so), imports Windows system DLLs only (imagehlp.dll is one) and no MinGW
    runtime DLL."""
    dll = container["dll"]
    exports, imports, _ = dll_tables(dll)
    assert "fmi2DoStep" in exports
    assert imports and set(imports) <= SYSTEM_DLLS | {"imagehlp.dll"}, imports
    assert b"V2.0+StewartPneumatic" in dll.read_bytes()
