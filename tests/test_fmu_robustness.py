"""Regressions of issue 13 (found by the fuzz harness, tests/fuzz/): an FMU state of the other
interface, forged fields of a serialized state, calls whose work ran away near the edge of the
model's domain, and non-finite values returned with fmi2OK. Each test failed on the code before
the fix (checked against that build) and names what it guards."""
import ctypes
import struct
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from harness import CSInstance, FMICallException, Instance

ERROR, DISCARD = 3, 2
LAST_SUCCESSFUL_TIME, TERMINATED = 2, 3  # fmi2StatusKind

# Wall time of one fmi2DoStep that runs into the edge of the domain or out of its budget. Design
# bound 50 ms (the evaluation budget: about 65 ms at worst); measured (bench/bench_budget.py, idle
# machine, eb1cc84) maxima 0.3-4.1 ms at the edge of the domain, 53 ms for the stiff stop's
# exhausted evaluation budget; under load (load average 11) up to 155 ms; asserted 10x the design
# bound so that a loaded CI machine does not flake. Before: 11-20 s.
CALL_BOUND_S = 0.5


def _fnv1a(data):
    h = 2166136261
    for byte in data:
        h = ((h ^ byte) * 16777619) & 0xFFFFFFFF
    return h


class StateBuffer:
    """A serialized FMU state as the FMU writes it (fmu_src/model_plant.c, format versions 1 to 5), with
    the offsets of its fields, to forge one field and re-seal the checksum as a hostile host
    could (the format is documented in the sources)."""

    def __init__(self, blob):
        self.b = bytearray(blob)
        self.version = struct.unpack_from("<I", self.b, 4)[0]
        if self.version in (1, 2):  # magic, version, length, n_params, n_states, type (2: + valveModel)
            n_par, n_x = struct.unpack_from("<II", self.b, 12)
            n_ipar, n_in, n_legs, hdr = self.version, 12, 6, 24
        else:  # 3 to 5: magic, version, length, type, sizes (params, int params, inputs, states, legs, solver)
            n_par, n_ipar, n_in, n_x, n_legs, n_sol = struct.unpack_from("<6I", self.b, 16)
            hdr = 40
        o, self.off = hdr, {}
        # per leg: piston mode, end-stop flags, (5: the joint stops' flags,) the two warning flags
        leg_ints = 7 if self.version >= 5 else 5
        layout = [("mode", 4), ("time", 8), ("params", 8 * n_par), ("int_params", 4 * n_ipar),
                  ("inputs", 8 * n_in), ("legs", 4 * leg_ints * n_legs), ("x", 8 * n_x), ("fk_pose", 48),
                  ("fk_valid", 4), ("init_valid", 4)]
        if self.version >= 4:  # + the solver parameters, cs.method and the integrator's carry
            layout += [("solver", 8 * n_sol), ("cs_method", 4), ("h_next", 8), ("active", 4), ("hold", 4),
                       ("expl_rhs", 4), ("backoff", 4), ("jac_valid", 4), ("jac_age", 4),
                       ("jac_modes", 4 * (leg_ints - 2) * n_legs), ("J", 8 * n_x * n_x)]
        for name, size in layout:
            self.off[name] = o
            o += size
        self.n = {"params": n_par, "inputs": n_in}

    def find_f64(self, region, value):
        """Offset of the one double equal to value in a region (params or inputs)."""
        base = self.off[region]
        hits = [base + 8 * k for k in range(self.n[region])
                if struct.unpack_from("<d", self.b, base + 8 * k)[0] == value]
        assert len(hits) == 1, (region, value, hits)
        return hits[0]

    def set_i32(self, off, v):
        struct.pack_into("<i", self.b, off, v)

    def set_f64(self, off, v):
        struct.pack_into("<d", self.b, off, v)

    def get_f64(self, off):
        return struct.unpack_from("<d", self.b, off)[0]

    def sealed(self):
        b = bytearray(self.b)
        struct.pack_into("<I", b, len(b) - 4, _fnv1a(b[:-4]))
        return bytes(b)


def _cs_running(fmu_path):
    a = CSInstance(fmu_path)
    a.initialize()
    a.set_named({"u[1]": 0.123456789, "u[2]": -1.5})
    for _ in range(20):
        a.step(1e-3)
    return a


