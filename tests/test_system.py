"""System-level co-simulation (issue 11): the controller FMU, the SSP and the container FMU.

The three-way agreement test derives its bound from the stepping: the three masters (the Python
loop of examples/default_scenario.py driving both FMUs, fmpy's simulate_ssp on the SSP, fmpy's
simulate_fmu on the container) use the same 1 ms communication step and the same ordering (both
FMUs step from the values at t_k; stewartpneumatic/system.py says why), and pass the values
unchanged (float64 copies). What is left differs between them only in the rounding of the
communication points (k*h vs. accumulated sums, <= 1e-15 s), which perturbs the plant's embedded
CVODE run at its tolerance: each master's trajectory is the exact trajectory of the Jacobi scheme
plus the plant integrator's global error E (its default cs.method, docs/model.md 13) at cs.rtol = cs.atol = 1e-6, so two masters differ by at most 2 E.
E is measured in the test as the difference between the Python loop at 1e-6 and at 1e-9. The
bound must also be tight enough to tell orderings apart: the zero-delay loop (the default
scenario's own controller, computing u_k from d(t_k) and applying it at once) must lie outside it.
"""
import math
import os
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "examples"))
sys.path.insert(0, str(ROOT / "tools"))
import build_system  # noqa: E402
import default_scenario as ds  # noqa: E402
from stewartpneumatic import system as S  # noqa: E402

DIST = ROOT / "dist"
CTRL = DIST / "StewartController.fmu"
SSP = DIST / "StewartClosedLoop.ssp"
CONTAINER = DIST / "StewartClosedLoop.fmu"
ERROR, WARNING = 3, 1
LEGS = [f"leg[{i}].d" for i in range(1, 7)]
US = [f"u[{i}]" for i in range(1, 7)]


@pytest.fixture(scope="session")
def system_built(fmu_path):
    if not (CTRL.exists() and SSP.exists() and CONTAINER.exists()):
        subprocess.run([sys.executable, str(ROOT / "tools" / "build_system.py")], check=True)
    return True


def starts(fmu):
    md = read_model_description(str(fmu), validate=False)
    return {v.name: v for v in md.modelVariables}


# --------------------------------------------------------------------------- conformity
@pytest.mark.parametrize("name", ["StewartController.fmu", "StewartClosedLoop.fmu"])
def test_fmpy_validate_fmu(system_built, name):
    assert validate_fmu(str(DIST / name)) == []


@pytest.mark.parametrize("name", ["StewartController.fmu", "StewartClosedLoop.fmu"])
def test_fmutool_check_passes(system_built, name):
    exe = Path(sys.executable).parent / "fmutool"
    r = subprocess.run([str(exe), "-input", str(DIST / name), "-check"], capture_output=True, text=True)
    out = r.stdout + r.stderr
    assert r.returncode == 0, out
    assert "compliant with FMI-2.0" in out and "No semantic error" in out, out


def test_controller_exports_only_fmi2(system_built, tmp_path):
    with zipfile.ZipFile(CTRL) as z:
        z.extract("binaries/linux64/StewartController.so", tmp_path)
    so = tmp_path / "binaries/linux64/StewartController.so"
    out = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True, check=True).stdout
    syms = [line.split()[-1] for line in out.splitlines() if line.strip()]
    assert "fmi2DoStep" in syms and "fmi2Instantiate" in syms
    assert [s for s in syms if not s.startswith("fmi2")] == []


