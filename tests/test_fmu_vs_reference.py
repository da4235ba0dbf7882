"""The FMU (C, Newton-Euler) against the independent Python reference (Lagrangian, scipy):
kinematics, derivatives at random states, and trajectories simulated by fmpy (CVODE) and by
scipy's Radau on the same piecewise-constant inputs."""
import numpy as np
import pytest
from fmpy import simulate_fmu

import reference as ref
from harness import INPUT_NAMES, Instance, held_input_signal
from stewartpneumatic import simulate_held

# These tests are of the core model (smooth friction, docs/model.md 7): the hybrid stick-slip
# model is compared in test_fmu_vs_reference_hybrid.py.
SMOOTH = {"frictionModel": 1}
P = ref.load_params(**SMOOTH)
RNG_SEED = 20261214


def random_pose(rng):
    return np.array([*rng.uniform(-0.08, 0.08, 2), rng.uniform(0.55, 0.68), *rng.uniform(-0.15, 0.15, 3)])


def random_state(rng):
    """A state near the kinematic manifold: legs from IK of a random pose, leg rates from a
    random twist, rods deflected by up to 0.1 mm (rod forces up to 200 N), random pressures."""
    q = random_pose(rng)
    d, _, _ = ref.ik(P, q)
    dd = ref.jacobian(P, q) @ rng.uniform(-0.3, 0.3, 6)
    x = np.zeros(30)
    for i in range(6):
        x[5 * i:5 * i + 5] = [rng.uniform(-3e5, 3e5), d[i] - P["d_min"] + rng.uniform(-1e-4, 1e-4),
                              dd[i] + rng.uniform(-0.01, 0.01), d[i], dd[i]]
    return q, x


@pytest.fixture(scope="module")
def inst(smooth_me):
    return smooth_me


def test_forward_kinematics_matches_reference_pose(inst):
    """Leg lengths from the reference IK of random poses: the FMU's FK returns the pose. FK is
    converged to 1e-12 m on the legs and cond(J) ~ 6, so 1e-10 (m, rad) is a safe bound."""
    rng = np.random.default_rng(RNG_SEED)
    x0 = inst.states()
    for _ in range(100):
        q = random_pose(rng)
        x = x0.copy()
        x[3::5] = ref.ik(P, q)[0]
        x[4::5] = 0.0
        inst.set_states(x)
        got = inst.get("pose.x", "pose.y", "pose.z", "pose.alpha", "pose.beta", "pose.gamma")
        assert np.max(np.abs(got - q)) < 1e-10


def test_derivatives_and_outputs_match_reference(inst):
    """200 random states and inputs (valves beyond saturation, external wrench). The two
    implementations compute the platform by different routes (Newton-Euler vs Lagrangian with
    Christoffel symbols), so they agree to rounding, not bit for bit: measured worst relative
    difference 8e-14 on d_ddot; 1e-10 relative to the largest derivative of the same kind leaves
    room for other random draws while catching any modelling difference (a missing Coriolis
    term is ~1e-3 relative here)."""
    rng = np.random.default_rng(RNG_SEED + 1)
    out_names = ([f"pose.{n}" for n in ("x", "y", "z", "alpha", "beta", "gamma")]
                 + [f"vel[{k}]" for k in (1, 2, 3)] + [f"omega[{k}]" for k in (1, 2, 3)]
                 + [f"leg[{i}].{n}" for i in range(1, 7) for n in ("d", "F", "p_p", "p_n", "theta_A", "theta_B")])
    for _ in range(200):
        _, x = random_state(rng)
        u = rng.uniform(-12, 12, 6)
        F_ext, M_ext = rng.uniform(-100, 100, 3), rng.uniform(-20, 20, 3)
        inst.set_named(dict(zip(INPUT_NAMES, [*u, *F_ext, *M_ext])))
        inst.set_states(x)
        a = inst.derivatives().reshape(6, 5)
        b = ref.derivatives(P, x, u, F_ext, M_ext).reshape(6, 5)
        scale = np.max(np.abs(b), axis=0)
        assert np.all(np.max(np.abs(a - b), axis=0) <= 1e-10 * scale), (a - b) / scale
        o = ref.outputs(P, x)
        got = inst.get(*out_names)
        want = np.array([o[n] for n in out_names])
        # outputs: 1e-9 absolute covers rounding of forces ~1e3 N and pressures ~1e5 Pa
        # relative, and FK residuals on poses
        assert np.all(np.abs(got - want) <= 1e-9 * np.maximum(1.0, np.abs(want))), \
            [(n, g, w) for n, g, w in zip(out_names, got, want) if abs(g - w) > 1e-9 * max(1, abs(w))]
    inst.set_named(dict(zip(INPUT_NAMES, [0.0] * 12)))