def _do_step(fmu, t, h):
    """fmi2DoStep through ctypes, for an ME instance too (fmpy's FMU2Model has no doStep)."""
    f = fmu.dll.fmi2DoStep
    f.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
    f.restype = ctypes.c_int
    return f(fmu.component, t, h, 1)


# ---- finding 1: an FMU state of the other interface -------------------------------------------

def test_cs_state_is_refused_by_an_me_instance(fmu_path):
    """Before: accepted, the ME instance then believed it was in StepComplete and fmi2DoStep
    dereferenced the CS integrator it does not have (NULL write, host process killed)."""
    a = _cs_running(fmu_path)
    m = Instance(fmu_path)
    m.initialize()
    s = a.fmu.getFMUstate()
    with pytest.raises(FMICallException) as e:
        m.fmu.setFMUstate(s)
    assert e.value.status == ERROR
    assert "it is the state of a Co-Simulation instance, this one is Model Exchange" in m.texts()[-1], m.texts()[-1]
    assert _do_step(m.fmu, 0.0, 1e-3) == ERROR          # an ME instance is never in StepComplete
    assert "illegal call sequence" in m.texts()[-1]
    assert np.all(np.isfinite(m.derivatives()))         # and is unchanged
    # the other way round
    sm = m.fmu.getFMUstate()
    with pytest.raises(FMICallException):
        a.fmu.setFMUstate(sm)
    assert "it is the state of a Model Exchange instance, this one is Co-Simulation" in a.texts()[-1]
    a.step(1e-3)
    for inst, st in ((a, s), (m, sm)):
        inst.fmu.freeFMUstate(st)
        inst.free()


def test_me_buffer_forged_to_step_complete_is_refused(fmu_path):
    m = Instance(fmu_path)
    m.initialize()
    buf = StateBuffer(m.fmu.serializeFMUstate(m.fmu.getFMUstate()))
    buf.set_i32(buf.off["mode"], 1 << 6)  # MODE_STEP, StepComplete
    with pytest.raises(FMICallException) as e:
        m.fmu.deSerializeFMUstate(buf.sealed())
    assert e.value.status == ERROR
    assert "mode word 64 is not a mode of a Model Exchange instance" in m.texts()[-1], m.texts()[-1]
    m.free()


# ---- finding 3: every field of a deserialized state is checked ----------------------------------

def _forge_slip(buf, a):
    buf.set_i32(buf.off["legs"], 2)             # leg 1: slip, lower, upper, warning flags


def _forge_contact(buf, a):
    buf.set_i32(buf.off["legs"] + 4, 7)


def _forge_state_nan(buf, a):
    buf.set_f64(buf.off["x"], float("nan"))     # leg[1].p_d


def _forge_state_inf(buf, a):
    buf.set_f64(buf.off["x"] + 8 * 8, float("-inf"))  # leg[2].d


def _forge_input_nan(buf, a):
    buf.set_f64(buf.find_f64("inputs", 0.123456789), float("nan"))


def _forge_fk_nan(buf, a):
    buf.set_f64(buf.off["fk_pose"] + 8 * 2, float("nan"))


def _forge_a_pn(buf, a, keep_init=True):
    off = buf.find_f64("params", a.get("A_pn")[0])
    buf.set_f64(off, -buf.get_f64(off))
    if not keep_init:  # the check must not depend on the (forgeable) initialisation flag
        buf.set_i32(buf.off["init_valid"], 0)


def _forge_d_min(buf, a, keep_init=True):
    d_min, d_max = a.get("d_min", "d_max")
    buf.set_f64(buf.find_f64("params", d_min), d_max)
    if not keep_init:
        buf.set_i32(buf.off["init_valid"], 0)


def _forge_solver(buf, a):
    assert buf.get_f64(buf.off["init_valid"] + 4) == a.get("cs.rtol")[0]  # the solver parameters follow
    buf.set_f64(buf.off["init_valid"] + 4, 5.0)


def _forge_mode_cont(buf, a):
    buf.set_i32(buf.off["mode"], 1 << 3)        # ContinuousTimeMode on a CS instance


def _forge_time(buf, a):
    buf.set_f64(buf.off["time"], float("inf"))


