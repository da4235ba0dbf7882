"""The FMI 3.0 FMU (dist/fmi3/StewartPneumatic.fmu, issue 19): the same model unit
(fmu_src/model_plant.c) as the FMI 2.0 FMU behind fmi/fmi3_layer.c, driven through fmpy.

What is checked here, and why the comparisons with the FMI 2.0 FMU are exact:
- the package: fmpy's validation, the capability flags of both interfaces, both binaries, and
  sources/buildDescription.xml against the C files actually shipped;
- fmpy.simulate_fmu with default arguments (CS and ME), the default scenario's voltages replayed
  open loop and a saturated valve step, against the FMI 2.0 FMU under the same fmpy call. Both
  FMUs are one build of one C core (model_plant.c, physics.c, integrator.c, the static musl
  libm, the same compiler and flags); the layers only check the call sequence and copy values
  (fmi3GetFloat64 expands an array's value reference into the FMI 2.0 element references), and
  in ME fmpy's CVODE sees the same derivatives and event indicators bit for bit, so it takes the
  same steps. fmi3DoStep passes the model t_end - now instead of h; with now equal to the
  communication point t the subtraction (t + h) - t is exact whenever t >= h (Sterbenz), and the
  model then ends the step at t + h exactly as fmi2DoStep does. No rounding is left that may
  differ: any difference at all means the layers do something to the numbers, a defect;
- Co-Simulation with Event Mode and early return, and the intermediate update callback, on a
  stick-slip scenario, against Model Exchange (event times) and against CS without Event Mode
  (trajectory);
- the FMI 3.0 layer's answers to bad input and call sequences (the Error state of FMI 3.0, 2.2.3:
  after fmi3Error only fmi3SetFMUState, fmi3Reset and fmi3FreeInstance are accepted, plus, in
  this implementation, fmi3FreeFMUState, fmi3SetDebugLogging and the serialization functions);
- FMU states (round trip, serialization, damaged buffers, an FMI 2.0 buffer), directional and
  adjoint derivatives, event indicators read as variables and the independent variable time;
- the end of the model's domain in fmi3DoStep (fmi3Warning with terminateSimulation).

Low-level calls whose status matters go through fmpy's ctypes function directly (fmpy raises for
a status above fmi3Warning and hides the outputs of the call); every instance logs into a list.
Run time about 15 s on 2 cores (10 s of it the default scenario's replay in ME); every run is
bounded by construction (fixed stop times, at most a few thousand communication steps, at most 100
early returns per step here, the FMU's own Zeno guard).
"""
import ctypes
import os
import re
import xml.etree.ElementTree as ET
import zipfile
from ctypes import byref, c_bool, c_double, c_int32, c_int64, c_size_t, c_uint32, c_void_p

import numpy as np
import pytest

from conftest import ROOT
from harness import CSInstance, Instance, held_input_signal

FMU3 = ROOT / "dist" / "fmi3" / "StewartPneumatic.fmu"
MODEL_ID = "StewartPneumatic"
OK, WARNING, ERROR = 0, 1, 3
U_VR, F_EXT_VR, M_EXT_VR, TIME_VR = 1, 7, 10, 0
EI_VR0, N_EI = 367, 31  # 3 per leg, the domain, 2 per leg for the joints (docs/model.md 7.3)
U_NAMES = [f"u[{i}]" for i in range(1, 7)]


# ------------------------------------------------------------------------------- fixtures, helpers

@pytest.fixture(scope="session")
def fmu3():
    """The FMI 3.0 FMU as build_fmu.py makes it. Missing: a skip locally, a failure in CI."""
    if not FMU3.exists():
        msg = f"{FMU3.relative_to(ROOT)} is missing (made by .venv/bin/python build_fmu.py)"
        if os.environ.get("CI") == "true":
            pytest.fail(msg + ": in CI the build must have made it")
        pytest.skip(msg)
    return FMU3


@pytest.fixture(scope="session")
def unz3(fmu3, tmp_path_factory):
    from fmpy import extract, read_model_description
    d = tmp_path_factory.mktemp("fmi3_unzipped")
    extract(str(fmu3), str(d))
    return str(d), read_model_description(str(d))


class F3:
    """One FMI 3.0 instance (fmpy FMU3Slave or FMU3Model) whose log messages are collected in
    .messages as (status, category, text)."""

    def __init__(self, unz, kind="CS", name="sp3", logging_on=False, event_mode=False, early_return=False,
                 intermediate_update=None, token=None):
        from fmpy.fmi3 import FMU3Model, FMU3Slave
        self.dir, self.md = unz
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.kind = kind
        self.messages = []
        self.component = None

        def log(env, status, category, message):
            self.messages.append((int(status), category.decode(), message.decode()))

        cls = FMU3Slave if kind == "CS" else FMU3Model
        self.fmu = cls(guid=token or self.md.guid, unzipDirectory=self.dir, modelIdentifier=MODEL_ID,
                       instanceName=name)
        if kind == "CS":
            self.fmu.instantiate(loggingOn=logging_on, eventModeUsed=event_mode, earlyReturnAllowed=early_return,
                                 logMessage=log, intermediateUpdate=intermediate_update)
        else:
            self.fmu.instantiate(loggingOn=logging_on, logMessage=log)
        self.component = self.fmu.component

    # --- raw calls: the status, no exception
    def call(self, fname, *args):
        return self.fmu._functions[fname](self.component, *args)

    def st_get_f64(self, vrs, n_values):
        v = (c_double * max(n_values, 1))()
        st = self.call("fmi3GetFloat64", (c_uint32 * len(vrs))(*vrs), len(vrs), v, n_values)
        return st, list(v)[:n_values]

    def st_set_f64(self, vrs, values, n_values=None):
        n = len(values) if n_values is None else n_values
        return self.call("fmi3SetFloat64", (c_uint32 * len(vrs))(*vrs), len(vrs),
                         (c_double * max(len(values), 1))(*values), n)

    def st_do_step(self, t, h):
        ev, term, early, last = c_bool(), c_bool(), c_bool(), c_double()
        st = self.call("fmi3DoStep", c_double(t), c_double(h), c_bool(True), byref(ev), byref(term), byref(early),
                       byref(last))
        return st, ev.value, term.value, early.value, last.value

    # --- convenience (fmpy raises above fmi3Warning)
    def get(self, *names):
        return np.array(self.fmu.getFloat64([self.vr[n] for n in names]))

    def set_u(self, u):
        self.fmu.setFloat64([U_VR], [float(x) for x in u])

    def texts(self):
        return [m[2] for m in self.messages]

    def last(self):
        return self.messages[-1][2] if self.messages else ""

    def init(self, params=None, int_params=None, event_mode=False):
        if int_params:
            self.fmu.setInt32([self.vr[k] for k in int_params], list(int_params.values()))
        if params:
            self.fmu.setFloat64([self.vr[k] for k in params], [float(v) for v in params.values()])
        self.fmu.enterInitializationMode(startTime=0.0)
        self.fmu.exitInitializationMode()
        if self.kind == "ME" or event_mode:
            while self.fmu.updateDiscreteStates()[0]:
                pass
            if self.kind == "ME":
                self.fmu.enterContinuousTimeMode()
            else:
                self.fmu.enterStepMode()

    def states(self):
        nx = self.md.numberOfContinuousStates
        x = (c_double * nx)()
        self.fmu.getContinuousStates(x, nx)
        return np.array(x)

    def set_states(self, x):
        nx = len(x)
        self.fmu.setContinuousStates((c_double * nx)(*x), nx)

    def derivatives(self):
        nx = self.md.numberOfContinuousStates
        dx = (c_double * nx)()
        self.fmu.getContinuousStateDerivatives(dx, nx)
        return np.array(dx)

    def event_indicators(self):
        z = (c_double * N_EI)()
        self.fmu.getEventIndicators(z, N_EI)
        return np.array(z)

    def free(self):
        # only the instance: fmpy's freeLibrary would unload the library under other instances
        if self.component:
            self.fmu.fmi3FreeInstance(self.component)
            self.component = None


@pytest.fixture
def new3(unz3):
    """A factory of FMI 3.0 instances, all freed after the test."""
    made = []

    def make(kind="CS", **kw):
        i = F3(unz3, kind, **kw)
        made.append(i)
        return i

    yield make
    for i in made:
        i.free()


def _signals(t, U):
    """fmpy input tables holding row k of the voltages U (len(t) x 6) on [t_k, t_k+1): FMI 2.0
    (u[1] .. u[6]) and FMI 3.0 (one field u of shape (6,)). Only u: fmpy 0.3.32 stacks all Float64
    input arrays into one table, which fails for arrays of different sizes (u and F_ext)."""
    s2 = held_input_signal(t, U, U_NAMES)
    s3 = np.zeros(len(s2), dtype=[("time", np.float64), ("u", np.float64, (6,))])
    s3["time"] = s2["time"]
    s3["u"] = np.column_stack([s2[n] for n in U_NAMES])
    return s2, s3