def _controller_run(fmu_dir, version):
    """0.05 s of the controller (CS) with a 10 mm heave step in its reference and the legs at home:
    u[1..6] at every 1 ms sample (FMI 3.0: the array u)."""
    from fmpy import simulate_fmu
    c = starts(CTRL)
    sig = np.zeros(2, dtype=[("time", float), ("ref.z", float)])
    sig["time"] = [0.0, 0.05]
    sig["ref.z"] = float(c["ref.z"].start) + 0.01
    if version == "3.0":
        return simulate_fmu(str(fmu_dir), stop_time=0.05, output_interval=1e-3, input=sig, output=["u"])["u"]
    names = [f"u[{i}]" for i in range(1, 7)]
    r = simulate_fmu(str(fmu_dir), stop_time=0.05, output_interval=1e-3, input=sig, output=names)
    return np.column_stack([r[n] for n in names])


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_controller_sources_build_alone_and_give_the_same_results(system_built, tmp_path, version):
    """sources/ of both controller FMUs are self-contained: every <SourceFiles> entry (FMI 2.0) or
    buildDescription.xml entry (FMI 3.0) is there and every shipped .c is listed; the FMI 2.0
    sources compile with one plain gcc command (sources/ and the FMI headers the only include
    directories), the FMI 3.0 ones with fmpy.build.build_platform_binary; the rebuilt binary drives
    u as the shipped one does (bound 1e-9 of the scale, as the plant's sources tests: room for the
    optimisation level only; same compiler and C library). Until the chamber seam's headers were
    shipped (physics.h includes chamber_layout.h) neither compiled."""
    import fmpy
    from fmpy import extract
    fmu = CTRL if version == "2.0" else DIST / "fmi3" / "StewartController.fmu"
    d = tmp_path / "unzipped"
    extract(str(fmu), str(d))
    src = d / "sources"
    shipped_c = sorted(p.name for p in src.glob("*.c"))
    if version == "2.0":
        listed = [f.get("name") for f in ET.parse(d / "modelDescription.xml").getroot().findall(
            "CoSimulation/SourceFiles/File")]
        so = d / "binaries" / "linux64" / "StewartController.so"
    else:
        listed = [f.get("name") for f in ET.parse(src / "buildDescription.xml").getroot().iter("SourceFile")]
        so = d / "binaries" / "x86_64-linux" / "StewartController.so"
    assert sorted(listed) == shipped_c and "chamber_mean.c" in listed
    want = _controller_run(d, version)
    so.unlink()
    if version == "2.0":
        subprocess.run(["gcc", "-std=c99", "-O2", "-shared", "-fPIC", "-fvisibility=hidden", "-o", str(so),
                        *[str(src / f) for f in listed], f"-I{src}", f"-I{Path(fmpy.__file__).parent / 'c-code'}",
                        "-lm"], check=True)
    else:
        from fmpy.build import build_platform_binary
        build_platform_binary(str(d.resolve()))
    assert so.exists()
    got = _controller_run(d, version)
    scale = np.max(np.abs(want))
    assert scale > 0.1                      # the step moved the valves (Kp x 10 mm = 0.2 V)
    assert np.max(np.abs(got - want)) <= 1e-9 * scale


def test_controller_parameters_cannot_drift_from_the_plant_and_the_scenario(system_built, fmu_path):
    c, p = starts(CTRL), starts(fmu_path)
    for n in ("r_A", "r_B", "theta_A", "theta_B", "d_min", "d_max", "u_max"):
        assert float(c[n].start) == float(p[n].start), n
    for n, v in ds.asdict(ds.Gains()).items():
        assert float(c[n].start) == v, n
    assert float(c["Ts"].start) == ds.TS
    pose0 = np.array([float(p[f"pose0.{n}"].start) for n in S.POSE])
    for k, n in enumerate(S.POSE):
        assert float(c[f"ref.{n}"].start) == pose0[k]
    par = {n: float(p[n].start) for n in ("r_A", "r_B", "theta_A", "theta_B")}
    d0 = ds.ik(*ds.geometry(par), pose0)[0]
    for i in range(6):  # start of d_meas = the home leg length (to rounding of the two IKs)
        assert abs(float(c[f"d_meas[{i + 1}]"].start) - d0[i]) < 1e-15