FORGED = [
    ("piston mode", _forge_slip, "piston mode of leg 1 is 2, not -1, 0 or +1"),
    ("contact flag", _forge_contact, "end-stop contact flags of leg 1 are 7"),
    ("NaN state", _forge_state_nan, "state leg[1].p_d = nan is not finite"),
    ("inf state", _forge_state_inf, "state leg[2].d = -inf is not finite"),
    ("NaN input", _forge_input_nan, "value nan for u[1] is not finite"),
    ("NaN FK warm start", _forge_fk_nan, "forward-kinematics warm start pose[2] = nan is not finite"),
    ("negative A_pn", _forge_a_pn, "invalid parameter A_pn"),
    ("negative A_pn, init flag 0", lambda b, a: _forge_a_pn(b, a, False), "invalid parameter A_pn"),
    ("d_min = d_max", _forge_d_min, "invalid parameter d_max: d_max must be greater than d_min"),
    ("d_min = d_max, init flag 0", lambda b, a: _forge_d_min(b, a, False),
     "invalid parameter d_max: d_max must be greater than d_min"),
    ("cs.rtol out of range", _forge_solver, "invalid parameter cs.rtol: 5 is out of range"),
    ("ME mode on CS", _forge_mode_cont, "mode word 8 is not a mode of a Co-Simulation instance"),
    ("infinite time", _forge_time, "time inf is not finite"),
]


def _forged_buffer_is_refused(a, buf, forge, needle):
    """The re-sealed, unchanged buffer is accepted (so a refusal is the field's, not the
    checksum's); forged by `forge` and re-sealed it is refused with fmi2Error and a message
    containing `needle`; the instance is then unchanged and usable."""
    a.fmu.setFMUstate(a.fmu.deSerializeFMUstate(buf.sealed()))
    forge(buf, a)
    with pytest.raises(FMICallException) as e:
        a.fmu.deSerializeFMUstate(buf.sealed())
    assert e.value.status == ERROR
    msg = a.texts()[-1]
    assert msg.startswith("fmi2DeSerializeFMUstate: FMU state refused: ") and needle in msg, msg
    a.step(1e-3)
    a.free()


@pytest.mark.parametrize("name,forge,needle", FORGED, ids=[f[0] for f in FORGED])
def test_forged_field_of_a_serialized_state_is_refused_naming_it(fmu_path, name, forge, needle):
    a = _cs_running(fmu_path)
    _forged_buffer_is_refused(a, StateBuffer(a.fmu.serializeFMUstate(a.fmu.getFMUstate())), forge, needle)


def _set_field(name, value, f64=False):
    def forge(buf, a):
        (buf.set_f64 if f64 else buf.set_i32)(buf.off[name], value)
    return forge


def _forge_jac_flag(buf, flag):
    """The Jacobian's flag forged, its entries (read only when the flag is 1) cut out and the
    length patched, so that the buffer is consistent but for the flag."""
    buf.set_i32(buf.off["jac_valid"], flag)
    del buf.b[buf.off["J"]:buf.off["J"] + 8 * 30 * 30]
    struct.pack_into("<I", buf.b, 8, len(buf.b))


# the Co-Simulation method and the integrator's carry (issue 9's fields, in format versions 4 and 5)
FORGED_CARRY = [
    ("cs.method 9", "auto", _set_field("cs_method", 9), "cs.method 9 is not one of 1..4"),
    ("NaN carried step", "auto", _set_field("h_next", float("nan"), True),
     "the carried step size nan is not finite and >= 0"),
    ("negative carried step", "explicit", _set_field("h_next", -1e-3, True),
     "the carried step size -0.001 is not finite and >= 0"),
    ("auto active method 4", "auto", _set_field("active", 4), "auto's active method 4 is not 0, 2"),
    ("auto hold 51", "auto", _set_field("hold", 51), "auto's state (hold 51,"),
    ("auto backoff 7", "auto", _set_field("backoff", 7), "backoff 7) is out of range"),
    ("Jacobian flag 2", "implicit", lambda b, a: _forge_jac_flag(b, 2), "the cached Jacobian's flag 2"),
    ("Jacobian mode 3", "implicit", _set_field("jac_modes", 3),
     "the modes of the cached Jacobian: piston mode of leg 1 is 3"),
    ("NaN Jacobian entry", "implicit", lambda b, a: b.set_f64(b.off["J"] + 8 * 31, float("nan")),
     "the cached Jacobian's entry (2, 2) = nan is not finite"),
]


