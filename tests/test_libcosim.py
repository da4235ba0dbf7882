"""Our FMUs and the SSP in a second master: libcosim 0.11.2 (Open Simulation Platform), through
libcosimpy 0.0.6 and stewartpneumatic/cosim.py.

Why the bounds:
* the plant alone: the same FMU, the same 1 ms steps, the same held inputs and the same solver
  tolerance (libcosim calls fmi2SetupExperiment with toleranceDefined = false, so the plant keeps
  cs.rtol = cs.atol = 1e-6, its start values; fmpy's simulate_fmu passes the FMU's DefaultExperiment
  tolerance, 1e-6, which the plant copies into both). What is left is the rounding of the
  communication points: libcosim's time is integer nanoseconds, t_k = (k * 10^6 ns) / 10^9 and
  h_k = t_k+1 - t_k, fmpy's is t_k = k * 0.001 and h_k = t_k+1 - t_k. The plant integrates to t_k + h_k, so
  the two runs differ by the effect of 1-ulp changes of the step ends on its adaptive integrator:
  measured 2e-12 m over 2 s, bound 1e-8 m. (Mimicking either time grid in a hand-written fmpy
  loop reproduces that master bit for bit, checked when this test was written.)
* the container: it steps its embedded FMUs on its own clock, so the host's time rounding does
  not reach the plant: equal bit for bit.
* the SSP (closed loop): the plant sees libcosim's time grid, and in closed loop its effect is
  bounded like tests/test_system.py's three masters: 2 E, E the plant integrator's global error
  at its 1e-6 tolerance (measured here: the same run at cs.rtol = cs.atol = 1e-9).
"""
import os
import re
import resource
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
from stewartpneumatic import cosim  # noqa: E402
from stewartpneumatic import system as S  # noqa: E402

pytestmark = pytest.mark.skipif(bool(cosim.available()),
                                reason=f"libcosimpy (requirements.txt) cannot be used here: {cosim.available()}")

H = 1e-3
POSE = [f"pose.{n}" for n in S.POSE]
LEGS = [f"leg[{i}].d" for i in range(1, 7)]
US = [f"u[{i}]" for i in range(1, 7)]
ENUM_WARNING = "FMI 2.0 Enumeration variable type not supported, variable with name cs.method will be ignored"


def messages(log, levels=("warning", "error", "fatal")):
    """The log's lines at these levels, without the timestamp and thread id."""
    out = []
    for line in log:
        m = re.match(r"^\[[^\]]*\] \[[^\]]*\] \[(\w+)\]\s+(.*)$", line)
        if m and m.group(1) in levels:
            out.append((m.group(1), m.group(2)))
    return out


@pytest.fixture(scope="session")
def system_built(fmu_path):
    if not (S.CONTROLLER_FMU.exists() and S.SSP.exists() and S.CONTAINER_FMU.exists()):
        subprocess.run([sys.executable, str(ROOT / "tools" / "build_system.py")], check=True)
    return True


def test_libcosim_version():
    assert cosim.version() == (0, 11, 2)


# --------------------------------------------------------------------------- the plant alone
def held_sine(stop):
    """tools/run_fmusim.py's input (2 V sin(2 pi t + i) from 0.1 s, held on the 1 ms grid): fmpy's
    table (a repeated time at every t_k) and the same values per step for libcosim."""
    import run_fmusim
    times, values = run_fmusim.input_table(6, stop, H)
    table = np.array([(t, *v) for t, v in zip(times, values)],
                     dtype=[("time", np.float64)] + [(u, np.float64) for u in US])
    per_step = {u: np.concatenate([values[:1, i], values[2::2, i]]) for i, u in enumerate(US)}
    return table, per_step


def test_plant_alone_equals_fmpy_simulate_fmu(fmu_path):
    from fmpy import simulate_fmu
    T = 2.0
    n = int(round(T / H))
    table, per_step = held_sine(T)
    with cosim.capture_log() as log:
        lc = cosim.run_fmu(fmu_path, n, inputs=per_step, outputs=POSE + LEGS, instance="plant")
    fm = simulate_fmu(str(fmu_path), stop_time=T, step_size=H, output_interval=H, input=table,
                      output=POSE + LEGS, fmi_type="CoSimulation")
    np.testing.assert_array_equal(lc["time"], fm["time"])
    for u in US:  # libcosim's table: the value held on [t_k, t_k+1), as fmpy applies it after the event
        assert np.array_equal(lc[u][:-1], np.interp(lc["time"][:-1] + H / 2, table["time"], table[u]))
    assert np.ptp(lc["pose.z"]) > 1e-3  # the platform moves
    d = S.max_difference(lc, fm, POSE + LEGS)
    assert d < 1e-8, d
    # what libcosim logged at warning level and above: only that it drops the Enumeration cs.method
    assert messages(log) == [("warning", ENUM_WARNING)], list(log)