def test_controller_c_test_clean_under_asan_ubsan(system_built):
    build = ROOT / "build" / "controller-asan"
    build_system.build_controller(build, sanitize=True)
    r = subprocess.run([str(build / "test_controller")], capture_output=True, text=True,
                       env=dict(os.environ, ASAN_OPTIONS="detect_leaks=1:abort_on_error=1",
                                UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"))
    assert r.returncode == 0, r.stdout + r.stderr
    assert re.search(r"^(\d{4,}) passed, 0 failed$", r.stdout, re.M), r.stdout
    assert "runtime error" not in r.stderr and "AddressSanitizer" not in r.stderr


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind not installed")
def test_controller_c_test_clean_under_valgrind(system_built):
    exe = ROOT / "build" / "controller" / "test_controller"
    if not exe.exists():
        build_system.build_controller(ROOT / "build" / "controller")
    r = subprocess.run(["valgrind", "--error-exitcode=99", "--leak-check=full",
                        "--errors-for-leak-kinds=definite,indirect", "-q", str(exe)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


# --------------------------------------------------------------------------- SSP
def test_ssd_validates_against_the_ssp_schema(system_built):
    with zipfile.ZipFile(SSP) as z:
        names = z.namelist()
        ssd = z.read("SystemStructure.ssd")
        ssvs = {c: z.read(f"resources/{c}.ssv") for c in ("reference", "controller", "plant")}
    assert {"resources/StewartController.fmu", "resources/StewartPneumatic.fmu",
            "resources/StewartReference.fmu"} <= set(names)
    assert build_system.validate_ssd(ssd) == []
    for ssv in ssvs.values():
        assert build_system.validate_ssd(ssv, "SystemStructureParameterValues.xsd") == []
    # the check can fail: a connection without its required endConnector is refused
    bad = ssd.replace(b' endConnector="u[1]"', b"", 1)
    assert bad != ssd and build_system.validate_ssd(bad) != []


def test_ssd_is_a_closed_system_named_from_the_model_descriptions(system_built):
    """Every connection joins two components (no system connector: libcosim 0.11.2 accepts no
    other, and nothing is left for a master to drive); the reference feeds every controller input
    but the measurements; each component binds its own .ssv; the OSP step annotation is 1 ms."""
    from fmpy.ssp.ssd import read_ssd
    ssd = read_ssd(str(SSP))
    conns = {(c.startElement, c.startConnector, c.endElement, c.endConnector) for c in ssd.system.connections}
    for i in range(1, 7):
        assert ("controller", f"u[{i}]", "plant", f"u[{i}]") in conns
        assert ("plant", f"leg[{i}].d", "controller", f"d_meas[{i}]") in conns
    for n in S.REF_INPUTS:
        assert ("reference", n, "controller", n) in conns
    assert len(conns) == 12 + len(S.REF_INPUTS)
    assert all(c.startElement and c.endElement for c in ssd.system.connections)
    assert ssd.system.connectors == []
    bound = {e.name: [prm.name for b in e.parameterBindings for ps in b.parameterValues for prm in ps.parameters]
             for e in ssd.system.elements}
    assert bound == {c: list(build_system.SSV_PARAMS[c]) for c in ("reference", "controller", "plant")}
    with zipfile.ZipFile(SSP) as z:
        text = z.read("SystemStructure.ssd").decode()
    assert '<osp:FixedStepAlgorithm baseStepSize="0.001"/>' in text


def test_container_interface(system_built):
    """The container holds the closed loop (reference inside): its inputs are the plant's wrench
    alone, its outputs the recorded ones; no explicit 'time' variable (FMI Library rejects
    fmucontainer's, FMI 2.0 makes it implicit)."""
    v = starts(CONTAINER)
    ins = {n for n, x in v.items() if x.causality == "input"}
    outs = {n for n, x in v.items() if x.causality == "output"}
    assert ins == set(S.WRENCH_INPUTS)
    assert outs == set(S.OUTPUTS)
    assert "time" not in v


# --------------------------------------------------------------------------- the algorithm
def test_controller_fmu_equals_the_python_leg_pid(system_built):
    """Open loop, random inputs (with saturation and anti-windup): the C controller's output after
    its step k equals default_scenario.LegPID.update at sample k. Tolerance: the C and numpy IKs
    differ at rounding (~1e-16 m); through the gains (Kp 20 V/m, Kff + Kd 51 V s/m, and the
    integral over 2000 samples) that is < 1e-11 V."""
    rng = np.random.default_rng(11)
    par = {n: float(starts(CTRL)[n].start) for n in ("r_A", "r_B", "theta_A", "theta_B")}
    a, b = ds.geometry(par)
    g = ds.Gains()
    ctl = S.ControllerFMU(CTRL)
    try:
        pid = None
        pose0 = S.POSE0
        n = 2000
        worst, saturated = 0.0, 0
        for k in range(n):
            t = k * ds.TS
            q, qd = ds.reference_pose(t, pose0)
            q = q + rng.normal(0, [2e-3, 2e-3, 2e-3, 5e-3, 5e-3, 5e-3])
            d_ref = ds.ik(a, b, q)[0]
            d_dot = ds.leg_rates(a, b, q, qd)
            y = d_ref + rng.normal(0, 2e-3 if k < 1000 else 0.2, 6)  # large errors saturate
            y = np.clip(y, 0.56, 0.84)
            if pid is None:
                pid = ds.LegPID(g, 10.0, ds.TS, y)
            u_py = pid.update(d_ref, d_dot, y)
            ctl.set_inputs(q, qd, y)
            ctl.advance((k + 1) * ds.TS)
            u_c = ctl.u()
            worst = max(worst, float(np.max(np.abs(u_c - u_py))))
            saturated += int(np.sum(np.abs(u_py) >= 10.0))
            np.testing.assert_allclose(ctl.get([f"d_ref[{i}]" for i in range(1, 7)]), d_ref, rtol=0, atol=1e-14)
        assert saturated > 100  # the anti-windup path was exercised
        assert worst < 1e-11, worst
    finally:
        ctl.close()


def test_samples_follow_ts_not_the_communication_step(system_built):
    """h = 5 Ts does the same five samples as five steps of Ts (inputs held); h = Ts / 2 samples
    every other step."""
    def run(steps):
        c = S.ControllerFMU(CTRL)
        try:
            q, qd = ds.reference_pose(0.7, S.POSE0)
            c.set_inputs(q, qd, [0.69] * 6)
            for t in steps:
                c.advance(t)
            return c.u(), c
        finally:
            c.close()
    u5, _ = run([5e-3])
    u1, _ = run([k * 1e-3 for k in range(1, 6)])
    assert np.array_equal(u5, u1)
    uh, _ = run([k * 0.5e-3 for k in range(1, 10)])  # 9 half steps: samples at 0, 1, 2, 3, 4 ms
    assert np.array_equal(uh, u1)
    u4, _ = run([k * 1e-3 for k in range(1, 5)])
    assert not np.array_equal(u4, u1)


# --------------------------------------------------------------------------- bad input, call sequence
class Ctl:
    """Low-level instance with the logger's messages."""

    def __init__(self):
        self.c = S.ControllerFMU.__new__(S.ControllerFMU)
        from fmpy import extract
        from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
        import tempfile
        c = self.c
        c._dir = tempfile.mkdtemp(prefix="sp_ctrl_")
        extract(str(CTRL), c._dir)
        c.md = read_model_description(c._dir)
        c.vr = {v.name: v.valueReference for v in c.md.modelVariables}
        c.messages = []
        c._logger = fmi2CallbackLoggerTYPE(lambda e, i, s, cat, m: c.messages.append((int(s), cat.decode(), m.decode())))
        c._callbacks = fmi2CallbackFunctions()
        c._callbacks.logger = c._logger
        c.fmu = FMU2Slave(guid=c.md.guid, unzipDirectory=c._dir, modelIdentifier="StewartController", instanceName="t")
        c.fmu.instantiate(callbacks=c._callbacks)
        c.time = 0.0
        c._u_vr = [c.vr[f"u[{i}]"] for i in range(1, 7)]
        c._in_vr = [c.vr[n] for n in S.REF_INPUTS] + [c.vr[f"d_meas[{i}]"] for i in range(1, 7)]

    def init(self, params=None):
        self.c.fmu.setupExperiment(startTime=0.0)
        if params:
            self.c.set(params)
        self.c.fmu.enterInitializationMode()
        self.c.fmu.exitInitializationMode()

    def last(self):
        return self.c.messages[-1][2]


@pytest.fixture
def ctl(system_built):
    x = Ctl()
    yield x
    x.c.close()


@pytest.mark.parametrize("name,value,needle", [
    ("Ts", 0.0, "invalid parameter Ts:"),
    ("Tt", 0.0, "invalid parameter Tt:"),
    ("Kp", -1.0, "invalid parameter Kp:"),
    ("u_max", 0.0, "invalid parameter u_max:"),
    ("d_max", 0.5, "invalid parameter d_max:"),
    ("theta_A", 2.2, "invalid parameter theta_A:"),
])
def test_bad_parameter_is_refused_at_exit_initialization(ctl, name, value, needle):
    ctl.c.fmu.setupExperiment(startTime=0.0)
    ctl.c.set({name: value})
    ctl.c.fmu.enterInitializationMode()
    with pytest.raises(FMICallException) as e:
        ctl.c.fmu.exitInitializationMode()
    assert e.value.status == ERROR
    assert ctl.last().startswith("fmi2ExitInitializationMode: ") and needle in ctl.last(), ctl.last()
    ctl.c.set({name: float(starts(CTRL)[name].start)})  # fixed and retried, it initialises
    ctl.c.fmu.exitInitializationMode()


@pytest.mark.parametrize("value", [float("nan"), float("inf")])
def test_non_finite_input_is_refused_and_not_applied(ctl, value):
    ctl.init()
    ctl.c.set({"d_meas[2]": 0.7})
    with pytest.raises(FMICallException):
        ctl.c.set({"d_meas[2]": value})
    assert "for d_meas[2] is not finite; not applied" in ctl.last()
    assert ctl.c.get(["d_meas[2]"])[0] == 0.7


def test_fixed_parameter_refused_after_initialization_tunable_accepted(ctl):
    ctl.init()
    with pytest.raises(FMICallException):
        ctl.c.set({"Ts": 2e-3})
    assert "Ts is a fixed parameter" in ctl.last()
    ctl.c.set({"Kp": 30.0})
    assert ctl.c.get(["Kp"])[0] == 30.0
    with pytest.raises(FMICallException):  # an invalid tunable value is refused, the old kept
        ctl.c.set({"Tt": -1.0})
    assert "invalid parameter Tt" in ctl.last() and ctl.c.get(["Tt"])[0] == 0.1


def test_outputs_and_unknown_references_are_refused(ctl):
    ctl.init()
    with pytest.raises(FMICallException):
        ctl.c.set({"u[1]": 1.0})
    assert "u[1] is an output" in ctl.last()
    with pytest.raises(FMICallException):
        ctl.c.fmu.setReal([9999], [1.0])
    assert "unknown value reference 9999" in ctl.last()


def test_call_sequence(ctl):
    with pytest.raises(FMICallException):  # no step before initialization
        ctl.c.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)
    assert "illegal call sequence: not allowed in Instantiated" in ctl.last()
    ctl.init()
    with pytest.raises(FMICallException):  # a step from another time
        ctl.c.fmu.doStep(currentCommunicationPoint=0.5, communicationStepSize=1e-3)
    assert "is not the FMU's time" in ctl.last()
    with pytest.raises(FMICallException):
        ctl.c.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=-1e-3)
    with pytest.raises(FMICallException):  # a step that would hang the host
        ctl.c.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e6)
    assert "samples of Ts" in ctl.last()
    ctl.c.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)  # still usable
    with pytest.raises(FMICallException):
        ctl.c.fmu.enterInitializationMode()
    ctl.c.fmu.terminate()
    with pytest.raises(FMICallException):
        ctl.c.fmu.doStep(currentCommunicationPoint=1e-3, communicationStepSize=1e-3)
    assert "not allowed in Terminated" in ctl.last()