@pytest.mark.parametrize("name,method,forge,needle", FORGED_CARRY, ids=[f[0] for f in FORGED_CARRY])
def test_forged_carry_of_a_serialized_state_is_refused_naming_it(fmu_path, name, method, forge, needle):
    """The integrator's carry is checked field by field like the rest (sp_check_carry): the
    method, auto's state within the ranges its rule produces, a finite non-negative carried step,
    the Jacobian's flag, its modes and finite entries."""
    a = CSInstance(fmu_path)
    a.initialize(int_params={"cs.method": {"auto": 1, "explicit": 2, "implicit": 3}[method]})
    a.set_named({"u[1]": 0.5, "u[2]": -1.5})
    for _ in range(20):
        a.step(1e-3)
    blob = a.fmu.serializeFMUstate(a.fmu.getFMUstate())
    buf = StateBuffer(blob)
    assert buf.version == 5
    if method == "implicit":  # there is a cached Jacobian to forge
        assert struct.unpack_from("<i", buf.b, buf.off["jac_valid"])[0] == 1
        assert len(buf.b) == buf.off["J"] + 8 * 30 * 30 + 4
    _forged_buffer_is_refused(a, buf, forge, needle)


def test_old_format_version_is_refused_naming_the_versions(fmu_path):
    a = _cs_running(fmu_path)
    buf = StateBuffer(a.fmu.serializeFMUstate(a.fmu.getFMUstate()))
    # 1: before valveModel; 2: before the integrator carry (issue 9) and the interface and sizes
    # (issue 13); 3: either of the two alone; 4: before the joint stops' contact flags (issue 28)
    for old in (1, 2, 3, 4):
        buf.set_i32(4, old)
        with pytest.raises(FMICallException):
            a.fmu.deSerializeFMUstate(buf.sealed())
        assert f"format version {old} is not supported (this FMU reads and writes version 5 only)" in a.texts()[-1]
    a.free()


# ---- finding 2: a call's work is bounded --------------------------------------------------------

def _paper_valve(a):
    """The paper's ideal flow-source valve (valveModel = 1, issue 8), the one that drives a chamber
    pressure to zero; before the physical valve exists it is the only valve."""
    return {"valveModel": 1} if "valveModel" in a.vr else None


def _step_until_discard(a, h, n):
    times, last_good = [], None
    for _ in range(n):
        last_good = a.time
        t0 = time.perf_counter()
        try:
            a.step(h)
        except FMICallException as e:
            times.append(time.perf_counter() - t0)
            return e.status, times, last_good
        times.append(time.perf_counter() - t0)
    return None, times, last_good


def test_held_valve_step_returns_within_the_bound_and_terminates(fmu_path):
    """Valve 1 held at -10 V (paper valve, 10 ms steps): chamber p of leg 1 empties at
    t = 0.2078 s. Before: the step across it ran 11-14 s and then returned fmi2Discard with
    terminated false (fmpy.simulate_fmu retried it forever)."""
    a = CSInstance(fmu_path)
    a.initialize(int_params=_paper_valve(a))
    a.set_named({"u[1]": -10.0})
    status, times, last_good = _step_until_discard(a, 0.01, 100)
    assert status == DISCARD
    assert max(times) < CALL_BOUND_S, times[-3:]
    msg = a.texts()[-1]
    assert "fmi2Terminated is true" in msg and "end of the model's domain: leg 1 chamber pressure p_p" in msg, msg
    assert a.fmu.getBooleanStatus(TERMINATED)
    assert a.fmu.getRealStatus(LAST_SUCCESSFUL_TIME) == pytest.approx(last_good)
    # a smaller step does not get past the point either, and also returns at once
    a.time = last_good
    status, times, _ = _step_until_discard(a, 1e-3, 20)
    assert status == DISCARD and max(times) < CALL_BOUND_S and a.fmu.getBooleanStatus(TERMINATED)
    a.free()


def test_huge_external_force_step_returns_within_the_bound(fmu_path):
    """1e7 N on the platform: one 1 ms step ran for seconds before."""
    a = CSInstance(fmu_path)
    a.initialize(int_params=_paper_valve(a))
    a.set_named({"F_ext[3]": 1e7})
    status, times, _ = _step_until_discard(a, 1e-3, 10)
    assert status == DISCARD and max(times) < CALL_BOUND_S, times
    assert a.fmu.getBooleanStatus(TERMINATED)
    a.free()