def _without_fn(text):
    """A message without its FMI function's name (fmi2NewDiscreteStates vs fmi3UpdateDiscreteStates)."""
    return re.sub(r"\bfmi[23][A-Za-z]+: ", "", text)


def _simulate_both(fmu2, fmu3, fmi_type, **kw):
    """The same fmpy.simulate_fmu call on both FMUs; (result, messages) each."""
    import fmpy
    from stewartpneumatic.fmpy_compat import simulate_fmu_with_log
    sig2 = kw.pop("input2", None)
    sig3 = kw.pop("input3", None)
    r2, m2 = simulate_fmu_with_log(str(fmu2), fmi_type=fmi_type, input=sig2, **kw)
    m3 = []
    r3 = fmpy.simulate_fmu(str(fmu3), fmi_type=fmi_type, input=sig3,
                           logger=lambda env, st, cat, msg: m3.append((int(st), cat.decode(), msg.decode())), **kw)
    return (r2, m2), (r3, m3)


def _assert_identical(r2, r3):
    assert r2.dtype.names == r3.dtype.names
    assert len(r2) == len(r3)
    for n in r2.dtype.names:
        if not np.array_equal(r2[n], r3[n]):
            d = np.max(np.abs(r2[n].astype(float) - r3[n].astype(float)))
            raise AssertionError(f"{n}: FMI 3.0 differs from FMI 2.0 by up to {d:g}")


# ------------------------------------------------------------------------------------ 1. package

def test_validation_capabilities_binaries_and_build_description(fmu3, unz3):
    from fmpy.validation import validate_fmu
    assert validate_fmu(str(fmu3)) == []
    with zipfile.ZipFile(fmu3) as z:
        names = set(z.namelist())
        root = ET.fromstring(z.read("modelDescription.xml"))
        bd = ET.fromstring(z.read("sources/buildDescription.xml"))
        dll = z.read(f"binaries/x86_64-windows/{MODEL_ID}.dll")
        so = z.read(f"binaries/x86_64-linux/{MODEL_ID}.so")
        sources = {n[len("sources/"):]: z.read(n).decode("utf-8", "replace")
                   for n in names if n.startswith("sources/") and n.endswith(".c")}
    assert root.get("fmiVersion") == "3.0"
    me, cs = root.find("ModelExchange"), root.find("CoSimulation")
    assert me is not None and cs is not None
    for el in (me, cs):
        assert el.get("modelIdentifier") == MODEL_ID
        for flag in ("providesDirectionalDerivatives", "providesAdjointDerivatives", "canSerializeFMUState",
                     "canGetAndSetFMUState"):
            assert el.get(flag) == "true", (el.tag, flag)
    for flag in ("hasEventMode", "canReturnEarlyAfterIntermediateUpdate", "providesIntermediateUpdate",
                 "mightReturnEarlyFromDoStep"):
        assert cs.get(flag) == "true", flag
    # both binaries, built for x86-64, with the FMI 3.0 entry points; the Linux one exports them
    # and no FMI 2.0 function (the FMI 2.0 layer is not linked in)
    assert so[:4] == b"\x7fELF" and int.from_bytes(so[18:20], "little") == 62  # EM_X86_64
    pe = int.from_bytes(dll[0x3C:0x40], "little")
    assert dll[:2] == b"MZ" and dll[pe:pe + 4] == b"PE\0\0" and int.from_bytes(dll[pe + 4:pe + 6], "little") == 0x8664
    entry = ("fmi3InstantiateCoSimulation", "fmi3InstantiateModelExchange", "fmi3DoStep",
             "fmi3GetAdjointDerivative", "fmi3UpdateDiscreteStates", "fmi3SerializeFMUState")
    for sym in entry:
        assert sym.encode() in dll, sym
    lib = ctypes.CDLL(os.path.join(unz3[0], "binaries", "x86_64-linux", f"{MODEL_ID}.so"))
    assert all(hasattr(lib, sym) for sym in entry)
    assert not any(hasattr(lib, sym) for sym in ("fmi2Instantiate", "fmi2DoStep", "fmi2GetReal"))
    # sources/: the compilation units listed are exactly the .c files shipped, except those that a
    # listed file #includes (the musl wrappers in sp_hidden/ include ../src/math/<f>.c)
    configs = bd.findall("BuildConfiguration")
    assert len(configs) == 1 and configs[0].get("modelIdentifier") == MODEL_ID
    listed = [sf.get("name") for sf in configs[0].iter("SourceFile")]
    assert len(listed) == len(set(listed)), "a source file listed twice"
    assert set(listed) <= set(sources), set(listed) - set(sources)
    included = {}
    for name in listed:
        for inc in re.findall(r'^\s*#\s*include\s+"([^"]+\.c)"', sources[name], re.M):
            path = os.path.normpath(os.path.join(os.path.dirname(name), inc))
            included.setdefault(path, []).append(name)
    assert set(sources) - set(listed) == set(included), "a .c file is neither compiled nor included"
    assert all(len(v) == 1 for v in included.values()), included
    assert not set(included) & set(listed), "a file both compiled and #included would be defined twice"
    assert {"fmi3_layer.c", "fmu_layer.c", "model_plant.c", "fmi_common.c"} <= set(listed)
    assert "fmi2_layer.c" not in sources


# ---------------------------------------------------------------------- 2. simulate_fmu, defaults

@pytest.mark.parametrize("fmi_type", [None, "ModelExchange"])
def test_simulate_fmu_with_defaults_matches_fmi2(fmu_path, fmu3, fmi_type):
    """The first thing a user runs: fmpy.simulate_fmu(fmu) (Co-Simulation, fmpy's choice for an
    FMU with both interfaces) and with fmi_type='ModelExchange'. The default experiment (0 .. 5 s,
    tolerance 1e-6, no input: the platform at rest at pose0). Identical to the FMI 2.0 FMU's."""
    import fmpy
    kw = {} if fmi_type is None else {"fmi_type": fmi_type}
    r3 = fmpy.simulate_fmu(str(fmu3), **kw)
    r2 = fmpy.simulate_fmu(str(fmu_path), **kw)
    assert r3["time"][0] == 0.0 and r3["time"][-1] == pytest.approx(5.0, abs=1e-12)
    assert len(r3) > 100
    assert np.all(r3["pose.z"] == pytest.approx(0.6, abs=1e-9))  # pose0, at rest
    _assert_identical(r2, r3)


# ------------------------------------------------------------------- 3. same results as FMI 2.0

SCENARIO_T = 2.0  # the 0.5 s fade-in and 0.75 periods of the 0.5 Hz reference


@pytest.fixture(scope="module")
def scenario_voltages(fmu_path):
    """The voltages the default scenario's controller applies at every 1 ms sample (FMI 2.0
    closed loop in Co-Simulation, as tests/test_win64.py gets them), to replay open loop."""
    from stewartpneumatic.closed_loop import simulate_closed_loop
    rec, _, _ = simulate_closed_loop(SCENARIO_T, fmu_path=fmu_path, interface="cs")
    return np.array(rec["time"]), np.column_stack([rec[n] for n in U_NAMES])


def _saturated_step():
    """Legs 1, 2 at +-u_max, leg 4 commanded 2.5 u_max (saturated to u_max by the model) from
    0.05 s to 0.2 s, then closed; to 0.4 s. All six pistons break away, four stick and break away
    again (20 events), four legs reach their joint stops (events); inside the model's
    domain (held on to 0.25 s, the load empties a chamber at 0.375 s)."""
    t = np.round(np.arange(0.0, 0.4 + 5e-4, 1e-3), 12)
    U = np.zeros((len(t), 6))
    on = (t >= 0.05) & (t < 0.2)
    U[on, 0], U[on, 1], U[on, 3] = 10.0, -10.0, 25.0
    return t, U