def test_no_tolerance_reaches_the_plant_and_cs_method_cannot_be_set(fmu_path):
    """libcosim passes no tolerance: the plant's solver keeps cs.rtol = cs.atol = 1e-6, and
    setting them (what fmpy's relative_tolerance does through fmi2SetupExperiment) changes the
    run; cs.method, an Enumeration, does not exist for libcosim."""
    from fmpy import simulate_fmu
    T = 1.0
    n = int(round(T / H))
    table, per_step = held_sine(T)
    out = ["cs.rtol", "cs.atol"] + LEGS
    default = cosim.run_fmu(fmu_path, n, inputs=per_step, outputs=out)
    assert default["cs.rtol"][0] == default["cs.atol"][0] == 1e-6
    loose = cosim.run_fmu(fmu_path, n, inputs=per_step, outputs=out, parameters={"cs.rtol": 1e-4, "cs.atol": 1e-4})
    assert loose["cs.rtol"][-1] == 1e-4
    assert S.max_difference(default, loose, LEGS) > 1e-7  # the tolerance matters at this scale
    fm = simulate_fmu(str(fmu_path), stop_time=T, step_size=H, output_interval=H, input=table, output=LEGS,
                      fmi_type="CoSimulation", relative_tolerance=1e-4)
    assert S.max_difference(loose, fm, LEGS) < 1e-8
    with pytest.raises(KeyError, match="cs.method"):
        cosim.run_fmu(fmu_path, 1, parameters={"cs.method": 4})


def test_the_integrator_is_chosen_from_libcosim_by_cs_method_number(fmu_path):
    """cs.methodNumber, the Integer view of cs.method (libcosim ignores the Enumeration): 4 (bdf)
    set from libcosim gives fmpy's run with cs.method = bdf (the same method on the same steps: 1e-8
    m as the plant-alone test), and a run that differs from the default method's (auto) by more
    than the solvers' tolerance-level difference (> 1e-9 m measured ~1e-7)."""
    from fmpy import simulate_fmu
    T = 1.0
    n = int(round(T / H))
    table, per_step = held_sine(T)
    bdf = cosim.run_fmu(fmu_path, n, inputs=per_step, outputs=LEGS, parameters={"cs.methodNumber": 4})
    auto = cosim.run_fmu(fmu_path, n, inputs=per_step, outputs=LEGS)
    fm = simulate_fmu(str(fmu_path), stop_time=T, step_size=H, output_interval=H, input=table, output=LEGS,
                      fmi_type="CoSimulation", start_values={"cs.method": 4})
    assert S.max_difference(bdf, fm, LEGS) < 1e-8
    assert S.max_difference(bdf, auto, LEGS) > 1e-9


def test_fmu_messages_come_through_libcosims_log(system_built):
    """The FMUs' logger calls reach libcosim's log (status ok at trace level, warnings as warnings):
    the controller fed an implausible measurement (d_meas = 0) warns and closes its valves."""
    names = [f"d_meas[{i}]" for i in range(1, 7)]
    with cosim.capture_log("trace") as log:
        r = cosim.run_fmu(S.CONTROLLER_FMU, 3, inputs={n: (lambda t: 0.0) for n in names},
                          outputs=US, instance="controller")
    assert all(np.all(r[u] == 0.0) for u in US)
    w = [m for lvl, m in messages(log, ("warning",)) if "not a plausible leg length" in m]
    assert len(w) == 6 and w[0].startswith("[FMI status=warning, category="), w
    # and libcosim's call sequence: fmi2SetupExperiment, then initialization mode (FMI Library's trace)
    calls = [line.split("Calling ")[1] for line in log if "[FMI Library: FMICAPI] Calling" in line]
    assert calls[:3] == ["fmi2SetupExperiment", "fmi2EnterInitializationMode", "fmi2ExitInitializationMode"], calls


# --------------------------------------------------------------------------- the container FMU
def test_container_in_libcosim_equals_fmpy(system_built):
    """The closed loop as one FMU (the reference inside, no input driven): bit for bit what fmpy
    gives; FMI Library parses its modelDescription without an error (no explicit 'time' variable,
    tools/build_system.py). Nothing is left in the log: the container runtime's own set-up
    (fmu-manipulation-toolbox 2.0's, built by tools/build_container_runtime.py) comes as debug
    messages, which libcosim does not ask for (it reported two warnings and an error before
    issue 27)."""
    T = 1.0
    n = int(round(T / H))
    with cosim.capture_log() as log:
        lc = cosim.run_fmu(S.CONTAINER_FMU, n, outputs=S.OUTPUTS, instance="StewartClosedLoop")
    fm = S.container_loop(T)
    for c in ["time"] + S.OUTPUTS:
        np.testing.assert_array_equal(lc[c], fm[c], err_msg=c)
    assert not [m for _, m in messages(log) if "FMI2XML" in m], list(log)
    assert messages(log) == [], list(log)