def test_initial_equilibrium_matches_reference(fmu_path):
    """Tilted, offset c.g., external wrench: the FMU's initial state equals the reference's
    (same equations, different linear solvers: 1e-9 relative) and is at rest."""
    params = {"pose0.x": 0.02, "pose0.beta": -0.1, "pose0.gamma": 0.12, "c_B[1]": 0.03, "c_B[3]": 0.05}
    inputs = {"F_ext[2]": 40.0, "M_ext[1]": -8.0}
    i = Instance(fmu_path)
    i.fmu.setInteger([i.vr["frictionModel"]], [1])
    i.initialize(params=params, inputs=inputs)
    x = i.states()
    want = ref.initial_state(ref.load_params(**params, **SMOOTH), F_ext=(0, 40.0, 0), M_ext=(-8.0, 0, 0))
    assert np.allclose(x, want, rtol=1e-9, atol=1e-12)
    dx = i.derivatives()
    # at rest: accelerations are rounding of ~1e3 N forces over ~1 kg (< 1e-8 m/s^2)
    assert np.max(np.abs(dx)) < 1e-8
    i.free()


# ---- trajectories ------------------------------------------------------------------------

DT = 1e-3
RTOL = 1e-8


def _scenario(name):
    t = np.round(np.arange(0.0, 0.5 + DT / 2, DT), 12)
    U = np.zeros((len(t), 12))
    params = {}
    if name == "valve steps":
        U[:, 0] = np.where(t >= 0.1, 2.0, 0.0)
        U[:, 3] = np.where(t >= 0.2, -1.5, 0.0)
        U[:, 5] = np.where(t >= 0.3, 12.0, 0.0)   # beyond u_max: saturated at 10 V
        t, U = t[t <= 0.4], U[t <= 0.4]
    elif name == "valve sines":
        th = np.floor(t / 5e-3) * 5e-3                # held for 5 ms
        for i in range(6):
            U[:, i] = 1.5 * np.sin(2 * np.pi * 3.0 * th + i * np.pi / 3)
    elif name == "external wrench":
        U[:, 6] = np.where(t >= 0.05, 80.0, 0.0)
        U[:, 11] = np.where(t >= 0.15, 10.0, 0.0)
        U[:, 8] = np.where(t >= 0.25, -150.0, 0.0)
    elif name == "large tilt":
        params = {"pose0.beta": -0.2, "pose0.gamma": 0.25, "pose0.x": 0.03}
        th = np.floor(t / 5e-3) * 5e-3
        U[:, 1] = 2.0 * np.sin(2 * np.pi * 2.0 * th)
        U[:, 4] = -2.0 * np.sin(2 * np.pi * 2.0 * th)
    return t, U, params


TRAJ_OUT = ([f"pose.{n}" for n in ("x", "y", "z", "alpha", "beta", "gamma")]
            + [f"leg[{i}].{n}" for i in range(1, 7) for n in ("d", "p_p", "p_n", "F")])