@pytest.mark.parametrize("fmi_type", ["ModelExchange", "CoSimulation"])
@pytest.mark.parametrize("case", ["default_scenario", "saturated_step"])
def test_same_results_as_fmi2(fmu_path, fmu3, request, case, fmi_type):
    """Bit for bit (see the module docstring: one C core, the layers copy values): every default
    output at every recorded point (fmpy's CVODE at the default tolerance 1e-6 in ME, events
    recorded; the FMU's default cs.method in CS), and the same log messages but for the name of
    the FMI function in them."""
    t, U = request.getfixturevalue("scenario_voltages") if case == "default_scenario" else _saturated_step()
    s2, s3 = _signals(t, U)
    (r2, m2), (r3, m3) = _simulate_both(fmu_path, fmu3, fmi_type, input2=s2, input3=s3, stop_time=float(t[-1]),
                                        output_interval=1e-3, debug_logging=True)
    assert r3["time"][-1] == pytest.approx(t[-1], abs=1e-9)  # ran to the end
    _assert_identical(r2, r3)
    ev2 = [(s, c, _without_fn(x)) for s, c, x in m2]
    ev3 = [(s, c, _without_fn(x)) for s, c, x in m3]
    assert ev3 == ev2
    # the runs are not trivial: stick-slip events (and, saturated, the joint-angle warnings)
    n_ev = sum(bool(re.search(r"piston of leg \d (sticks|breaks away)", x)) for _, _, x in ev3)
    n_stick = sum(bool(re.search(r"piston of leg \d sticks", x)) for _, _, x in ev3)
    # measured: 48 events (21 sticks) in the default scenario, 20 (7) in the saturated step
    assert n_ev >= (10 if case == "saturated_step" else 20) and n_stick >= 3, (n_ev, n_stick)
    if case == "saturated_step":   # four legs reach their joint stops (issue 28; earlier: the limits' warnings)
        assert sum(bool(re.search(r"joint reaches its stop", x)) for _, _, x in ev3) >= 3
        assert np.max(np.abs(r3["leg[1].d"] - r3["leg[1].d"][0])) > 0.05  # it moved 5 cm and more


def test_solver_tolerance_start_values_as_in_fmi2(fmu_path, fmu3):
    """The same call, simulate_fmu(start_values={"cs.rtol": 1e-9, "cs.atol": 1e-9}), must integrate
    at the tolerance asked for, as the FMI 2.0 FMU does, and give its results bit for bit. fmpy
    passes the experiment's tolerance (the default experiment's 1e-6) to fmi2SetupExperiment
    before the start values, but to fmi3EnterInitializationMode after them (fmpy sets them in
    Instantiated, before that call, as FMI 3.0 allows); the model gives whichever comes last precedence
    (model_plant.c set_tolerance: "cs.rtol and cs.atol set afterwards still override it"), so in
    FMI 3.0 the master's tolerance silently replaces the parameters the user set. Stick-slip
    scenario of section 4 (0.4 s, CS)."""
    t = np.round(np.arange(0.0, 0.4 + 0.005, 0.01), 12)
    s2, s3 = _signals(t, _ev_voltages(t))
    (r2, _), (r3, _) = _simulate_both(fmu_path, fmu3, "CoSimulation", input2=s2, input3=s3, stop_time=0.4,
                                      output_interval=0.01, output=["cs.rtol", "cs.atol", "pose.z", "leg[1].p_p"],
                                      start_values={"cs.rtol": 1e-9, "cs.atol": 1e-9})
    assert np.all(r2["cs.rtol"] == 1e-9) and np.all(r2["cs.atol"] == 1e-9)
    assert np.all(r3["cs.rtol"] == 1e-9) and np.all(r3["cs.atol"] == 1e-9), (
        f"FMI 3.0: cs.rtol {r3['cs.rtol'][-1]:g}, cs.atol {r3['cs.atol'][-1]:g} after start values 1e-9")
    _assert_identical(r2, r3)


# ------------------------------------------- 4. Event Mode, early return, intermediate update

EV_RTOL = 1e-9   # CS (cs.rtol = cs.atol) and ME (fmpy CVODE); see the bounds below
EV_H, EV_T = 0.01, 0.4
EV_OUT = ["pose.x", "pose.z", "pose.gamma", "leg[1].d", "leg[4].d", "leg[1].x_pos", "leg[4].x_pos", "leg[1].p_p"]
EVENT_RE = re.compile(r"t = ([-+\d.e]+) s: piston of leg (\d) (sticks|breaks away) \(")


def _ev_voltages(t):
    """Stick-slip scenario (exact stick-slip friction, frictionModel = 2, the default): leg 1 at
    2 V from 0.05 s, leg 4 a 3 Hz sine of 1.5 V held over 10 ms. Pistons break away, reverse, stick
    and break away again: 15 such events in 0.4 s."""
    u = np.zeros((len(t), 6))
    u[:, 0] = np.where(t >= 0.05 - 1e-12, 2.0, 0.0)
    u[:, 3] = 1.5 * np.sin(2 * np.pi * 3.0 * np.floor(t / 0.01 + 1e-9) * 0.01)
    return u


def _friction_events(texts):
    """[(t, leg, kind)] of the logged stick and break-away events (logEvents, '%.9g' s)."""
    out = []
    for x in texts:
        m = EVENT_RE.search(x)
        if m:
            out.append((float(m.group(1)), int(m.group(2)), m.group(3)))
    return out


def _run_cs_events(make, mode, request_at=None):
    """The stick-slip scenario in CS, one communication step of 10 ms per held voltage.
    mode 'event': eventModeUsed and earlyReturnAllowed (every early return handled in Event Mode);
    'plain': no Event Mode, no early return (events handled inside fmi3DoStep);
    'callback': no Event Mode, earlyReturnAllowed and an intermediate update callback that asks
    for an early return at the callback calls whose index is in request_at.
    Returns rows at the communication points, the early returns (t, last, eventHandlingNeeded,
    time read back), the callback calls and the instance."""
    calls, early = [], []

    def iu(env, t, set_requested, get_allowed, step_finished, can_return_early, req, req_time):
        calls.append((t, bool(set_requested), bool(get_allowed), bool(step_finished), bool(can_return_early)))
        if request_at is not None and len(calls) - 1 in request_at:
            req[0] = True

    inst = make("CS", logging_on=True, event_mode=(mode == "event"), early_return=(mode != "plain"),
                intermediate_update=iu if mode == "callback" else None)
    inst.fmu.setFloat64([inst.vr["cs.rtol"], inst.vr["cs.atol"]], [EV_RTOL, EV_RTOL])
    inst.fmu.setInt32([inst.vr["frictionModel"]], [2])
    inst.init(event_mode=(mode == "event"))
    n = int(round(EV_T / EV_H))
    U = _ev_voltages(np.arange(n) * EV_H)
    t, rows = 0.0, []
    for k in range(n):
        inst.set_u(U[k])
        target = (k + 1) * EV_H
        for _ in range(100):  # bounded: 15 events in the whole run
            st, ev, term, er, last = inst.st_do_step(t, target - t)
            assert st == OK and not term, (st, inst.messages[-3:])
            t = last
            if not er:
                break
            assert last < target
            early.append((last, ev, inst.fmu.getFloat64([TIME_VR])[0], len(inst.messages)))
            if mode == "event":
                assert ev
                inst.fmu.enterEventMode()
                while inst.fmu.updateDiscreteStates()[0]:
                    pass
                inst.fmu.enterStepMode()
        else:
            raise AssertionError("more than 100 early returns in one communication step")
        assert t == pytest.approx(target, abs=1e-12)
        rows.append(inst.get(*EV_OUT))
    return np.array(rows), early, calls, inst


@pytest.fixture(scope="module")
def me_events(fmu3):
    """The stick-slip scenario in Model Exchange (fmpy's CVODE at rtol 1e-9, voltages held, each
    change an input event): the logged stick and break-away events, located by CVODE's root
    finder."""
    import fmpy
    t = np.round(np.arange(0.0, EV_T + EV_H / 2, EV_H), 12)
    _, s3 = _signals(t, _ev_voltages(t))
    msgs = []
    fmpy.simulate_fmu(str(fmu3), fmi_type="ModelExchange", stop_time=EV_T, output_interval=EV_H, input=s3,
                      relative_tolerance=EV_RTOL, debug_logging=True, output=["pose.z"],
                      start_values={"frictionModel": 2},
                      logger=lambda env, st, cat, m: msgs.append(m.decode()))
    return _friction_events(msgs)