# --------------------------------------------------------------------------- the SSP
@pytest.fixture(scope="module")
def closed_loop(system_built):
    """dist/StewartClosedLoop.ssp as built, loaded by libcosim as it is (SystemStructure.ssd; its
    step from the SSD's OSP annotation), 1 s of the default scenario, at the plant's default
    tolerance and at 1e-9 (for E); the container through fmpy."""
    T = 1.0
    n = int(round(T / H))
    extra = ["controller.Kp", "controller.d_meas[1]", "plant.leg[1].d", "controller.ref.z", "reference.ref.z"]
    outs = [("controller." if c.startswith("u[") else "plant.") + c for c in S.OUTPUTS]
    with cosim.capture_log() as log:
        lc = cosim.run_ssp(S.SSP, n, outputs=outs + extra, own_step_size=True)
    fine = cosim.run_ssp(S.SSP, n, outputs=outs, own_step_size=True,
                         parameters={"plant.cs.rtol": 1e-9, "plant.cs.atol": 1e-9})
    # the master-independent column names of stewartpneumatic.system (S.max_difference indexes them)
    rename = lambda r: {c: r[o] for c, o in zip(S.OUTPUTS, outs)} | {"time": r["time"]}  # noqa: E731
    return {"libcosim": rename(lc), "raw": lc, "fine": rename(fine), "container": S.container_loop(T), "log": log}


def test_ssp_as_built_runs_in_libcosim_and_matches_the_container(closed_loop):
    r = closed_loop
    E = S.max_difference(r["libcosim"], r["fine"], LEGS)
    E_u = S.max_difference(r["libcosim"], r["fine"], US)
    assert 0 < E < 1e-4
    np.testing.assert_array_equal(r["libcosim"]["time"], r["container"]["time"])
    assert S.max_difference(r["libcosim"], r["container"], LEGS) <= 2 * E
    assert S.max_difference(r["libcosim"], r["container"], US) <= 2 * E_u
    # the bound for the same discrete loop, 1e-8 m (measured 1.0e-10 m over this 1 s, 2.3e-9
    # m over 5 s: libcosim's integer-nanosecond time grid against fmpy's k*h, felt by the plant's
    # adaptive integrator), and the tracking error the same (its RMS to 1e-8 m as well)
    assert S.max_difference(r["libcosim"], r["container"], LEGS) <= 1e-8

    def rms_z(rec):
        m = rec["time"] >= 0.5
        return float(np.sqrt(np.mean((rec["pose.z"][m] - np.array([S.reference(t)[0][2] for t in rec["time"][m]])) ** 2)))
    assert abs(rms_z(r["libcosim"]) - rms_z(r["container"])) <= 1e-8
    # a clean start: no warning but libcosim's own about the Enumeration cs.method
    assert messages(r["log"]) == [("warning", ENUM_WARNING)], list(r["log"])


def test_libcosim_initializes_connected_inputs_from_their_sources(closed_loop):
    """In initialization mode libcosim copies every connection: the controller's first sample
    already sees the plant's leg lengths and the reference FMU's pose0; its Kp is the .ssv's."""
    lc = closed_loop["raw"]
    assert lc["controller.d_meas[1]"][0] == lc["plant.leg[1].d"][0] > 0.5
    assert lc["controller.ref.z"][0] == lc["reference.ref.z"][0] == 0.6
    assert lc["controller.Kp"][0] == 20.0


def with_ssv_value(ssp, out, name, value):
    """A copy of the SSP with the parameter `name` of every .ssv set to value (Real or Integer)."""
    pat = re.compile(rb'(<ssv:Parameter name="' + re.escape(name.encode()) + rb'">\s*<ssv:(?:Real|Integer) value=")[^"]*(")')
    hits = 0
    with zipfile.ZipFile(ssp) as zin, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename.endswith(".ssv"):
                data, k = pat.subn(rb"\g<1>" + str(value).encode() + rb"\g<2>", data)
                hits += k
            zout.writestr(item, data)
    assert hits == 1, (name, hits)
    return out


@pytest.mark.parametrize("name,value,column", [("Kp", 7.5, "u[1]"), ("amplitude", 0.5, "pose.z"),
                                               ("m", 75.0, "pose.z")])