@pytest.mark.parametrize("name", ["valve steps", "valve sines", "external wrench", "large tilt"])
def test_trajectory_matches_reference(fmu_path, name):
    """FMU through fmpy's FMU2Model and CVODE (stewartpneumatic.simulate_held: inputs held exactly
    on each interval; rtol 1e-8, atol = rtol * nominal) vs reference.simulate (Radau, rtol 1e-8)
    on identical held inputs. Measured on the valve-step scenario: 2e-9 m on leg lengths, 2e-9
    rad on angles, 0.017 Pa on pressures. Bounds: 5e-8 m and rad (25x; the global error of two
    rtol-1e-8 integrations), 1 Pa on pressures (1e-5 relative of ~1e5 Pa), rod force 0.5 N (rod
    deflection error 2.5e-7 m times k_rod 2e6 N/m). A one-sample (1 ms) shift of an input, or any
    modelling difference, shows up as 1e-4..1e-3 m."""
    t, U, params = _scenario(name)
    a = simulate_held(t, U, TRAJ_OUT, start_values={**params, **SMOOTH}, rtol=RTOL, fmu_path=fmu_path)
    b = ref.simulate(ref.load_params(**params, **SMOOTH), t, U, rtol=RTOL)
    moved = {}
    for n in TRAJ_OUT:
        err = np.max(np.abs(a[n] - b[n]))
        bound = 1.0 if (".p_p" in n or ".p_n" in n) else (0.5 if n.endswith(".F") else 5e-8)
        assert err < bound, f"{name}: {n} differs by {err:g} (bound {bound:g})"
        moved[n] = np.ptp(b[n])
    # the scenario really moves the platform (the comparison is not of two resting platforms)
    assert max(moved[f"leg[{i}].d"] for i in range(1, 7)) > 5e-3


@pytest.mark.parametrize("fmi_type", ["ModelExchange", "CoSimulation"])
def test_fmpy_simulate_fmu_matches_reference(fmu_path, fmi_type):
    """The plain user path, fmpy.simulate_fmu, in both interfaces, on the valve-step scenario.
    ME: fmpy's root function applies the interpolated input at CVODE's trial times (the FMU has
    event indicators), which moves each input change by ~1e-7 s: measured 9e-7 m on the pose.
    CS: the FMU's default cs.method (docs/model.md 13) at cs.rtol = 1e-8 (atol = 1e-8 nominal),
    1 ms communication steps.
    Bound 5e-6 m / rad: still two orders below a 1 ms input shift (1e-4..1e-3 m)."""
    t, U, params = _scenario("valve steps")
    sv = {**params, **SMOOTH}
    if fmi_type == "CoSimulation":
        sv.update({"cs.rtol": RTOL, "cs.atol": RTOL})
    a = simulate_fmu(str(fmu_path), fmi_type=fmi_type, stop_time=float(t[-1]), output_interval=DT,
                     input=held_input_signal(t, U), relative_tolerance=RTOL, start_values=sv, output=TRAJ_OUT)
    _, first = np.unique(a["time"], return_index=True)   # input events record two rows (ME)
    a = a[first]
    assert np.allclose(a["time"], t, atol=1e-12)
    b = ref.simulate(ref.load_params(**params, **SMOOTH), t, U, rtol=RTOL)
    for n in TRAJ_OUT:
        if n.startswith("pose.") or n.endswith(".d"):
            err = np.max(np.abs(a[n] - b[n]))
            assert err < 5e-6, f"{fmi_type}: {n} differs by {err:g}"


@pytest.mark.parametrize("friction_model", [1, 2])
def test_at_rest_stays_at_rest(fmu_path, friction_model):
    """u = 0 from the equilibrium at pose0, 2 s, fmpy ME. Stick-slip: every piston is stuck and
    the platform rests exactly (measured 1.7e-15 m at any tolerance). Smooth friction: the
    pistons sit on a regularised friction law (a stiff damper), so the pose wanders within the
    solver's tolerance: measured 1.7e-8 / 3.5e-9 / 2e-13 m at rtol 1e-8 / 1e-9 / 1e-10 (it
    scales with the tolerance: integration error, not a drift of the model). At rtol 1e-10 the
    bound 1e-10 m, rad holds for both with a margin of 500."""
    r = simulate_fmu(str(fmu_path), fmi_type="ModelExchange", stop_time=2.0, output_interval=0.01,
                     relative_tolerance=1e-10, start_values={"frictionModel": friction_model},
                     output=["pose.x", "pose.y", "pose.z", "pose.alpha", "pose.beta", "pose.gamma", "vel[3]"])
    pose0 = [P[f"pose0.{n}"] for n in ("x", "y", "z", "alpha", "beta", "gamma")]
    for n, p0 in zip(["pose.x", "pose.y", "pose.z", "pose.alpha", "pose.beta", "pose.gamma"], pose0):
        assert np.max(np.abs(r[n] - p0)) < 1e-10, n
    assert np.max(np.abs(r["vel[3]"])) < 1e-10