def test_event_mode_early_returns_at_the_model_exchange_event_times(new3, me_events):
    """Every state event of the step ends it early (earlyReturn, eventHandlingNeeded, the time the
    event's), the event is handled in Event Mode (fmi3UpdateDiscreteStates logs it), and the
    events are those Model Exchange finds, at the same times within the solvers' accuracy.

    Bound on |t_CS - t_ME|, 1e-6 s. Both roots are located to ~1e-15 s (CVODE's and ARKODE's root
    tolerance ~100 eps max(|t|, h)); what separates them is the two trajectories' integration
    error over the event indicator's slope. A break-away indicator is the applied force's margin
    to F_s0: its slope is the force rate A_pn dp_d/dt ~ 1e2 .. 1e3 N/s at these 1.5 .. 2 V, while
    rtol 1e-9 on p_d ~ 1e5 Pa (A_pn = 1.26e-3 m2), accumulated over ~1e3 steps, is a force error
    ~1e-5 .. 1e-4 N: ~1e-7 s. A stick indicator is the velocity with a slope of the deceleration
    (F_c0 / M_p ~ 20 m/s2): < 1e-10 s. Measured: at most 7.3e-8 s, median 1.6e-8 s (1.6e-7 s at
    rtol 1e-8; at rtol 1e-6 the two solvers no longer agree on which marginal break-aways happen,
    hence 1e-9). 1e-6 s is 14x the measured spread; 10x smaller would sit at the estimate itself,
    10x larger approaches the 3.4e-4 s between the two closest events. A missed, extra or
    reordered event fails the sequence check, an early return elsewhere than at its event's root
    the bound; 1e-6 s is 1e-4 of the communication step."""
    rows, early, _, inst = _run_cs_events(new3, "event")
    cs_events = _friction_events(inst.texts())
    assert len(early) >= 10, len(early)  # measured 15
    assert {k for _, _, k in cs_events} == {"sticks", "breaks away"}
    # each early return: eventHandlingNeeded, the time the instance reads back, and one or more
    # events logged while it was handled, at that time ('%.9g': 5e-10 relative)
    assert all(ev and t_read == last for last, ev, t_read, _ in early)
    logged_at = []
    bounds = [e[3] for e in early] + [len(inst.messages)]
    for j, (last, _, _, _) in enumerate(early):
        evs = _friction_events(inst.texts()[bounds[j]:bounds[j + 1]])
        assert evs, f"early return at t = {last!r} without a friction event"
        assert all(abs(te - last) <= 1e-9 * max(1.0, abs(last)) for te, _, _ in evs), (last, evs)
        logged_at += evs
    assert logged_at == cs_events  # and none logged outside the Event Mode of an early return
    # the same events as Model Exchange, in the same order (one per early return here), at the
    # same times: the early-return times (exact) against ME's logged times ('%.9g': 5e-10 s)
    assert [(leg, kind) for _, leg, kind in cs_events] == [(leg, kind) for _, leg, kind in me_events]
    assert len(early) == len(me_events)
    spread = np.abs(np.array([e[0] for e in early]) - np.array([e[0] for e in me_events]))
    assert spread.max() < 1e-6, spread


def test_event_mode_trajectory_matches_plain_co_simulation(new3):
    """With Event Mode the integration restarts at every event from the importer's loop; without,
    the FMU handles the same events inside fmi3DoStep. The same hybrid ODE at the same tolerance:
    at the communication points the two differ by their integration errors (measured at rtol
    1e-9: 2.5e-9 m, 2.5e-9 rad, 5e-3 Pa; at rtol 1e-6 they are 7e-8 m and 0.23 Pa). Bounds
    1e-7 m / 1e-7 rad (40x the measured) and 0.1 Pa (20x, 2.5e-7 of the 4e5 Pa chamber pressure):
    an Event Mode path that lost three orders of accuracy, or handled an event differently
    (one stick phase of ~1 ms moves a piston by ~1e-4 m), fails them. The events are the same,
    at times 1e-6 s apart at most (the bound against ME above; measured 1.6e-8 s)."""
    rows_e, _, _, inst_e = _run_cs_events(new3, "event")
    rows_p, early_p, _, inst_p = _run_cs_events(new3, "plain")
    assert early_p == []  # no early return without earlyReturnAllowed
    d = np.abs(rows_e - rows_p).max(axis=0)
    bound = np.array([1e-7] * (len(EV_OUT) - 1) + [0.1])
    assert np.all(d < bound), dict(zip(EV_OUT, d))
    ev_e, ev_p = _friction_events(inst_e.texts()), _friction_events(inst_p.texts())
    assert [e[1:] for e in ev_e] == [e[1:] for e in ev_p]
    assert max(abs(a[0] - b[0]) for a, b in zip(ev_e, ev_p)) < 1e-6


def test_fmpy_event_mode_loop_returns_at_the_same_events(fmu3, new3):
    """fmpy's own FMI 3.0 CS loop (simulate_fmu(use_event_mode=True, early_return_allowed=True))
    returns early at the times the hand-written loop does: it records a row at each early return,
    so the recorded times off the communication grid are exactly the early-return times (the same
    FMU calls in the same order; the tolerance passed as fmpy's relative_tolerance, which sets
    cs.rtol = cs.atol)."""
    import fmpy
    _, early, _, _ = _run_cs_events(new3, "event")
    t = np.round(np.arange(0.0, EV_T + EV_H / 2, EV_H), 12)
    _, s3 = _signals(t, _ev_voltages(t))
    r = fmpy.simulate_fmu(str(fmu3), fmi_type="CoSimulation", stop_time=EV_T, output_interval=EV_H, input=s3,
                          use_event_mode=True, early_return_allowed=True, relative_tolerance=EV_RTOL,
                          output=["pose.z"], start_values={"frictionModel": 2})
    off_grid = sorted({x for x in r["time"] if np.min(np.abs(t - x)) > 1e-9})
    assert off_grid == [e[0] for e in early]


def test_intermediate_update_callback_at_each_event(new3):
    """No Event Mode, earlyReturnAllowed, an intermediate update callback: the FMU handles each
    state event itself and calls the callback there (intermediateUpdateTime = the event time,
    canReturnEarly true, no variable access offered). The event times are those of Event Mode's
    early returns, exactly, and so is the trajectory: the layer makes the same model calls (the
    step from the event to the same end point, the event update) as an importer's Event Mode loop
    (t_end = t_e + (t_end - t_e) exactly: Sterbenz, every event lies after 0.05 s)."""
    rows_e, early_e, _, _ = _run_cs_events(new3, "event")
    rows_c, early_c, calls, inst = _run_cs_events(new3, "callback")
    assert early_c == []  # never asked to return early: it does not
    assert [c[0] for c in calls] == [e[0] for e in early_e]
    # (time, intermediateVariableSetRequested, intermediateVariableGetAllowed, -, canReturnEarly):
    # no variable access is offered (requiredIntermediateVariables are refused), early return is
    assert all(c[1] is False and c[2] is False and c[4] is True for c in calls), calls[:3]
    assert np.array_equal(rows_c, rows_e)
    assert len(_friction_events(inst.texts())) == len(calls)


def test_intermediate_update_early_return_requested_at_the_first_event(new3):
    """The callback sets earlyReturnRequested at the first event: fmi3DoStep returns there
    (earlyReturn, lastSuccessfulTime = that event's time, no eventHandlingNeeded without Event
    Mode: the event is already handled), the instance's time is the event's, and stepping on from
    there gives the run that never returned early, bit for bit (the next step starts from the same
    state, handled event included, towards the same end point)."""
    rows_c, _, calls_c, _ = _run_cs_events(new3, "callback")
    rows_r, early_r, calls_r, inst = _run_cs_events(new3, "callback", request_at={0})
    assert len(early_r) == 1
    last, ev, t_read, _ = early_r[0]
    assert last == calls_r[0][0] == calls_c[0][0] and t_read == last and not ev
    assert [c[0] for c in calls_r] == [c[0] for c in calls_c]  # every event still reported once
    assert np.array_equal(rows_r, rows_c)


# ----------------------------------------------------------------- 5. bad input, call sequences

ILLEGAL = "illegal call sequence"


def _refused_in_error_state(inst):
    """The calls FMI 3.0 does not allow in the Error state, each refused with fmi3Error and the
    call-sequence message (nothing changes: the instance stays in the Error state)."""
    vr = (c_uint32 * 1)(inst.vr["pose.z"])
    v = (c_double * 1)()
    calls = {
        "fmi3EnterInitializationMode": (c_bool(False), c_double(0), c_double(0), c_bool(False), c_double(0)),
        "fmi3ExitInitializationMode": (),
        "fmi3GetFloat64": (vr, 1, v, 1),
        "fmi3SetFloat64": ((c_uint32 * 1)(U_VR + 1), 1, (c_double * 1)(1.0), 1),
        "fmi3GetInt64": ((c_uint32 * 1)(inst.vr["cs.method"]), 1, (c_int64 * 1)(), 1),
        "fmi3Terminate": (),
        "fmi3GetFMUState": (byref(c_void_p()),),
        "fmi3GetDirectionalDerivative": (vr, 1, (c_uint32 * 1)(U_VR + 1), 1, (c_double * 1)(1.0), 1, v, 1),
        "fmi3GetNumberOfEventIndicators": (byref(c_size_t()),),
        "fmi3EvaluateDiscreteStates": (),
    }
    if inst.kind == "CS":
        calls["fmi3DoStep"] = (c_double(0), c_double(1e-3), c_bool(True), byref(c_bool()), byref(c_bool()),
                               byref(c_bool()), byref(c_double()))
        calls["fmi3EnterStepMode"] = ()
    else:
        calls["fmi3EnterEventMode"] = ()
        calls["fmi3EnterContinuousTimeMode"] = ()
        calls["fmi3GetContinuousStates"] = ((c_double * 30)(), 30)
    for fn, args in calls.items():
        n = len(inst.messages)
        assert inst.call(fn, *args) == ERROR, fn
        assert len(inst.messages) == n + 1 and inst.messages[-1][0] == ERROR
        assert inst.last().startswith(f"{fn}: {ILLEGAL}") and inst.last().endswith("in Error"), inst.last()