def test_model_exchange_is_refused(ctl):
    """A Co-Simulation-only FMU: fmi2Instantiate with fmi2ModelExchange returns NULL with a message."""
    from ctypes import byref
    c = ctl.c
    comp = c.fmu.fmi2Instantiate(b"me", 0, c.md.guid.encode(), b"", byref(c._callbacks), 0, 0)
    assert not comp
    assert "Co-Simulation FMU only" in ctl.last()
    comp = c.fmu.fmi2Instantiate(b"bad", 1, b"{wrong}", b"", byref(c._callbacks), 0, 0)
    assert not comp and "GUID does not match" in ctl.last()


def test_implausible_measurement_closes_that_valve_and_warns(ctl):
    ctl.init()
    q, qd = ds.reference_pose(1.0, S.POSE0)
    ctl.c.set_inputs(q, qd, [0.69, 0.69, 0.0, 0.69, 0.69, 0.69])
    ctl.c.advance(1e-3)
    u = ctl.c.u()
    assert u[2] == 0.0 and np.all(u[[0, 1, 3, 4, 5]] != 0.0)
    assert any(m[0] == WARNING and "d_meas[3] = 0 m is not a plausible leg length" in m[2] for m in ctl.c.messages)


def test_unreachable_reference_is_clipped_and_warned(ctl):
    ctl.init()
    q = S.POSE0.copy()
    q[2] = 1.2  # every leg longer than d_max
    ctl.c.set_inputs(q, np.zeros(6), [0.69] * 6)
    ctl.c.advance(1e-3)
    np.testing.assert_array_equal(ctl.c.get([f"d_ref[{i}]" for i in range(1, 7)]), [0.85] * 6)
    assert any("reference clipped to the stroke" in m[2] for m in ctl.c.messages)