def test_collapsed_internal_step_at_the_edge_of_the_domain_terminates(fmu_path):
    """A soft end stop (k_stop = 1 N/m) lets valve 1 at +10 V push the leg to the end of its
    length range (0.865 m) at t = 0.317 s; CVODE's step collapses to 1e-12 s there and it gives
    up with a convergence failure, not a right-hand-side failure and before the domain indicator's
    root: the collapse rule (docs/model.md 12) makes it terminal. Before: terminated false, so
    fmpy.simulate_fmu would retry the step forever."""
    a = CSInstance(fmu_path)
    a.initialize(params={"k_stop": 1.0})
    a.set_named({"u[1]": 10.0})
    status, times, last_good = _step_until_discard(a, 0.01, 60)
    assert status == DISCARD and max(times) < CALL_BOUND_S, times[-3:]
    assert "leg[1].d = 0.865 m is outside the physical range" in a.texts()[-1], a.texts()[-1]
    assert a.fmu.getBooleanStatus(TERMINATED)
    assert a.fmu.getRealStatus(LAST_SUCCESSFUL_TIME) == pytest.approx(last_good)
    a.free()


def test_work_budget_runs_out_with_a_curable_discard(fmu_path):
    """An internal step bound of 1e-7 s asks for 1e7 steps in a 1 s communication step: the
    budget runs out (fmi2Discard, not terminated: a smaller step succeeds) in bounded time."""
    a = CSInstance(fmu_path)
    a.initialize()
    a.set_named({"u[3]": 1.0, "cs.h_max": 1e-7})
    t0 = time.perf_counter()
    with pytest.raises(FMICallException) as e:
        a.step(1.0)
    dt = time.perf_counter() - t0
    assert e.value.status == DISCARD and "work budget exhausted" in a.texts()[-1], a.texts()[-1]
    # SP_MAX_STEPS_PER_CALL = 5000 internal steps: measured 1.1 s under load (load average 11 on
    # 2 cores; bench/bench_budget.py), against minutes for the 1e7 steps asked for; loose bound
    assert dt < 8.0, dt
    assert not a.fmu.getBooleanStatus(TERMINATED)
    a.step(1e-4)  # a smaller step is done (1000 steps of h_max)
    a.free()


@pytest.mark.parametrize("params, needle", [
    ({"k_rod": 1e308}, "the platform on the rods"),  # the fuzz finding: 6 k_rod overflows
    ({"k_rod": 1e15}, "sqrt(M_p / (k_rod + k_stop + k_air))"),
    ({"k_stop": 1e14}, "the piston on its springs, sqrt(M_p / (k_rod + k_stop + k_air))"),
    ({"M_p": 1e-4}, "the piston's damping time, M_p / (b + c_rod + c_stop)"),
    ({"c_stop": 1e8}, "the piston's damping time, M_p / (b + c_rod + c_stop)"),
])
def test_parameters_too_stiff_to_integrate_are_refused_naming_them(fmu_path, params, needle):
    """Fuzz finding (tests/fuzz/regressions/k_rod_1e308_budget_in_seconds): k_rod = 1e308 was
    accepted, and every 1 ms fmi2DoStep then spent its whole budget of 5000 internal steps (600 ms
    in the release build, 2-3 s sanitized) before a curable fmi2Discard. A parameter set whose
    fastest time scale is below SP_TAU_MIN = 1e-6 s is now refused where parameters are checked,
    with the time scale and its parameters named; the instance stays usable."""
    a = CSInstance(fmu_path)
    with pytest.raises(FMICallException) as e:
        a.initialize(params=params)
    assert e.value.status == ERROR
    msg = a.texts()[-1]
    assert "fastest time scale" in msg and needle in msg and "below the 1e-06 s" in msg, msg
    a.fmu.reset()  # the instance stays usable: the defaults initialise
    a.initialize()
    a.step(1e-3)
    a.free()