@pytest.mark.parametrize("kind", ["CS", "ME"])
def test_illegal_call_sequence_error_state_and_reset(new3, kind):
    inst = new3(kind)
    first = "fmi3DoStep" if kind == "CS" else "fmi3EnterContinuousTimeMode"
    args = ((c_double(0), c_double(1e-3), c_bool(True), byref(c_bool()), byref(c_bool()), byref(c_bool()),
             byref(c_double())) if kind == "CS" else ())
    assert inst.call(first, *args) == ERROR  # before initialization
    assert inst.last().startswith(f"{first}: {ILLEGAL}") and inst.last().endswith("in Instantiated"), inst.last()
    assert inst.messages[-1][1] == "logStatusError"
    _refused_in_error_state(inst)
    # accepted in the Error state: fmi3SetDebugLogging (this implementation), fmi3Reset
    assert inst.call("fmi3SetDebugLogging", c_bool(True), 0, None) == OK
    assert inst.call("fmi3Reset") == OK
    inst.init()
    if kind == "CS":
        inst.set_u([2.0, 0, 0, -1.0, 0, 0])
        for k in range(20):
            assert inst.st_do_step(k * 1e-3, 1e-3)[0] == OK
        # the same as a fresh instance
        fresh = new3(kind, name="fresh")
        fresh.init()
        fresh.set_u([2.0, 0, 0, -1.0, 0, 0])
        for k in range(20):
            fresh.st_do_step(k * 1e-3, 1e-3)
        assert np.array_equal(inst.get(*EV_OUT), fresh.get(*EV_OUT))
    else:
        assert np.all(np.isfinite(inst.derivatives()))


def test_error_state_left_by_setting_an_fmu_state(new3):
    """FMI 3.0: from the Error state fmi3SetFMUState brings the instance back to the state's mode
    (here StepComplete at t = 10 ms), and it continues as if no error had happened."""
    a, b = new3("CS", name="a"), new3("CS", name="b")
    for i in (a, b):
        i.init()
        i.set_u([3.0, -2.0, 0, 0, 0, 0])
        for k in range(10):
            i.st_do_step(k * 1e-3, 1e-3)
    s, t_s = a.fmu.getFMUState(), a.fmu.getFloat64([TIME_VR])
    assert t_s == [pytest.approx(0.01, abs=1e-15)]
    assert a.st_do_step(0.5, 1e-3)[0] == ERROR  # not the FMU's time: fmi3Error
    assert "is not the FMU's time" in a.last()
    assert a.st_get_f64([a.vr["pose.z"]], 1)[0] == ERROR and a.last().endswith("in Error")
    # accepted in the Error state (this implementation): the serialization functions and
    # fmi3FreeFMUState; the state set is the one read back from the bytes
    size = c_size_t()
    assert a.call("fmi3SerializedFMUStateSize", s, byref(size)) == OK and size.value > 100
    buf = (ctypes.c_uint8 * size.value)()
    assert a.call("fmi3SerializeFMUState", s, buf, size) == OK
    s2 = c_void_p()
    assert a.call("fmi3DeserializeFMUState", buf, size, byref(s2)) == OK
    assert a.call("fmi3FreeFMUState", byref(s)) == OK and not s.value
    assert a.call("fmi3SetFMUState", s2) == OK
    assert a.fmu.getFloat64([TIME_VR]) == t_s
    for i in (a, b):
        for k in range(10, 20):
            assert i.st_do_step(k * 1e-3, 1e-3)[0] == OK
    assert np.array_equal(a.get(*EV_OUT), b.get(*EV_OUT))
    a.fmu.freeFMUState(s2)


def _error_then_reset(inst, status, needle):
    """A refused call: fmi3Error, the message, the Error state; fmi3Reset leaves it."""
    assert status == ERROR, inst.messages[-2:]
    assert needle in inst.last(), inst.last()
    assert inst.messages[-1][:2] == (ERROR, "logStatusError")
    assert inst.st_get_f64([TIME_VR], 1)[0] == ERROR
    assert ILLEGAL in inst.last() and inst.last().endswith("in Error"), inst.last()
    assert inst.call("fmi3Reset") == OK
    inst.init()


def test_array_value_counts_and_layer_variables(new3):
    inst = new3("CS")
    inst.init()
    u = [1.0, -2.0, 3.0, -4.0, 5.0, -6.0]
    inst.set_u(u)
    assert inst.fmu.getFloat64([U_VR], nValues=6) == u
    # the whole inputs: arrays u, F_ext, M_ext in one call = 12 values
    assert inst.fmu.getFloat64([U_VR, F_EXT_VR, M_EXT_VR], nValues=12) == u + [0.0] * 6
    # nValues not matching: 6-element u with nValues 1 (only 1 value of room: nothing written)
    st, _ = inst.st_get_f64([U_VR], 1)
    _error_then_reset(inst, st, "fmi3GetFloat64: the value references hold 6 values, nValues is 1")
    _error_then_reset(inst, inst.st_set_f64([U_VR], [0.0] * 7), "the value references hold 6 values, nValues is 7")
    _error_then_reset(inst, inst.st_set_f64([U_VR, F_EXT_VR], [0.0] * 6),
                      "the value references hold 9 values, nValues is 6")
    # the event indicators and time are the layer's: read only
    _error_then_reset(inst, inst.st_set_f64([EI_VR0 + 4], [0.0]),
                      f"fmi3SetFloat64: value reference {EI_VR0 + 4} is an event indicator: it cannot be set")
    _error_then_reset(inst, inst.st_set_f64([TIME_VR], [1.0]),
                      "fmi3SetFloat64: value reference 0 is time, the independent variable: it cannot be set")
    _error_then_reset(inst, inst.st_set_f64([inst.vr["pose.z"]], [0.0]), "pose.z is calculated by the model")


@pytest.mark.parametrize("value", [float("nan"), float("inf")])
def test_non_finite_input_refused(new3, value):
    """An element of the array named by its FMI 2.0 (scalar) name; refused as a whole: after a
    reset and initialisation all of u is the start value (not applied, and FMI 3.0's Error state
    in between)."""
    inst = new3("CS")
    inst.init()
    st = inst.st_set_f64([U_VR], [1.0, 2.0, value, 0, 0, 0])
    _error_then_reset(inst, st, f"value {value:g} for u[3] is not finite; not applied")
    assert inst.fmu.getFloat64([U_VR], nValues=6) == [0.0] * 6


def test_fixed_parameters_only_before_initialization_ends(new3):
    inst = new3("CS")
    inst.fmu.setFloat64([inst.vr["m"]], [60.0])  # Instantiated: yes
    inst.fmu.enterInitializationMode(startTime=0.0)
    inst.fmu.setFloat64([inst.vr["m"]], [55.0])  # Initialization Mode: yes
    inst.fmu.exitInitializationMode()
    assert inst.get("m")[0] == 55.0
    _error_then_reset(inst, inst.st_set_f64([inst.vr["m"]], [70.0]),
                      "fmi3SetFloat64: m is a fixed parameter: it can only be set before initialization ends")
    assert inst.get("m")[0] == 50.0  # reset: the start value
    st = inst.call("fmi3SetInt32", (c_uint32 * 1)(inst.vr["frictionModel"]), 1, (c_int32 * 1)(1), 1)
    _error_then_reset(inst, st, "frictionModel is a fixed parameter: it can only be set before initialization ends")
    # tunable: the solver parameters between steps
    inst.fmu.setFloat64([inst.vr["cs.rtol"]], [1e-8])
    assert inst.get("cs.rtol")[0] == 1e-8


def test_enumeration_is_int64_integer_parameter_is_int32(new3):
    inst = new3("CS")
    inst.init()
    m = inst.vr["cs.method"]
    assert inst.fmu.getInt64([m]) == [1]  # auto
    inst.fmu.setInt64([m], [4])  # tunable: bdf
    assert inst.fmu.getInt64([m]) == [4]
    assert inst.fmu.getInt32([inst.vr["frictionModel"]]) == [2]
    v = (c_int32 * 1)()
    st = inst.call("fmi3GetInt32", (c_uint32 * 1)(m), 1, v, 1)
    _error_then_reset(inst, st, "fmi3GetInt32: cs.method is not an Integer variable of this kind")
    st = inst.call("fmi3GetInt64", (c_uint32 * 1)(inst.vr["frictionModel"]), 1, (c_int64 * 1)(), 1)
    _error_then_reset(inst, st, "fmi3GetInt64: frictionModel is not an Enumeration variable of this kind")
    st = inst.call("fmi3SetInt64", (c_uint32 * 1)(m), 1, (c_int64 * 1)(7), 1)
    _error_then_reset(inst, st, "invalid parameter cs.method: 7 is not 1 (auto)")
    st = inst.call("fmi3SetInt64", (c_uint32 * 1)(m), 1, (c_int64 * 1)(1 << 40), 1)
    _error_then_reset(inst, st, "is out of the range of the enumeration; not applied")
    assert inst.fmu.getInt64([m]) == [1]