def test_fmu_state_rollback_is_exact(ctl):
    ctl.init()
    q, qd = ds.reference_pose(1.0, S.POSE0)
    ctl.c.set_inputs(q, qd, [0.69, 0.7, 0.68, 0.69, 0.7, 0.69])
    ctl.c.advance(1e-3)
    s = ctl.c.fmu.getFMUstate()
    ctl.c.advance(2e-3)
    u1 = ctl.c.u()
    ctl.c.fmu.setFMUstate(s)
    ctl.c.time = 1e-3
    ctl.c.advance(2e-3)
    assert np.array_equal(ctl.c.u(), u1)
    ctl.c.fmu.freeFMUstate(s)


def test_fmu_state_serializes_into_a_fresh_instance(ctl, system_built, fmu_path):
    """The controller's FMU state through fmpy's serialize/deserialize (the shared envelope of
    fmi/fmi_common.h, issue 19): a fresh instance set to it continues bit for bit; the plant's
    buffer is refused by name, and a corrupted one by its checksum."""
    from stewartpneumatic.system import ControllerFMU
    ctl.init()
    q, qd = ds.reference_pose(1.0, S.POSE0)
    meas = [0.69, 0.7, 0.68, 0.69, 0.7, 0.69]
    ctl.c.set_inputs(q, qd, meas)
    for k in range(1, 4):
        ctl.c.advance(k * 1e-3)
    blob = bytes(ctl.c.fmu.serializeFMUstate(ctl.c.fmu.getFMUstate()))
    other = ControllerFMU(S.CONTROLLER_FMU)
    try:
        st = other.fmu.deSerializeFMUstate(blob)
        other.fmu.setFMUstate(st)
        other.fmu.freeFMUstate(st)
        other.time = ctl.c.time
        for c in (ctl.c, other):
            c.set_inputs(q, qd, [m + 1e-4 for m in meas])
            c.advance(c.time + 5e-3)
        assert np.array_equal(ctl.c.u(), other.u())
        damaged = bytearray(blob)
        damaged[40] ^= 1
        with pytest.raises(FMICallException):
            other.fmu.deSerializeFMUstate(bytes(damaged))
        assert any("checksum mismatch" in m[2] for m in other.messages), other.messages[-3:]
        from stewartpneumatic import CSPlant
        plant = CSPlant(fmu_path)
        try:
            plant_blob = bytes(plant.fmu.serializeFMUstate(plant.fmu.getFMUstate()))
        finally:
            plant.close()
        with pytest.raises(FMICallException):
            other.fmu.deSerializeFMUstate(plant_blob)
        assert any("it is a serialized state of StewartPneumatic, not of StewartController" in m[2]
                   for m in other.messages), other.messages[-3:]
    finally:
        other.close()