def test_stiff_impact_step_is_bounded_in_model_evaluations(fmu_path):
    """k_stop = 1e11 N/m (tau = 3.2e-6 s, accepted): valves 1 and 2 at +-10 V drive the pistons
    into their end stops and the platform into its joint stops. A 1 ms step across an end-stop
    impact needs 16 000 to more than 20 000 model evaluations (CVODE with a new Jacobian every few
    steps; about 3 us each here) within its 3663-step budget: the work budget in evaluations
    (SP_MAX_EVALS_PER_CALL = 20 000) stops the first that needs more (measured t = 0.455 s with the
    joint stops; 0.268 s without them, when the platform, unheld, let leg 1 reach its end stop
    sooner), with a curable fmi2Discard that names the evaluations, and 0.25 ms steps carry it."""
    a = CSInstance(fmu_path)
    a.initialize(params={"k_stop": 1e11}, inputs={"u[1]": 10.0, "u[2]": -10.0})
    status, times, last_good = _step_until_discard(a, 1e-3, 600)
    assert status == DISCARD and max(times) < CALL_BOUND_S, times[-3:]
    msg = a.texts()[-1]
    assert "work budget exhausted" in msg and "model evaluations" in msg, msg
    assert 0.2 < last_good < 0.5, last_good  # the impact
    assert not a.fmu.getBooleanStatus(TERMINATED)
    a.time = last_good
    for _ in range(40):  # 10 ms past the point of the discard, at a quarter of the step
        a.step(2.5e-4)
    a.free()


def test_simulate_fmu_returns_at_the_edge_of_the_domain(fmu_path, tmp_path):
    """fmpy.simulate_fmu (Co-Simulation) stops at fmi2Terminated instead of retrying the failed
    step forever (run in a subprocess, so that a hang fails the test)."""
    script = tmp_path / "run.py"
    script.write_text(textwrap.dedent(f"""
        import numpy as np
        from fmpy import simulate_fmu, read_model_description
        md = read_model_description({str(fmu_path)!r})
        names = {{v.name for v in md.modelVariables}}
        sv = {{"u[1]": -10.0}}
        if "valveModel" in names:
            sv["valveModel"] = 1
        sig = np.array([(0.0, -10.0), (1.0, -10.0)], dtype=[("time", float), ("u[1]", float)])
        r = simulate_fmu({str(fmu_path)!r}, stop_time=1.0, output_interval=0.01, start_values=sv,
                         output=["leg[1].p_p"])
        print("END", r["time"][-1], np.isfinite(r["leg[1].p_p"]).all())
    """))
    p = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    end = [line for line in p.stdout.splitlines() if line.startswith("END")]
    assert end, p.stdout
    _, t_end, finite = end[0].split()
    assert 0.19 < float(t_end) < 0.21 and finite == "True", end


# ---- finding 4: no non-finite value with fmi2OK -----------------------------------------------

@pytest.mark.parametrize("value", [float("inf"), float("-inf"), float("nan")])
def test_non_finite_continuous_state_is_refused(fmu_path, value):
    m = Instance(fmu_path)
    m.initialize()
    x0 = m.states()
    x = x0.copy()
    x[3] = value
    f = m.fmu.dll.fmi2SetContinuousStates
    assert f(m.fmu.component, (ctypes.c_double * m.nx)(*x), ctypes.c_size_t(m.nx)) == ERROR
    assert "state leg[1].d = " in m.texts()[-1] and "is not finite; not applied" in m.texts()[-1], m.texts()[-1]
    assert np.array_equal(m.states(), x0)
    m.free()


def test_overflowing_directional_derivative_is_discarded(fmu_path):
    m = Instance(fmu_path)
    m.initialize()
    der = [m.vr[f"der(leg[{i}].p_d)"] for i in range(1, 7)]
    # 1.7e308 / nominal (0.7 m) overflows already; 1e306 m on a leg length gives a platform
    # acceleration (rod stiffness / mass ~ 4e4 1/s^2 per m) beyond the largest double
    der = [m.vr[f"der(leg[{i}].d_dot)"] for i in range(1, 7)]
    for seed, needle in [(1.7e308, "the seed overflows"), (1e306, "is not finite (it overflows for this seed)")]:
        with pytest.raises(FMICallException) as e:
            m.fmu.getDirectionalDerivative(der, [m.vr["leg[1].d"]], [seed])
        assert e.value.status == DISCARD
        assert needle in m.texts()[-1], m.texts()[-1]
    # linear in the seed: a large finite seed gives the scaled derivative
    d1 = np.array(m.fmu.getDirectionalDerivative(der, [m.vr["leg[1].x_pos_dot"]], [1.0]))
    d2 = np.array(m.fmu.getDirectionalDerivative(der, [m.vr["leg[1].x_pos_dot"]], [1e250]))
    assert np.all(np.isfinite(d2))
    np.testing.assert_allclose(d2, 1e250 * d1, rtol=1e-12)  # same perturbation, exact scaling
    m.free()