@pytest.mark.parametrize("kind", ["CS", "ME"])
def test_wrong_instantiation_token_gives_null_with_a_message(unz3, kind):
    from fmpy.fmi3 import FMU3Model, FMU3Slave
    d, md = unz3
    msgs = []
    cls = FMU3Slave if kind == "CS" else FMU3Model
    f = cls(guid="{00000000-0000-0000-0000-000000000000}", unzipDirectory=d, modelIdentifier=MODEL_ID,
            instanceName="bad")
    with pytest.raises(Exception, match="Failed to instantiate FMU"):  # fmpy: NULL returned
        f.instantiate(logMessage=lambda env, st, cat, m: msgs.append((int(st), cat.decode(), m.decode())))
    fn = "fmi3InstantiateCoSimulation" if kind == "CS" else "fmi3InstantiateModelExchange"
    assert len(msgs) == 1 and msgs[0][:2] == (ERROR, "logStatusError")
    assert msgs[0][2].startswith(f"{fn}: instantiationToken does not match"), msgs


def test_scheduled_execution_and_unsupported_instantiations_give_null(unz3):
    from fmpy.fmi3 import FMU3ScheduledExecution, FMU3Slave
    d, md = unz3
    msgs = []
    log = lambda env, st, cat, m: msgs.append((int(st), m.decode()))  # noqa: E731
    se = FMU3ScheduledExecution(guid=md.guid, unzipDirectory=d, modelIdentifier=MODEL_ID, instanceName="se")
    with pytest.raises(Exception, match="Failed to instantiate FMU"):
        se.instantiate(logMessage=log)
    assert len(msgs) == 1 and msgs[0][0] == ERROR
    assert msgs[0][1].startswith("fmi3InstantiateScheduledExecution: ") and "no Scheduled Execution" in msgs[0][1]
    # requiredIntermediateVariables: no variable access in the callback, so refused
    cs = FMU3Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=MODEL_ID, instanceName="cs")
    with pytest.raises(Exception, match="Failed to instantiate FMU"):
        cs.instantiate(logMessage=log, earlyReturnAllowed=True, requiredIntermediateVariables=[U_VR],
                       intermediateUpdate=lambda *a: None)
    assert "requiredIntermediateVariables are not supported" in msgs[-1][1]


def test_clock_and_configuration_functions_are_errors(new3):
    inst = new3("CS")
    inst.init()
    vr = (c_uint32 * 1)(inst.vr["pose.z"])
    cases = [
        ("fmi3GetClock", (vr, 1, (c_bool * 1)()), "is not a Clock variable (this FMU has none)"),
        ("fmi3SetClock", (vr, 1, (c_bool * 1)()), "is not a Clock variable (this FMU has none)"),
        ("fmi3GetIntervalDecimal", (vr, 1, (c_double * 1)(), (c_int32 * 1)()), "this FMU has no clocks"),
        ("fmi3SetIntervalDecimal", (vr, 1, (c_double * 1)()), "this FMU has no clocks"),
        ("fmi3GetShiftDecimal", (vr, 1, (c_double * 1)()), "this FMU has no clocks"),
        ("fmi3ActivateModelPartition", (c_uint32(1), c_double(0.0)), "no Scheduled Execution interface"),
        ("fmi3EnterConfigurationMode", (), "this FMU has no structural parameters"),
        ("fmi3GetNumberOfVariableDependencies", (c_uint32(1), byref(c_size_t())), "not provided"),
    ]
    for fn, args, needle in cases:
        _error_then_reset(inst, inst.call(fn, *args), needle)
        assert inst.messages[-2][2].startswith(f"{fn}: "), inst.messages[-3:]


def test_terminate_reset_and_run_again(new3):
    """fmi3Terminate, the results still readable, no more steps; fmi3Reset: the start values
    (inputs, time, at rest at pose0), and a second run gives the first one's results bit for bit."""
    inst = new3("CS")

    def run():
        inst.init()
        assert inst.fmu.getFloat64([TIME_VR, U_VR], nValues=7) == [0.0] * 7
        assert inst.get("pose.z")[0] == pytest.approx(0.6, abs=1e-12)
        inst.set_u([2.5, 0, -1.0, 0, 0, 0.5])
        for k in range(30):
            assert inst.st_do_step(k * 2e-3, 2e-3)[0] == OK
        return inst.get(*EV_OUT), inst.fmu.getFloat64([TIME_VR])[0]

    first, t1 = run()
    assert inst.call("fmi3Terminate") == OK
    assert np.array_equal(inst.get(*EV_OUT), first)  # readable in Terminated
    assert inst.st_do_step(t1, 2e-3)[0] == ERROR
    assert inst.last().startswith(f"fmi3DoStep: {ILLEGAL}") and inst.last().endswith("in Terminated")
    assert inst.call("fmi3Reset") == OK  # from the Error state that followed
    assert inst.call("fmi3Reset") == OK  # and in Instantiated
    again, t2 = run()
    assert np.array_equal(again, first) and t1 == t2 == pytest.approx(0.06)


# ------------------------------------------------------------------------------------ 6. FMU state

def _bytes(buf):
    return ctypes.cast(ctypes.create_string_buffer(buf, len(buf)), ctypes.POINTER(ctypes.c_uint8))


def _stepper(inst, t0, n, h=2e-3, u=None):
    """n steps of h from t0, the time accumulated as harness.CSInstance.step does (t += h), so
    that an FMI 2.0 instance stepped alongside sees the same communication points to the bit."""
    rows, t = [], t0
    if u is not None:
        inst.set_u(u)
    for _ in range(n):
        st = inst.st_do_step(t, h)
        assert st[0] == OK, (st, inst.messages[-2:])
        t += h
        rows.append(inst.get(*EV_OUT))
    return np.array(rows)


def test_fmu_state_round_trip_is_bit_for_bit(new3):
    a = new3("CS")
    a.init()
    _stepper(a, 0.0, 25, u=[3.0, -2.0, 0, 1.0, 0, 0])  # into the motion, modes changed
    s, t_s = a.fmu.getFMUState(), a.fmu.getFloat64([TIME_VR])[0]
    first = _stepper(a, t_s, 20, u=[0, 0, 4.0, 0, -3.0, 0])
    a.fmu.setFMUState(s)
    assert a.fmu.getFloat64([TIME_VR]) == [t_s]
    assert a.fmu.getFloat64([U_VR], nValues=6) == [3.0, -2.0, 0, 1.0, 0, 0]  # the inputs are state
    again = _stepper(a, t_s, 20, u=[0, 0, 4.0, 0, -3.0, 0])
    assert np.array_equal(first, again)
    a.fmu.freeFMUState(s)


def test_serialized_state_continues_identically_in_a_fresh_instance(new3):
    a = new3("CS", name="a")
    a.init(params={"pose0.gamma": 0.05})
    _stepper(a, 0.0, 30, u=[0, 2.5, 0, 0, 0, 0])
    s = a.fmu.getFMUState()
    blob = a.fmu.serializeFMUState(s)
    assert int.from_bytes(blob[:4], "little") == 0x53504653  # "SPFS", the format of both FMUs
    b = new3("CS", name="b")  # fresh, never initialised
    sb = b.fmu.deserializeFMUState(blob)
    b.fmu.setFMUState(sb)
    assert b.fmu.serializeFMUState(sb) == blob  # the round trip of the bytes
    t = a.fmu.getFloat64([TIME_VR])[0]
    assert b.fmu.getFloat64([TIME_VR]) == [t]
    ra, rb = _stepper(a, t, 30), _stepper(b, t, 30)
    assert np.array_equal(ra, rb)
    assert b.get("pose0.gamma")[0] == 0.05