# --------------------------------------------------------------------------- three ways
@pytest.fixture(scope="module")
def three_ways(system_built):
    T = 1.0  # 1000 samples: fade-in and the first half period (CI time ~15 s for all runs)
    py, _ = S.python_loop(T)
    rec_fine, _, _ = ds.simulate_closed_loop(T, rtol=1e-9, controller_fmu=S.CONTROLLER_FMU)
    rec_zero_delay, _, _ = ds.simulate_closed_loop(T)
    return {"python": S.from_python_record(py), "ssp": S.ssp_loop(T), "container": S.container_loop(T),
            "fine": S.from_python_record(rec_fine), "zero_delay": S.from_python_record(rec_zero_delay)}


def test_three_masters_give_the_same_trajectory(three_ways):
    r = three_ways
    E = S.max_difference(r["python"], r["fine"], LEGS)  # the plant integrator's global error at 1e-6
    E_u = S.max_difference(r["python"], r["fine"], US)
    assert 0 < E < 1e-4  # sanity: the tolerance study itself is meaningful
    for a, b in (("python", "ssp"), ("python", "container"), ("ssp", "container")):
        d = S.max_difference(r[a], r[b], LEGS)
        du = S.max_difference(r[a], r[b], US)
        assert d <= 2 * E, (a, b, d, E)
        assert du <= 2 * E_u, (a, b, du, E_u)
        np.testing.assert_array_equal(r[a]["time"], r[b]["time"])
    # the bound tells orderings apart: the zero-delay loop is far outside it
    assert S.max_difference(r["zero_delay"], r["container"], LEGS) > 10 * 2 * E


def test_closed_loop_tracks(three_ways):
    c = three_ways["container"]
    m = c["time"] >= ds.T_FADE
    ez = c["pose.z"][m] - np.array([S.reference(t)[0][2] for t in c["time"][m]])
    assert np.sqrt(np.mean(ez ** 2)) < 1.5e-3  # the default scenario's 0.7 mm RMS, with margin for the delay


# --------------------------------------------------------------------------- examples/system_test.py
def test_system_test_cases_pass(system_built):
    """The test bench's payload step and frozen leg sensor (shortened to 4 s and 3 s) pass their
    criteria, and the fault is real: the leg's true length leaves the frozen measurement."""
    import system_test as st
    _, ok, msg = st.case_payload(4.0)
    assert ok, msg
    r, ok, msg = st.case_sensor(3.0)
    assert ok, msg
    assert abs(r[f"leg[{st.FAULT_LEG}].d"][-1] - r["d_meas"][-1]) > 0.01, msg


def test_closed_loop_survives_valve_saturation(system_built):
    """A 1000 N payload step (above the 754 N one leg's valve can hold alone, shared by six legs)
    drives valves into saturation; the container runs on (no FMU error) and the platform sags by
    less than 20 mm (the anti-windup keeps the integral from running away: measured 7.4 mm)."""
    w = np.zeros(4, dtype=[("time", float), ("F_ext[3]", float)])
    w["time"] = [0.0, 1.0 - 1e-9, 1.0, 2.5]
    w["F_ext[3]"] = [0.0, 0.0, -1000.0, -1000.0]
    r = S.container_loop(2.5, wrench=w)
    assert len(r) == 2501 and r["time"][-1] == pytest.approx(2.5)
    U = np.stack([r[u] for u in US])
    assert np.sum(np.abs(U) >= 10.0) > 10
    ez = r["pose.z"] - np.array([S.reference(t)[0][2] for t in r["time"]])
    assert np.max(np.abs(ez)) < 0.02


def test_container_refuses_bad_input_with_the_component_message(system_built):
    """The container passes an input straight to its component, whose discipline applies: a
    non-finite wrench is refused (fmi2Error) and not applied; the container steps on.
    (fmucontainer logs as logger(..., "%s", text): a ctypes logger sees the format only, so the
    component's message is checked by its count, one per refusal and component.)"""
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
    import tempfile
    md = read_model_description(str(CONTAINER))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    msgs = []
    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(lambda e, i, s, c, m: msgs.append(m.decode()))
    with tempfile.TemporaryDirectory() as d:
        extract(str(CONTAINER), d)
        c = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="x")
        c.instantiate(callbacks=cb)
        c.setupExperiment(startTime=0.0)
        c.enterInitializationMode()
        c.exitInitializationMode()
        c.doStep(0.0, 1e-3)
        for name in ("F_ext[1]", "F_ext[3]"):
            n0 = len(msgs)
            with pytest.raises(FMICallException) as e:
                c.setReal([vr[name]], [float("nan")])
            assert e.value.status == ERROR and len(msgs) > n0
        c.doStep(1e-3, 1e-3)
        z = c.getReal([vr["pose.z"]])[0]
        assert math.isfinite(z) and abs(z - 0.6) < 1e-6
        c.terminate()
        c.fmi2FreeInstance(c.component)  # not freeInstance: see tests/harness.py (freeLibrary)


