"""Bad input never crashes the host: each case gets a clear message through the FMI logger and
the right status, and the instance stays usable where FMI allows."""
import numpy as np
import pytest

from harness import FMICallException, Instance

ERROR, DISCARD, WARNING = 3, 2, 1


@pytest.fixture
def inst(fmu_path):
    i = Instance(fmu_path)
    yield i
    i.free()


def _exit_init_fails(inst, params, *, inputs=None):
    inst.fmu.setupExperiment(startTime=0.0)
    inst.set_named(params)
    inst.fmu.enterInitializationMode()
    if inputs:
        inst.set_named(inputs)
    with pytest.raises(FMICallException) as e:
        inst.fmu.exitInitializationMode()
    assert e.value.status == ERROR
    return inst.texts()[-1]


@pytest.mark.parametrize("name,value,needle", [
    ("m", 0.0, "invalid parameter m:"),
    ("m", -5.0, "invalid parameter m:"),
    ("d_max", 0.5, "invalid parameter d_max:"),   # d_max <= d_min
    ("V_0p", 0.0, "invalid parameter V_0p:"),
    ("V_0n", -1e-6, "invalid parameter V_0n:"),
    ("p_m", 0.0, "invalid parameter p_m:"),
    ("A_pn", 0.0, "invalid parameter A_pn:"),
    ("T_s", -1.0, "invalid parameter T_s:"),
    ("F_s0", 10.0, "invalid parameter F_s0:"),    # below F_c0 = 20 N
    ("I_zz", 10.0, "invalid parameter I_xx:"),    # violates the triangle inequality
    ("theta_A", 2.2, "invalid parameter theta_A:"),
])
def test_non_physical_parameter_is_rejected_at_exit_initialization(inst, name, value, needle):
    msg = _exit_init_fails(inst, {name: value})
    assert msg.startswith("fmi2ExitInitializationMode: ") and needle in msg, msg
    # the instance stays usable: fix the parameter and initialise
    start = next(v.start for v in inst.md.modelVariables if v.name == name)
    inst.set_named({name: float(start)})
    inst.fmu.exitInitializationMode()


def test_unreachable_pose0_names_the_leg(inst):
    msg = _exit_init_fails(inst, {"pose0.z": 1.2})
    assert "pose0 is unreachable: leg 1" in msg and "outside the stroke" in msg, msg


def test_pose0_needing_impossible_pressure_is_rejected(inst):
    # a 30 kN downward load needs |p_d| beyond 2 p_m in some leg
    msg = _exit_init_fails(inst, {}, inputs={"F_ext[3]": -3e4})
    assert "pose0 is unreachable: leg" in msg and "pressure difference" in msg, msg


@pytest.mark.parametrize("value", [float("nan"), float("inf"), float("-inf")])
def test_non_finite_input_is_rejected_and_not_applied(inst, value):
    inst.initialize()
    inst.set_named({"u[2]": 1.5})
    with pytest.raises(FMICallException) as e:
        inst.set_named({"u[2]": value})
    assert e.value.status == ERROR
    assert "for u[2] is not finite; not applied" in inst.texts()[-1]
    assert inst.get("u[2]")[0] == 1.5
    assert np.all(np.isfinite(inst.derivatives()))


def test_non_finite_parameter_is_rejected(inst):
    with pytest.raises(FMICallException):
        inst.set_named({"k_rod": float("nan")})
    assert "for k_rod is not finite" in inst.texts()[-1]


def test_negative_chamber_pressure_is_discarded(inst):
    inst.initialize()
    x = inst.states()
    # leg 4: p_d > 2 (p_m + p_atm) -> p_n < -p_atm, beyond even the continuous extension of the
    # equations past the domain's end (docs/model.md 11)
    x[5 * 3 + 0] = 1.1e6
    inst.set_states(x)
    with pytest.raises(FMICallException) as e:
        inst.derivatives()
    assert e.value.status == DISCARD
    assert "leg 4: chamber pressure p_n" in inst.texts()[-1] and "far beyond the end" in inst.texts()[-1]
    # outputs of that state are refused too, with the same reason
    with pytest.raises(FMICallException):
        inst.get("pose.z")
    # back inside the domain, the instance works again
    x[5 * 3 + 0] = 0.0
    inst.set_states(x)
    assert np.all(np.isfinite(inst.derivatives()))


def test_leg_length_outside_range_is_discarded(inst):
    inst.initialize()
    x = inst.states()
    x[5 * 1 + 3] = 1.0  # leg 2 longer than d_max + margin
    inst.set_states(x)
    with pytest.raises(FMICallException) as e:
        inst.derivatives()
    assert e.value.status == DISCARD
    assert "leg[2].d = 1 m is outside the physical range" in inst.texts()[-1]


def test_inconsistent_leg_lengths_fail_forward_kinematics(inst):
    inst.initialize()
    x = inst.states()
    for i, d in enumerate([0.54, 0.86, 0.54, 0.86, 0.54, 0.86]):
        x[5 * i + 3] = d
    inst.set_states(x)
    with pytest.raises(FMICallException) as e:
        inst.derivatives()
    assert e.value.status == DISCARD
    msg = inst.texts()[-1]
    assert "forward kinematics" in msg, msg