def test_damaged_buffers_are_refused_with_a_clear_message(new3):
    a = new3("CS")
    a.init()
    _stepper(a, 0.0, 5, u=[1.0, 0, 0, 0, 0, 0])
    s = a.fmu.getFMUState()
    blob = a.fmu.serializeFMUState(s)
    cases = {
        "corrupted": (blob[:100] + bytes([blob[100] ^ 0xFF]) + blob[101:], "checksum mismatch"),
        "truncated": (blob[:-10], "truncated or padded"),
        "garbage": (b"\x00" * len(blob), "bad magic"),
        "too short": (blob[:8], "bad magic or too short"),
    }
    for name, (buf, needle) in cases.items():
        st = a.call("fmi3DeserializeFMUState", _bytes(buf), len(buf), byref(c_void_p()))
        assert st == ERROR, name
        assert a.last().startswith("fmi3DeserializeFMUState: ") and needle in a.last(), (name, a.last())
    # whatever the refusal did to the instance, FMI 3.0's way back works: set a good state
    assert a.call("fmi3SetFMUState", s) == OK
    _stepper(a, a.fmu.getFloat64([TIME_VR])[0], 5)
    a.fmu.freeFMUState(s)


def test_fmi2_buffer_is_accepted_and_continues_identically(fmu_path, new3):
    """Same model, same format ("SPFS" version 4, same sizes, Co-Simulation): an FMI 2.0 FMU's
    serialized state is accepted by the FMI 3.0 FMU (measured) and continues exactly as the FMI
    2.0 instance does; and back. A state the other standard has no mode for is refused cleanly:
    an FMI 3.0 CS instance in Event Mode, read by the FMI 2.0 FMU."""
    a2 = CSInstance(fmu_path, "a2")
    try:
        a2.initialize(params={"pose0.z": 0.62})
        a2.set_named({"u[2]": 2.5, "u[5]": -1.5})
        for _ in range(30):
            a2.step(2e-3)
        blob2 = a2.fmu.serializeFMUstate(a2.fmu.getFMUstate())
        b3 = new3("CS", name="b3")
        st = b3.call("fmi3DeserializeFMUState", _bytes(blob2), len(blob2),
                     byref(s3 := c_void_p()))
        assert st == OK, b3.messages[-1:]
        assert b3.call("fmi3SetFMUState", s3) == OK
        assert b3.fmu.getFloat64([TIME_VR]) == [pytest.approx(a2.time, abs=1e-15)]
        r3 = _stepper(b3, a2.time, 30)
        r2 = []
        for _ in range(30):
            a2.step(2e-3)
            r2.append(a2.get(*EV_OUT))
        assert np.array_equal(r3, np.array(r2))
        # and back: the FMI 3.0 state into a fresh FMI 2.0 instance
        blob3 = b3.fmu.serializeFMUState(b3.fmu.getFMUState())
        c2 = CSInstance(fmu_path, "c2")
        try:
            c2.fmu.setFMUstate(c2.fmu.deSerializeFMUstate(blob3))
            c2.time = a2.time
            rc = []
            for _ in range(10):
                c2.step(2e-3)
                rc.append(c2.get(*EV_OUT))
            assert np.array_equal(np.array(rc), _stepper(b3, a2.time, 10))
            # an Event Mode state: no such mode in FMI 2.0 Co-Simulation
            e3 = new3("CS", name="e3", event_mode=True, early_return=True)
            e3.fmu.enterInitializationMode(startTime=0.0)
            e3.fmu.exitInitializationMode()  # Event Mode
            blob_ev = e3.fmu.serializeFMUState(e3.fmu.getFMUState())
            from fmpy.fmi1 import FMICallException
            with pytest.raises(FMICallException) as e:
                c2.fmu.deSerializeFMUstate(blob_ev)
            assert e.value.status == ERROR
            assert "mode word 4 is not a mode of a Co-Simulation instance" in c2.texts()[-1], c2.texts()[-1]
        finally:
            c2.free()
    finally:
        a2.free()


# --------------------------------------------------------------------------- 7. derivatives

@pytest.fixture
def me_pair(fmu_path, new3):
    """The same point in an FMI 2.0 and an FMI 3.0 ME instance: smooth friction (every piston
    slides, so no derivative is trivially zero), inputs and state offsets (2e-3 of each state's
    nominal, as tests/test_win64.py) from a fixed-seed generator."""
    rng = np.random.default_rng(19)
    u = rng.uniform(-3.0, 3.0, 6)
    f_ext = rng.uniform(-20.0, 20.0, 3)
    m3 = new3("ME")
    m3.fmu.setInt32([m3.vr["frictionModel"]], [1])
    m3.init()
    m2 = Instance(fmu_path, "m2")
    m2.fmu.setInteger([m2.vr["frictionModel"]], [1])
    m2.initialize()
    md3 = m3.md
    nominal = np.array([float(d.variable.derivative.nominal or 1.0) for d in md3.derivatives])
    x = m3.states() + rng.uniform(-1, 1, len(nominal)) * 2e-3 * nominal
    m3.set_u(u)
    m3.fmu.setFloat64([F_EXT_VR], list(f_ext))
    m3.set_states(x)
    m2.set_named(dict(zip(U_NAMES, u)))
    m2.set_named({f"F_ext[{k}]": v for k, v in zip((1, 2, 3), f_ext)})
    m2.set_states(x)
    try:
        yield m2, m3
    finally:
        m2.free()


def _jacobian_refs(md3):
    states = [d.variable.derivative.valueReference for d in md3.derivatives]
    ders = [d.variable.valueReference for d in md3.derivatives]
    vr = {v.name: v.valueReference for v in md3.modelVariables}
    outputs = [vr[n] for n in ("pose.z", "pose.gamma", "leg[1].F", "leg[3].p_p", "leg[5].theta_B", "mdot_supply")]
    return states, ders + outputs


def test_directional_derivatives_equal_fmi2(me_pair):
    """Same point, same seeds: the FMI 3.0 layer expands the array u into its elements and calls
    the model's directional derivative as the FMI 2.0 layer does: bit for bit. The derivatives
    themselves first (the point is the same)."""
    m2, m3 = me_pair
    assert np.array_equal(m2.derivatives(), m3.derivatives())
    states, unknowns = _jacobian_refs(m3.md)
    rng = np.random.default_rng(7)
    for _ in range(3):
        w = rng.standard_normal(len(states) + 6)
        j3 = m3.fmu.getDirectionalDerivative(unknowns, states + [U_VR], list(w))
        j2 = m2.fmu.getDirectionalDerivative(unknowns, states + [m2.vr[n] for n in U_NAMES], list(w))
        assert np.all(np.isfinite(j3)) and np.max(np.abs(j3)) > 0
        assert np.array_equal(j3, j2)


def test_adjoint_derivatives_are_the_transpose(me_pair):
    """v . (J w) against (J^T v) . w, for unknowns = the 30 derivatives and 6 outputs, knowns =
    the 30 states and the array u. The adjoint is assembled from one directional derivative per
    known element, J w is one directional derivative along w: two central-difference
    linearisations with different perturbations (model_plant.c: along the seed, the known that is
    largest relative to its nominal moves by 1e-6 of its nominal). Their difference is the
    quotients' rounding, eps / 1e-6 ~ 2e-10, plus truncation O(h^2) ~ 1e-12, relative to each
    row's scale (|J| |w|)_i, provided the seed moves every known comparably to its nominal: w_j =
    nominal_j N(0, 1). (With seeds in raw units the pressures, nominal 1e5 Pa, move by ~1e-8 Pa
    and a pressure row, leg[3].p_p, is resolved to 1e-4 only: the FMU's documented scaling, the
    same in FMI 2.0, not a layer matter.) v_i = N(0, 1) / (|J| |w|)_i weighs every row alike, so no
    row is swamped by the 1e6-sized pressure-rate rows in S = sum |v_i| |J_ij| |w_j|.
    Measured: per row <= 1.7e-9, the scalar identity <= 8.7e-11 of S. Bounds 1e-7 per row (60x the
    measured, 500x the estimate: the forward kinematics inside each evaluation converges to
    rounding, not exactly) and 1e-8 of S; a transposed or mis-indexed adjoint is off by O(1).
    Beside it, J^T v equals v^T J assembled here from the same per-element directional
    derivatives, to the rounding of the sum (1e-13 of sum |v_i J_ij|; measured 1.7e-16)."""
    _, m3 = me_pair
    states, unknowns = _jacobian_refs(m3.md)
    nk, nu = len(states) + 6, len(unknowns)
    cols = []
    for j in range(len(states)):
        cols.append(m3.fmu.getDirectionalDerivative(unknowns, [states[j]], [1.0]))
    for j in range(6):
        cols.append(m3.fmu.getDirectionalDerivative(unknowns, [U_VR], list(np.eye(6)[j])))
    J = np.array(cols).T  # nu x nk
    assert J.shape == (nu, nk) and np.all(np.isfinite(J)) and np.count_nonzero(J) > 100
    known_nominal = np.r_[[float(d.variable.derivative.nominal or 1.0) for d in m3.md.derivatives], np.ones(6)]
    rng = np.random.default_rng(11)
    for _ in range(4):
        w = rng.standard_normal(nk) * known_nominal
        row_scale = np.abs(J) @ np.abs(w)
        assert np.all(row_scale > 0)
        v = rng.standard_normal(nu) / row_scale
        Jw = np.array(m3.fmu.getDirectionalDerivative(unknowns, states + [U_VR], list(w)))
        JTv = np.array(m3.fmu.getAdjointDerivative(unknowns, states + [U_VR], list(v), nSensitivity=nk))
        assert np.all(np.abs(Jw - J @ w) <= 1e-7 * row_scale), np.max(np.abs(Jw - J @ w) / row_scale)
        S = np.abs(v) @ np.abs(J) @ np.abs(w)
        assert abs(v @ Jw - JTv @ w) < 1e-8 * S, abs(v @ Jw - JTv @ w) / S
        assert np.allclose(JTv, v @ J, rtol=0, atol=1e-13 * np.max(np.abs(v) @ np.abs(J)))