def test_container_ends_cleanly_where_the_plant_does(system_built, capfd):
    """A load beyond the envelope (-8 kN on the platform from 0.1 s, docs/model.md 8.4) ends the
    plant at its domain end: fmi2Discard with fmi2Terminated true. The container (its runtime built
    with our fix, tools/build_container_runtime.py) passes that on: fmi2Discard, fmi2Terminated
    true, fmi2LastSuccessfulTime the plant's, the plant's reason logged; so plain
    fmpy.simulate_fmu returns promptly with the results up to the end instead of raising (the
    prebuilt runtime of fmu-manipulation-toolbox 2.0 answered fmi2Error)."""
    import time as _time
    from fmpy import simulate_fmu
    w = np.zeros(4, dtype=[("time", float), ("F_ext[3]", float)])
    w["time"] = [0.0, 0.1, 0.1, 2.0]
    w["F_ext[3]"] = [0.0, 0.0, -8000.0, -8000.0]
    # (fmpy's default logger, which prints: with a logger of its own given to simulate_fmu, the
    # container runtime crashes at the next instantiation in the same process, upstream's too)
    t0 = _time.perf_counter()
    r = simulate_fmu(str(CONTAINER), stop_time=2.0, step_size=1e-3, output_interval=1e-3, input=w,
                     output=["pose.z"])
    wall = _time.perf_counter() - t0
    printed = capfd.readouterr().out.splitlines()
    assert 0.1 < r["time"][-1] < 0.5 and wall < 30, (r["time"][-1], wall)
    ends = [m for m in printed if "fmi2Terminated is true" in m and "end of the model's domain" in m]
    assert len(ends) == 1, printed[-5:]
    # the status itself, through fmpy's FMU2Slave
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave, fmi2Terminated, fmi2LastSuccessfulTime
    import tempfile
    md = read_model_description(str(CONTAINER))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    with tempfile.TemporaryDirectory() as d:
        extract(str(CONTAINER), d)
        c = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="x")
        c.instantiate()
        c.setupExperiment(startTime=0.0)
        c.enterInitializationMode()
        c.exitInitializationMode()
        t, status = 0.0, None
        for k in range(2000):
            if t >= 0.1 - 1e-12:
                c.setReal([vr["F_ext[3]"]], [-8000.0])
            try:
                c.doStep(t, 1e-3)
            except FMICallException as e:
                status = e.status
                break
            t = (k + 1) * 1e-3
        term, last = c.getBooleanStatus(fmi2Terminated), c.getRealStatus(fmi2LastSuccessfulTime)
        c.fmi2FreeInstance(c.component)  # not freeInstance: see tests/harness.py (freeLibrary)
    assert status == 2 and term, (status, term)   # fmi2Discard, terminated
    assert abs(last - t) < 1e-12 and 0.1 < t < 0.5, (last, t)