def test_non_finite_state_is_refused(inst):
    inst.initialize()
    x = inst.states()
    x[7] = float("nan")
    with pytest.raises(FMICallException):
        inst.set_states(x)
    assert "state leg[2].x_pos_dot = nan is not finite; not applied" in inst.texts()[-1]


@pytest.mark.parametrize("call", ["derivatives", "exit", "newDiscreteStates", "get_output"])
def test_calls_out_of_sequence_are_refused(inst, call):
    with pytest.raises(FMICallException) as e:
        if call == "derivatives":
            inst.derivatives()                       # before initialisation
        elif call == "exit":
            inst.fmu.exitInitializationMode()        # never entered
        elif call == "newDiscreteStates":
            inst.fmu.newDiscreteStates()
        else:
            inst.get("pose.z")                       # getReal in Instantiated
    assert e.value.status == ERROR
    assert "illegal call sequence: not allowed in Instantiated" in inst.texts()[-1]
    inst.initialize()                                # and still usable afterwards
    assert np.max(np.abs(inst.derivatives())) < 1e-8


def test_fixed_parameter_cannot_change_after_initialization(inst):
    inst.initialize()
    with pytest.raises(FMICallException):
        inst.set_named({"m": 60.0})
    assert "m is a fixed parameter" in inst.texts()[-1]
    assert inst.get("m")[0] == 50.0


def test_calculated_variables_cannot_be_set(inst):
    inst.initialize()
    with pytest.raises(FMICallException):
        inst.set_named({"pose.z": 0.5})
    assert "pose.z is calculated by the model" in inst.texts()[-1]


def test_unknown_value_reference(inst):
    inst.initialize()
    with pytest.raises(FMICallException):
        inst.fmu.getReal([99999])
    assert "unknown value reference 99999" in inst.texts()[-1]


def test_wrong_guid_refuses_instantiation(fmu_path):
    from fmpy.fmi2 import FMU2Model
    i = Instance(fmu_path)
    other = FMU2Model(guid="{not-this-fmu}", unzipDirectory=i.dir, modelIdentifier="StewartPneumatic",
                      instanceName="x")
    with pytest.raises(Exception, match="Failed to instantiate"):
        other.instantiate(callbacks=i._callbacks)
    assert "GUID does not match" in i.texts()[-1]
    i.free()


def _accept(inst, x):
    inst.set_states(x)
    inst.derivatives()
    inst.fmu.completedIntegratorStep()


def test_end_stop_warns_once_per_excursion(inst):
    inst.initialize()
    x0 = inst.states()
    x = x0.copy()
    x[5 * 2 + 1] = -1e-4          # leg 3 piston 0.1 mm into its lower stop
    for _ in range(3):
        _accept(inst, x)
    warn = [m for m in inst.messages if m[0] == WARNING and "end stop" in m[2]]
    assert len(warn) == 1 and "leg 3 piston at its lower end stop" in warn[0][2]
    _accept(inst, x0)             # leaves the stop
    _accept(inst, x)              # a second excursion: a second warning
    warn = [m for m in inst.messages if m[0] == WARNING and "end stop" in m[2]]
    assert len(warn) == 2


def test_joint_angle_limit_warns_once_per_excursion(fmu_path):
    """Without the joint stops (jointModel = 1) a limit is warned about once per excursion; with
    them (the default) a joint beyond its limit is in contact, an event (tests/test_joint_stops.py)."""
    inst = Instance(fmu_path)
    inst.fmu.setInteger([inst.vr["jointModel"]], [1])
    inst.initialize(params={"theta_A_max": 0.4})   # home legs lean about 0.5 rad
    warn = [m for m in inst.messages if m[0] == WARNING and "joint angle beyond its limit" in m[2]]
    assert len(warn) == 6                          # one per leg, logged when the excursion starts
    x = inst.states()
    _accept(inst, x)
    _accept(inst, x)
    warn = [m for m in inst.messages if m[0] == WARNING and "joint angle" in m[2]]
    assert len(warn) == 6
    inst.free()


def test_instances_are_independent(fmu_path):
    """Two instances in one process, interleaved, give what each gives alone."""
    a, b = Instance(fmu_path, "a"), Instance(fmu_path, "b")
    a.initialize(params={"m": 40.0})
    b.initialize(params={"pose0.z": 0.65, "pose0.gamma": 0.1})
    xa, xb = a.states(), b.states()
    a.set_named({"u[1]": 3.0})
    b.set_named({"u[4]": -2.0})
    da, db = a.derivatives(), b.derivatives()
    # alone
    c = Instance(fmu_path, "c")
    c.initialize(params={"m": 40.0})
    c.set_named({"u[1]": 3.0})
    assert np.array_equal(c.states(), xa) and np.array_equal(c.derivatives(), da)
    c.free()
    d = Instance(fmu_path, "d")
    d.initialize(params={"pose0.z": 0.65, "pose0.gamma": 0.1})
    d.set_named({"u[4]": -2.0})
    assert np.array_equal(d.states(), xb) and np.array_equal(d.derivatives(), db)
    d.free()
    a.free()
    b.free()