def test_parameters_in_the_ssp_travel_to_both_masters(system_built, tmp_path, name, value, column):
    """A parameter changed in the SSP's .ssv (the controller's Kp, the reference's amplitude, the
    plant's payload m) changes the result in libcosim and in fmpy's simulate_ssp alike (both read
    the SSP's component bindings: libcosim itself, fmpy through system.ssp_loop), and the two
    agree on the changed run as on the default one (2 E, E the plant integrator's error at 1e-6:
    the bound of test_ssp_as_built_runs_in_libcosim_and_matches_the_container, measured there
    below 1e-7 m; taken here as 1e-6 m / 1e-4 V with margin)."""
    T = 0.3
    n = int(round(T / H))
    ssp = with_ssv_value(S.SSP, tmp_path / "changed.ssp", name, value)
    col = ("controller." if column.startswith("u[") else "plant.") + column
    lc0 = cosim.run_ssp(S.SSP, n, outputs=[col], own_step_size=True)[col]
    lc1 = cosim.run_ssp(ssp, n, outputs=[col], own_step_size=True)[col]
    fm0 = S.ssp_loop(T)[column]
    fm1 = S.ssp_loop(T, ssp=ssp)[column]
    tol = 1e-4 if column.startswith("u[") else 1e-6
    assert np.max(np.abs(lc1 - lc0)) > 100 * tol and np.max(np.abs(fm1 - fm0)) > 100 * tol
    assert np.max(np.abs(lc1 - fm1)) <= tol and np.max(np.abs(lc0 - fm0)) <= tol


def test_fmpy_ssp_starts_clean(system_built, capfd):
    """fmpy's simulate_ssp starts every connector at 0: the controller's first sample sees every
    input 0 and closes the valves without a warning (controller_src/model_controller.c); nothing
    else is printed either."""
    r = S.ssp_loop(0.05)
    out = capfd.readouterr()
    assert "plausible" not in out.out + out.err and "clipped" not in out.out + out.err, out
    assert np.all(r["u[1]"][:2] == 0.0)


def test_crashes_are_refused_before_libcosim_sees_them(system_built, tmp_path):
    """libcosim 0.11.2 segfaults on an SSP without an osp:FixedStepAlgorithm annotation when no
    step size is given (a null algorithm), and aborts on an ssv:Enumeration parameter: run_ssp
    refuses both (ValueError) and otherwise always passes h itself."""
    # the SSP as built carries its step (tools/build_system.py): nothing to refuse
    assert cosim.ssp_problems(S.SSP, own_step_size=True) == [] and cosim.ssp_problems(S.SSP) == []
    # a copy without the annotation: refused by run_ssp; libcosimpy's own call, in a child process
    root, _, _ = cosim.libcosim_ssd(S.SSP)
    root.find("ssd:DefaultExperiment", cosim.SSD_NS).clear()
    d = tmp_path / "ssp"
    with zipfile.ZipFile(S.SSP) as z:
        z.extractall(d)
    (d / "SystemStructure.ssd").write_bytes(cosim.ssd_bytes(root))
    assert any("FixedStepAlgorithm" in p for p in cosim.ssp_problems(d, own_step_size=True))
    with pytest.raises(ValueError, match="FixedStepAlgorithm"):
        cosim.run_ssp(d, 1, own_step_size=True)
    code = ("import sys; from libcosimpy.CosimExecution import CosimExecution as E; "
            "E.from_ssp_file(sys.argv[1]); print('loaded')")
    no_core = lambda: resource.setrlimit(resource.RLIMIT_CORE, (0, 0))  # noqa: E731
    env = dict(os.environ, TMPDIR=str(tmp_path))  # where the dying libcosim leaves its unpacked FMUs
    crashed = subprocess.run([sys.executable, "-c", code, str(d)], capture_output=True, text=True,
                             preexec_fn=no_core, env=env)
    assert crashed.returncode == -11, (crashed.returncode, crashed.stdout, crashed.stderr)
    assert cosim.run_ssp(d, 2, outputs=["plant.pose.z"])["plant.pose.z"][-1] == 0.6  # given h: runs
    # an Enumeration parameter value
    ssd = (d / "SystemStructure.ssd").read_text()
    (d / "SystemStructure.ssd").write_text(ssd.replace(
        '<ssv:Parameter name="Kp"><ssv:Real value="20.0" /></ssv:Parameter>',
        '<ssv:Parameter name="Kp"><ssv:Enumeration value="x" /></ssv:Parameter>'))
    assert "Enumeration" in (d / "SystemStructure.ssd").read_text()
    with pytest.raises(ValueError, match="Enumeration"):
        cosim.run_ssp(d, 1)