# --------------------------------------------------------- 8. event indicators and time as variables

def test_event_indicators_and_time_as_variables(me_pair, new3):
    m2, m3 = me_pair
    z = m3.event_indicators()
    assert np.all(np.isfinite(z))
    assert m3.fmu.getFloat64(list(range(EI_VR0, EI_VR0 + N_EI))) == list(z)
    nz2 = m2.md.numberOfEventIndicators
    z2 = (c_double * nz2)()
    m2.fmu.getEventIndicators(z2, nz2)
    assert nz2 == N_EI and np.array_equal(np.array(z2), z)  # the FMI 2.0 FMU's, at the same point
    # mixed with model variables and arrays in one call: the layer splits it correctly
    mixed = [m3.vr["pose.z"], EI_VR0 + 18, U_VR, TIME_VR, EI_VR0, m3.vr["leg[2].F"]]
    got = m3.fmu.getFloat64(mixed, nValues=11)
    want = ([m3.get("pose.z")[0], z[18]] + m3.fmu.getFloat64([U_VR], nValues=6) + [0.0, z[0]]
            + [m3.get("leg[2].F")[0]])
    assert got == want
    # time: the instance's time (ME: fmi3SetTime)
    m3.fmu.setTime(0.123)
    assert m3.fmu.getFloat64([TIME_VR]) == [0.123]
    # Co-Simulation: the time reached by fmi3DoStep
    c = new3("CS")
    c.init()
    c.set_u([1.0, 0, 0, 0, 0, 0])
    t = 0.0
    for h in (1e-3, 2.5e-3, 7e-3):
        st, _, _, _, last = c.st_do_step(t, h)
        t += h
        assert st == OK and c.fmu.getFloat64([TIME_VR]) == [last] == [t]


# ------------------------------------------------------------------ the end of the model's domain

@pytest.mark.parametrize("mode", ["plain", "event"])
def test_end_of_the_domain_is_a_warning_with_terminate_simulation(new3, mode):
    """The paper valve (valveModel = 1) held fully open empties a chamber at ~0.22 s: the end of
    the model's domain, which no smaller step cures (docs/model.md 11). FMI 3.0, fmi3DoStep: the
    FMU ends the simulation with terminateSimulation = true, lastSuccessfulTime the time reached,
    the outputs those of that time; this FMU returns fmi3Warning and logs why (FMI 2.0 says it with
    fmi2Discard and fmi2Terminated, tests/test_cosimulation.py). A further fmi3DoStep is refused
    with fmi3Discard and terminateSimulation; an earlier FMU state set back goes on. With Event
    Mode and early return too (the steps end at the end stops' events on the way)."""
    a = new3("CS", early_return=True, event_mode=(mode == "event"))
    a.init(int_params={"valveModel": 1}, event_mode=(mode == "event"))
    a.set_u([10.0, 0, 0, 0, 0, 0])
    saved = a.fmu.getFMUState()
    t, target = 0.0, 0.01
    for _ in range(400):  # 40 communication steps and their early returns
        n_msgs = len(a.messages)
        st, ev, term, early, last = a.st_do_step(t, target - t)
        if st != OK or term:
            break
        t = last
        if ev:
            a.fmu.enterEventMode()
            assert not a.fmu.updateDiscreteStates()[1]
            a.fmu.enterStepMode()
        if not early:
            target += 0.01
    else:
        raise AssertionError("the domain's end was not reached in 0.4 s")
    new = a.messages[n_msgs:]
    assert (st, term) == (WARNING, True), (
        f"fmi3DoStep at the end of the domain returned status {st}, terminateSimulation {term}, "
        f"lastSuccessfulTime {last!r}; messages {new}")
    assert 0.2 < last < 0.25 and t <= last < target and early  # earlyReturnAllowed: it says so
    assert [m[0] for m in new] == [WARNING]
    assert new[0][2].startswith(f"fmi3DoStep: the simulation ends at t = {last:.9g} s, the last successful time "
                                "(terminateSimulation)") and "end of the model's domain" in new[0][2], new
    assert a.fmu.getFloat64([TIME_VR]) == [last]
    assert np.all(np.isfinite(a.get(*EV_OUT)))  # the outputs at lastSuccessfulTime
    st, _, term, _, _ = a.st_do_step(last, 0.01)
    assert (st, term) == (2, True) and "the simulation ended at t = " in a.last()  # fmi3Discard
    a.fmu.setFMUState(saved)
    assert a.st_do_step(0.0, 0.01)[0] == OK
    a.fmu.freeFMUState(saved)


def test_fmpy_ends_at_the_domain_end_like_fmi2(fmu_path, fmu3):
    """The same through plain fmpy.simulate_fmu (CS): it stops at the end of the domain, with the
    FMI 2.0 FMU's results row for row. (The last row's time stamp differs: fmpy stamps an FMI 3.0
    step that ended the simulation with the communication point it asked for unless earlyReturn is
    set, which it may not be without earlyReturnAllowed; lastSuccessfulTime is the FMI 2.0 one.)"""
    import fmpy
    s2 = np.array([(0.0, 10.0), (1.0, 10.0)], dtype=[("time", float), ("u[1]", float)])
    s3 = np.zeros(2, dtype=[("time", float), ("u", float, (6,))])
    s3["time"], s3["u"][:, 0] = [0.0, 1.0], 10.0
    kw = dict(stop_time=0.5, output_interval=1e-3, start_values={"valveModel": 1}, output=EV_OUT)
    r2 = fmpy.simulate_fmu(str(fmu_path), input=s2, **kw)
    r3 = fmpy.simulate_fmu(str(fmu3), input=s3, **kw)
    assert 0.2 < r2["time"][-1] < 0.25 and len(r3) == len(r2)
    assert np.array_equal(r3["time"][:-1], r2["time"][:-1]) and 0 <= r3["time"][-1] - r2["time"][-1] <= 1e-3 + 1e-12
    for n in EV_OUT:
        assert np.array_equal(r3[n], r2[n]), n



@pytest.fixture(scope="module")
def rebuilt3(fmu3, tmp_path_factory):
    """The FMI 3.0 FMU unzipped with its x86_64-linux binary rebuilt from sources/ by
    fmpy.build.build_platform_binary, which reads sources/buildDescription.xml and adds only
    sources/ as include directory."""
    from fmpy import extract
    from fmpy.build import build_platform_binary

    d = tmp_path_factory.mktemp("rebuilt3") / "unzipped"
    extract(str(fmu3), str(d))
    so = d / "binaries" / "x86_64-linux" / "StewartPneumatic.so"
    so.unlink()
    build_platform_binary(str(d.resolve()))
    assert so.exists()
    return d.resolve()


@pytest.mark.parametrize("fmi_type", ["ModelExchange", "CoSimulation"])
def test_fmi3_sources_build_with_fmpy_and_give_the_same_results(fmu3, rebuilt3, fmi_type):
    """sources/ are self-contained: the rebuilt FMU simulates like the shipped one. Same compiler
    and C library, so 1e-9 relative leaves room only for the optimisation levels (as for FMI 2.0
    in test_fmu_structure.py); measured: bit-identical."""
    from fmpy import simulate_fmu

    sig = np.zeros(2, dtype=[("time", float), ("u", float, (6,))])
    sig["time"] = [0.0, 0.3]
    sig["u"][:, 0] = 2.0
    names = ["pose.z", "leg[1].d", "leg[1].p_p", "leg[1].F"]
    kw = dict(fmi_type=fmi_type, stop_time=0.3, output_interval=0.01, relative_tolerance=1e-8, input=sig,
              output=names)
    a = simulate_fmu(str(fmu3), **kw)
    b = simulate_fmu(str(rebuilt3), **kw)
    for n in names:
        scale = 1.0 + np.max(np.abs(a[n]))
        assert np.max(np.abs(a[n] - b[n])) <= 1e-9 * scale, n
    assert np.max(np.abs(a["leg[1].d"] - a["leg[1].d"][0])) > 1e-3  # the input moved the leg