# --------------------------------------------------------------------------- the two-chamber plant
def test_system_built_around_the_two_chamber_plant(tmp_path, two_chamber_fmu, capfd):
    """tools/build_system.py --plant two: the controller, the SSP and the container around the
    two-chamber FMU (docs/model.md 8.5) in a directory of their own. The SSP holds that plant, and
    fmpy's simulate_ssp runs it, and fmpy's simulate_fmu the container (0.2 s: the pistons leave
    their stick phase, so the two plants differ), like the Python loop with the same two FMUs:
    within 2 E, E the plant integrator's
    global error as in test_three_masters_give_the_same_trajectory (measured: 8e-15 m, E 6.4e-9 m),
    and far from the same loop on the default plant (measured 2.8e-5 m). The build prints no ERROR
    or WARNING (issue 27): fmucontainer's messages about our planned decisions come as
    information with the reason (tools/build_system.py PLANNED_CONTAINER_MESSAGES), and nothing
    asks it for what it cannot do (the study container lists its parameters one by one)."""
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import read_ssd
    dist = tmp_path / "dist"
    capfd.readouterr()
    built = build_system.main(["--plant", "two", "--dist", str(dist), "--build-dir", str(tmp_path / "build")])
    printed = capfd.readouterr()
    printed = printed.out + printed.err
    bad = [line for line in printed.splitlines() if re.search(r"\b(ERROR|WARNING)\b|CMake Warning|warning:", line)]
    assert not bad, bad
    assert "planned (" in printed          # the planned messages are there, as information
    assert {p.name for p in dist.glob("*.fmu")} | {p.name for p in dist.glob("*.ssp")} == \
        {"StewartController.fmu", "StewartReference.fmu", "StewartClosedLoop.ssp", "StewartClosedLoop.fmu",
         "StewartStudyLoop.fmu"}
    with zipfile.ZipFile(built["ssp"]) as z:
        assert "resources/StewartPneumaticTwoChamber.fmu" in z.namelist()
        assert z.read("resources/StewartPneumaticTwoChamber.fmu") == two_chamber_fmu.read_bytes()
    ssd = read_ssd(str(built["ssp"]))
    plant = [c for c in ssd.system.elements if c.name == "plant"][0]
    assert plant.source == "resources/StewartPneumaticTwoChamber.fmu"
    T, h = 0.2, S.H
    r = simulate_ssp(str(built["ssp"]), stop_time=T, step_size=h, parameter_set=S.ssp_parameter_set(built["ssp"]))
    py = S.from_python_record(S.python_loop(T, two_chamber_fmu, built["controller"])[0])
    fine = S.from_python_record(ds.simulate_closed_loop(T, rtol=1e-9, fmu_path=two_chamber_fmu,
                                                        controller_fmu=built["controller"])[0])
    other = S.from_python_record(S.python_loop(T, S.PLANT_FMU, built["controller"])[0])
    E, E_u = S.max_difference(py, fine, LEGS), S.max_difference(py, fine, US)
    assert 0 < E < 1e-4
    assert len(r) == len(py) - 1    # simulate_ssp's row at t_k holds t_k+1 (stewartpneumatic.system.ssp_loop)
    for cols, bound in ((LEGS, 2 * E), (US, 2 * E_u)):
        d = max(float(np.max(np.abs(r[("controller." if c.startswith("u[") else "plant.") + c] - py[c][1:])))
                for c in cols)
        assert d <= bound, (cols, d, bound)
    # stewartpneumatic.system.ssp_loop (row 0 from the SSD's plant file) gives the same rows
    rows = S.ssp_loop(T, ssp=built["ssp"])
    assert S.max_difference(py, rows, LEGS) <= 2 * E
    # the container (fmucontainer on that SSP) too
    c = S.container_loop(T, fmu=built["container"])
    assert S.max_difference(py, c, LEGS) <= 2 * E and S.max_difference(py, c, US) <= 2 * E_u
    assert S.max_difference(py, other, LEGS) > 100 * 2 * E


# --------------------------------------------------------------------------- the containers' log
@pytest.mark.parametrize("name", ["StewartClosedLoop.fmu", "StewartStudyLoop.fmu"])
def test_containers_log_only_what_is_wrong(system_built, name):
    """Issue 27: the container runtime (tools/build_container_runtime.py) reported its set-up at
    every instantiation as two warnings and an error (its version, "Solver configure....",
    "Container use ... mode"), all in category Error. Now: a normal run with logging off logs
    nothing; with logging on, every message is status OK in category Info (the set-up lines among
    them); a run the plant ends (-8 kN) logs the plant's reason and the container's end, each a
    warning (the plant's at fmi2Discard, the container's at fmi2Warning), in category Warning, and
    the step returns fmi2Discard; the categories used are declared in the modelDescription."""
    import json
    r = subprocess.run([sys.executable, str(ROOT / "tests" / "container_log_probe.py"), str(DIST / name)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    runs = {k.rsplit(":", 1)[1]: v for k, v in json.loads(r.stdout).items()}
    assert runs["quiet"] == {"status": 0, "log": []}
    debug = runs["debug"]["log"]
    assert debug and runs["debug"]["status"] == 0
    assert {(s, c) for s, c, _ in debug} == {(0, "Info")}, [m for m in debug if m[0] or m[1] != "Info"]
    texts = [m for _, _, m in debug]
    for setup in ("FMUContainer 'V2.0+StewartPneumatic'", "Solver configure....", "Container use "):
        assert any(t.startswith(setup) for t in texts), (setup, texts[:5])
    over = runs["overload"]
    assert over["status"] == 2, over                                  # fmi2Discard
    assert {c for _, c, _ in over["log"]} == {"Warning"}, over["log"]
    assert {s for s, _, _ in over["log"]} <= {1, 2}
    assert any("end of the model's domain" in m and s == 2 for s, _, m in over["log"])
    assert any(m.startswith("Container ends at time=") for _, _, m in over["log"])
    declared = {c.name for c in read_model_description(str(DIST / name)).logCategories}
    assert declared == {"Info", "Warning", "Error"}
