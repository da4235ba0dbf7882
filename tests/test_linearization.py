"""State-space models (issue #5): stewartpneumatic.linearize and the examples built on it.

What is asserted, with the figures measured on this code (FMU 0.1.0, fmpy 0.3.32):

* the FMU's directional derivatives [A B] equal a Richardson-extrapolated central difference of
  the independent Python reference (reference.derivatives, sliding friction b v) at three
  operating points, to 7.5e-11 .. 2.9e-10 relative to the largest entry of each row in
  nominal-scaled variables (bound 2e-9); the output Jacobian C likewise (3.5e-10);
* with the rod decoupled, each leg's (p_d, x_pos, x_pos_dot) block is eq. 61 to 3.2e-10 (the
  piston row; the others to 1 ulp), everything outside the blocks exactly 0;
* the d_ddot rows are the linearised eq. 59 (reference M*, K) to 6e-10 of the row scale; the
  gravity/geometry stiffness part -M*^-1 K to 1.1e-5 relative (see the test);
* the modal table of the reference configuration, the ranks;
* linear vs nonlinear step responses: 0.3 V on one valve agrees to 0.30 % (bound 1 %), 8 V to
  7.7 %, a saturating 15 V step departs by 47 %, and on the stick-slip plant the 0.3 V step
  departs by 80 % (stiction), all documented in docs/state_space.md;
* the LQR example stabilises the nonlinear stick-slip FMU and beats the PID baseline.
"""
import importlib
import subprocess
import sys

import numpy as np
import pytest

from conftest import ROOT

from stewartpneumatic import Plant, linearize, simulate_held
from stewartpneumatic import paper_models as pm
from stewartpneumatic.linear import FRICTION_PRESETS, INPUT_NAMES, STATE_NAMES, LinearModel

sys.path.insert(0, str(ROOT / "examples"))

LEGS = [f"leg[{i}].d" for i in range(1, 7)]


@pytest.fixture(scope="module")
def lin(fmu_path):
    return linearize(fmu_path=fmu_path)


@pytest.fixture(scope="module")
def lin_stuck(fmu_path):
    return linearize(friction="stuck", fmu_path=fmu_path)


# ----------------------------------------------------------------------------- the model object
def test_shapes_names_units_and_equilibrium(lin):
    assert lin.A.shape == (30, 30) and lin.B.shape == (30, 12)
    assert lin.C.shape == (12, 30) and lin.D.shape == (12, 12)
    assert lin.state_names == STATE_NAMES and lin.input_names == INPUT_NAMES
    assert lin.output_names == LEGS + [f"pose.{k}" for k in ("x", "y", "z", "alpha", "beta", "gamma")]
    u = lin.units
    assert u["leg[1].p_d"] == "Pa" and u["leg[3].x_pos_dot"] == "m/s" and u["u[2]"] == "V"
    assert u["F_ext[1]"] == "N" and u["M_ext[3]"] == "N.m" and u["pose.gamma"] == "rad"
    # the FMU's own initial equilibrium: der(x) is rounding noise (measured 6.5e-11 1/s)
    assert lin.is_equilibrium and lin.equilibrium_residual < 1e-9
    assert np.allclose(lin.pose0, [0, 0, 0.6, 0, 0, 0]) and not np.any(lin.u0)
    assert np.all(lin.D == 0)                      # no output depends on an input directly
    # C of the leg lengths selects the d states (to the rounding of the FMU's difference
    # quotient: (d + h - (d - h)) / 2h with h = 7e-7 m is 1 to ~1e-10)
    assert np.allclose(lin.C[:6], np.eye(30)[3::5], rtol=0, atol=1e-9)
    assert lin.parameters["frictionModel"] == 1 and lin.parameters["F_c0"] == 0.0


def test_non_equilibrium_operating_point(fmu_path):
    """u != 0 is not an equilibrium: dx0 = (c - d) u on the pressures, A is the Jacobian there."""
    lin = linearize(inputs={"u[2]": 0.5}, fmu_path=fmu_path)
    assert not lin.is_equilibrium
    assert lin.dx0[5] == pytest.approx(lin.B[5, 1] * 0.5, rel=1e-9)
    assert np.all(np.abs(np.delete(lin.dx0, 5)) < 1e-9)
    assert "NO" in lin.summary()


def test_pose_and_wrench_operating_point(fmu_path):
    lin = linearize(pose0=(0.01, 0.0, 0.62, 0.0, 0.03, -0.02),
                    inputs={"F_ext[3]": -200.0, "M_ext[1]": 5.0}, fmu_path=fmu_path)
    assert lin.is_equilibrium
    assert np.allclose(lin.pose0, [0.01, 0.0, 0.62, 0.0, 0.03, -0.02])
    assert np.allclose(lin.y0[6:], lin.pose0, atol=1e-12)
    assert lin.u0[8] == -200.0 and lin.u0[9] == 5.0


def test_bad_arguments(fmu_path):
    with pytest.raises(ValueError):
        linearize(friction="coulomb", fmu_path=fmu_path)
    with pytest.raises(ValueError):
        linearize(friction="slip", params={"F_c0": 5.0}, fmu_path=fmu_path)
    with pytest.raises(KeyError):
        linearize(outputs=["leg[7].d"], fmu_path=fmu_path)
    with pytest.raises(KeyError):
        linearize(inputs={"v[1]": 1.0}, fmu_path=fmu_path)
    with pytest.raises(RuntimeError, match="could not be initialised"):
        linearize(pose0=(0, 0, 1.5, 0, 0, 0), fmu_path=fmu_path)   # unreachable pose


# ----------------------------------------------------------------------------- vs the reference
def _ref_jacobian(params, x, u, h_rel):
    import reference as ref
    nom = np.concatenate([ref.state_nominals(), np.ones(6), np.full(3, 100.0), np.full(3, 10.0)])
    z0 = np.concatenate([x, u])

    def f(z):
        return ref.derivatives(params, z[:30], z[30:36], z[36:39], z[39:42])

    J = np.empty((30, 42))
    for k in range(42):
        e = np.zeros(42)
        e[k] = h_rel * nom[k]
        J[:, k] = (f(z0 + e) - f(z0 - e)) / (2 * e[k])
    return J, nom


def _scaled_row_error(J, Jref, nom):
    """max over rows of max_j |J - Jref|_ij nom_j / max_j |Jref_ij| nom_j."""
    S, Sr = J * nom, Jref * nom
    return float(np.max(np.max(np.abs(S - Sr), axis=1) / np.max(np.abs(Sr), axis=1)))


def _operating_points(fmu_path):
    base = linearize(fmu_path=fmu_path)
    X = base.x0.copy().reshape(6, 5)
    rng = np.random.default_rng(1)
    X[:, 0] += rng.uniform(-2e4, 2e4, 6)           # pressures off the equilibrium
    X[:, 1] += rng.uniform(-1e-4, 1e-4, 6)         # rod deflections
    X[:, 2] = rng.uniform(-0.2, 0.2, 6)            # moving pistons ...
    X[:, 4] = X[:, 2] + rng.uniform(-0.01, 0.01, 6)  # ... and platform
    return [
        ("equilibrium at pose0", {}),
        ("tilted pose with an external wrench",
         dict(pose0=(0.02, -0.01, 0.65, 0.05, -0.04, 0.06),
              inputs={"F_ext[1]": 10, "F_ext[2]": -20, "F_ext[3]": 30,
                      "M_ext[1]": 2, "M_ext[2]": -1, "M_ext[3]": 3})),
        ("moving, valves open (not an equilibrium)",
         dict(state=X.ravel(), inputs={f"u[{i}]": v for i, v in zip(range(1, 7), [1, -2, 0.5, 3, -1, 2])})),
    ]


def test_directional_derivatives_match_reference_central_differences(fmu_path):
    """[A B] from the FMU's fmi2GetDirectionalDerivative vs the reference model (written
    separately, Lagrangian route) differentiated by central differences with a step 1000x the
    FMU's (1e-3 of each known's nominal) and Richardson extrapolation (h, h/2): truncation
    O(h^4) and rounding eps/h ~ 1e-13 leave the reference Jacobian exact to ~1e-11, so the
    comparison measures the FMU's error.  The FMU's own step is 1e-6 of the nominal: truncation
    ~1e-12 and rounding ~eps/1e-6 ~ 1e-10 relative to the row scale.  Measured: 8.3e-11,
    7.5e-11, 2.9e-10 (moving point: larger pressure and velocity terms); bound 2e-9.  A modelling
    difference shows up at >= 1e-6 (the reference's plain CD at h = 1e-3 is off by 1.5e-6)."""
    import reference as ref
    params = ref.load_params(frictionModel=1, F_c0=0.0, F_s0=0.0)   # the 'slip' preset
    for label, kw in _operating_points(fmu_path):
        lin = linearize(fmu_path=fmu_path, **kw)
        J = np.hstack([lin.A, lin.B])
        J1, nom = _ref_jacobian(params, lin.x0, lin.u0, 1e-3)
        J2, _ = _ref_jacobian(params, lin.x0, lin.u0, 5e-4)
        Jref = (4 * J2 - J1) / 3
        err = _scaled_row_error(J, Jref, nom)
        assert err < 2e-9, f"{label}: {err:.3g}"
        # and the same derivatives at the operating point
        assert np.allclose(lin.dx0, ref.derivatives(params, lin.x0, lin.u0[:6], lin.u0[6:9], lin.u0[9:]),
                           rtol=1e-9, atol=1e-9)


def test_output_jacobian_matches_reference(fmu_path):
    """C for pose, rod forces and chamber pressures vs central differences of reference.outputs."""
    import reference as ref
    params = ref.load_params(frictionModel=1, F_c0=0.0, F_s0=0.0)
    outs = ([f"pose.{k}" for k in ("x", "y", "z", "alpha", "beta", "gamma")]
            + [f"vel[{k}]" for k in (1, 2, 3)] + [f"omega[{k}]" for k in (1, 2, 3)]
            + [f"leg[{i}].{f}" for i in range(1, 7) for f in ("F", "p_p", "theta_A")])
    lin = linearize(pose0=(0.02, -0.01, 0.65, 0.05, -0.04, 0.06), outputs=outs, fmu_path=fmu_path)
    nom = np.array(ref.state_nominals())

    def y(x):
        o = ref.outputs(params, x)
        return np.array([o[n] for n in outs])

    def cd(h_rel):
        C = np.empty((len(outs), 30))
        for k in range(30):
            e = np.zeros(30)
            e[k] = h_rel * nom[k]
            C[:, k] = (y(lin.x0 + e) - y(lin.x0 - e)) / (2 * e[k])
        return C

    Cref = (4 * cd(5e-4) - cd(1e-3)) / 3
    err = _scaled_row_error(lin.C, Cref, nom)
    assert err < 2e-9, err                          # measured 3.5e-10


# ----------------------------------------------------------------------------- the paper's models
def test_decoupled_pneumatic_block_is_eq61(fmu_path):
    """k_rod = c_rod = 0 (pistons decoupled), at rest with u = 0: the (p_d, x_pos, x_pos_dot)
    block of leg i is eq. 61, [[0, 0, a-b], [0, 0, 1], [A_pn/M_p, 0, -F_fr/M_p]] with B block
    [c-d, 0, 0]^T and y_pos = x_pos, where F_fr/M_p is the viscous b/M_p (the part of the friction
    with a non-zero derivative while sliding) and a, b, c, d are evaluated with the FMU's initial
    p_d and x_pos.  The FMU's central difference is exact for these entries, which are linear in
    the perturbed known, up to rounding: a-b, 1 and c-d to 1 ulp; the two entries of the piston
    row to the rounding of its force balance, eps |A_pn p_d| / (perturbation 1e-7 N):
    A_pn/M_p measured 5.3e-11, -b/M_p 3.2e-10 (bound 1e-9)."""
    outs = [f"leg[{i}].x_pos" for i in range(1, 7)]
    # eq. 61 is the paper valve's (valveModel = 1); the physical valve's gain has its own test
    lin = linearize(params={"k_rod": 0.0, "c_rod": 0.0, "valveModel": 1}, outputs=outs, fmu_path=fmu_path)
    assert not lin.is_equilibrium                   # the platform falls: no rod to hold it
    P = lin.parameters
    for i in range(6):
        blk = slice(5 * i, 5 * i + 3)
        A3, B3, C3, co = pm.eq61(P, lin.x0[5 * i], lin.x0[5 * i + 1])
        assert co["a"] < 0 < co["b"] and co["c"] > 0 > co["d"]
        Af = lin.A[blk, blk]
        nz = A3 != 0
        assert np.all(Af[~nz] == 0.0)
        assert np.max(np.abs(Af[nz] - A3[nz]) / np.abs(A3[nz])) < 1e-9
        assert Af[0, 2] == pytest.approx(A3[0, 2], rel=3e-16) and Af[1, 2] == 1.0
        Bf = lin.B[blk, :6]
        assert Bf[0, i] == pytest.approx(B3[0, 0], rel=1e-15)
        assert np.count_nonzero(Bf) == 1
        # nothing else couples into or out of the block (rod decoupled)
        others = np.setdiff1d(np.arange(30), np.arange(5 * i, 5 * i + 3))
        assert np.all(lin.A[blk][:, others] == 0.0)
        assert np.all(lin.A[others][:, blk][:, [0, 2]] == 0.0)   # p_d, x_pos_dot feed nothing else
        # y_pos = [0 I 0] x, D = 0
        assert np.allclose(lin.C[i, blk], C3[0], rtol=0, atol=1e-9) and np.all(lin.D[i] == 0)


def test_mechanical_block_is_linearised_eq59(lin, fmu_path):
    """The d_ddot rows of the linearisation (default rod) equal the linearised eq. 59 at the
    equilibrium: M* d_ddot = k_rod (x_pos - d) + c_rod (x_pos_dot - d_dot) - K d + dQ_ext*,
    with M* (eq. 45) and K = d(G* - Q_ext*)/dd from the reference.  Rows: measured 5.8e-10 of
    the row scale (k_rod/M* ~ 1.2e5 1/s^2).  The stiffness from geometry and gravity is 1e-4 of
    that scale: seeding d_j and x_pos_j together (the rod force does not change) isolates
    -M*^-1 K, measured 1.1e-5 relative to the reference (bound 5e-5): the FMU's difference
    quotient carries the rounding of the stiff rod force, eps k_rod d / h with its fixed step
    h = 1e-7 m, i.e. ~1e-9 of the row scale as documented, which is 1e-5 of K."""
    mb = pm.mechanical_block(lin.parameters, lin.pose0)
    R = lin.A[4::5]
    assert np.max(np.abs(R - mb["rows"])) / np.max(np.abs(mb["rows"])) < 5e-9
    assert np.max(np.abs(lin.B[4::5, 6:] - mb["B_wrench"])) / np.max(np.abs(mb["B_wrench"])) < 1e-9
    assert np.all(lin.B[4::5, :6] == 0)            # valves act on the platform only through p_d
    Mi = np.linalg.inv(mb["M_star"])
    with Plant(fmu_path, start_values=FRICTION_PRESETS["slip"]) as p:
        unk = [p.vr[f"der(leg[{i}].d_dot)"] for i in range(1, 7)]
        G = np.column_stack([p.fmu.getDirectionalDerivative(
            unk, [p.vr[f"leg[{j}].d"], p.vr[f"leg[{j}].x_pos"]], [1.0, 1.0]) for j in range(1, 7)])
    ref = -Mi @ mb["K"]
    assert np.max(np.abs(G - ref)) / np.max(np.abs(ref)) < 5e-5
    # K is the stiffness of gravity through the geometry: symmetric, scales with g
    assert np.allclose(mb["K"], mb["K"].T, rtol=0, atol=1e-6 * np.abs(mb["K"]).max())
    P0 = dict(lin.parameters, g=0.0)
    assert np.abs(pm.joint_space_at(P0, lin.pose0)["K"]).max() < 1e-6


def test_eq70_differs_from_the_linearisation(lin):
    """The paper's integrated model (eq. 70, coupling F_p = M_p x_pos_ddot, made consistent)
    has no valve integrator from u to d and no rigid-body modes: its step response of leg 1 to
    1 V reaches 1.3 mm after 1 s (bounded by M_p Kq / b = 1.7 mm) where the linearisation's leg
    extends by 89 mm; all its eigenvalues are real or the piston alone on its air spring
    (14.8 Hz), the platform's 1.6-4.5 Hz modes are missing."""
    from stewartpneumatic.linear import zoh
    X = lin.x0.reshape(6, 5)
    A70, B70, C70, _ = pm.eq70(lin.parameters, X[:, 0], X[:, 1], lin.pose0)
    Ad, Bd = zoh(A70, B70, 1e-3)
    x = np.zeros(36)
    for _ in range(1000):
        x = Ad @ x + Bd[:, 0]
    d70 = (C70 @ x)[0]
    t = np.arange(1001) * 1e-3
    _, dy = lin.simulate(t, np.eye(12)[0])
    assert 80e-3 < dy[-1, 0] < 100e-3
    assert 0 < d70 < 2e-3
    ev70 = np.linalg.eigvals(A70)
    osc70 = ev70[np.abs(ev70.imag) > 1e-6]
    assert np.allclose(np.abs(osc70) / (2 * np.pi), 14.77, rtol=2e-3)
    ev = np.linalg.eigvals(lin.A)
    rigid = ev[(np.abs(ev.imag) > 1) & (np.abs(ev) < 2 * np.pi * 10)]
    assert len(rigid) == 12


# ----------------------------------------------------------------------------- analysis
def test_modal_table_of_the_reference_configuration(lin):
    rows = lin.modes_table("rows")
    kinds = {}
    for r in rows:
        kinds.setdefault(r["kind"], []).append(r)
    count = lambda k: sum(r["count"] * (2 if r["pair"] else 1) for r in kinds.get(k, []))  # noqa: E731
    assert count("integrator") == 6 and count("rigid-air") == 12 and count("piston") == 12
    rb = [(r["freq_hz"], r["zeta"], r["count"], r["shape"]) for r in kinds["rigid-air"]]
    # measured: sway/tilt 1.560 Hz (zeta 0.033, x2), yaw 2.565 (0.050), heave 4.267 (0.078),
    # tilt 4.510 (0.083, x2) -- the figures the PID's Gains docstring quotes
    # shapes: the projector weights of each mode's eigenspace (linear.py _shape), so the labels of
    # the double modes are the same whatever basis LAPACK returns (test below); measured weights
    # (square roots, of the largest) x, y 1, pitch, roll 0.160 for the 1.56 Hz pair and x, y
    # 0.071 for the 4.51 Hz one, clear of the 0.1 cut
    expect = [(1.560, 0.0326, 2, "x+y+pitch+roll"), (2.565, 0.0505, 1, "yaw"), (4.267, 0.0780, 1, "z"),
              (4.510, 0.0828, 2, "pitch+roll")]
    for (f, z, c, s), (fe, ze, ce, se) in zip(rb, expect):
        assert f == pytest.approx(fe, abs=2e-3) and z == pytest.approx(ze, abs=1e-3) and c == ce
        assert s == se
    piston = [r["freq_hz"] for r in kinds["piston"]]
    assert 226 < min(piston) and max(piston) < 238
    assert all(0.72 < r["zeta"] < 0.76 for r in kinds["piston"])
    text = lin.modes_table()
    assert "rigid-body mode on the air springs" in text and "valve integrator" in text


@pytest.mark.parametrize("which", ["slip", "stuck"])
def test_modal_table_does_not_depend_on_the_eigenvector_basis(lin, lin_stuck, which, monkeypatch):
    """Issue 27: a repeated eigenvalue (the symmetric pairs, the zero modes) has an eigenspace but
    no preferred basis, and which one LAPACK returns differs between machines. The modal table
    describes each group by its eigenspace alone (shape: the projector onto its pose subspace;
    participation: the diagonal of its spectral projector), so mixing the eigenvectors of every
    repeated eigenvalue by a random invertible matrix must leave the table as it is: the same
    kinds, counts, shapes and dominant states, and the participations to 1e-9 (measured
    differences ~1e-13: rounding of the mixed bases' inverses; the degenerate pairs are
    separated by ~1e-12 relative, so each cluster is one eigenspace to that accuracy)."""
    from stewartpneumatic import linear
    model = lin if which == "slip" else lin_stuck
    before = model.modes_table("rows")
    real_eig = np.linalg.eig
    rng = np.random.default_rng(27)
    mixed = []

    def eig_in_another_basis(A):
        lam, V = real_eig(A)
        V = V.copy()
        for c in linear._clusters(lam):
            if len(c) > 1:
                M = rng.normal(size=(len(c), len(c))) + 1j * rng.normal(size=(len(c), len(c)))
                V[:, c] = V[:, c] @ (M + 3 * np.eye(len(c)))   # well conditioned, far from the identity
                mixed.append(len(c))
        return lam, V

    monkeypatch.setattr(np.linalg, "eig", eig_in_another_basis)
    after = model.modes_table("rows")
    assert mixed and max(mixed) >= 2
    assert len(before) == len(after)
    for a, b in zip(before, after):
        assert (a["kind"], a["count"], a["shape"], a["dominant"]) == (b["kind"], b["count"], b["shape"], b["dominant"])
        for f in a["participation"]:
            assert b["participation"][f] == pytest.approx(a["participation"][f], abs=1e-9), (a["kind"], f)


def test_stuck_and_smooth_linearisations(lin_stuck, fmu_path):
    rows = lin_stuck.modes_table("rows")
    k = {r["kind"]: r["count"] * (2 if r["pair"] else 1) for r in rows if r["kind"] in ("frozen", "pressure")}
    assert k == {"frozen": 12, "pressure": 6}
    # stuck pistons: x_pos and x_pos_dot rows identically 0, x_pos_dot columns too
    assert np.all(lin_stuck.A[1::5] == 0) and np.all(lin_stuck.A[2::5] == 0)
    assert np.all(lin_stuck.A[:, 2::5] == 0)
    rb = [r["freq_hz"] for r in rows if r["kind"] == "rigid-rod"]
    assert 25 < min(rb) and max(rb) < 75                   # platform on the rods: 25.7-72.7 Hz
    smooth = linearize(friction="smooth", fmu_path=fmu_path)
    # slope of the regularised law at v = 0: b + F_s0 / v_eps = 30050 N s/m
    P = smooth.parameters
    assert -smooth.A[2, 2] * P["M_p"] - P["c_rod"] == pytest.approx(P["b"] + P["F_s0"] / P["v_eps"], rel=1e-8)


def test_ranks(lin, lin_stuck):
    """Modal (PBH eigenvector) test.  Sliding: completely controllable from the six valves and
    observable from the six leg lengths.  Stuck: only the six pressures are controllable from
    the valves; from the leg lengths the frozen x_pos (which set d through the rods) and the
    platform are observable (18), the pressures and the frozen velocities are not."""
    r = lin.ranks(inputs=["u[*]"], outputs=LEGS)
    assert (r["n"], r["controllable"], r["observable"]) == (30, 30, 30)
    assert r["ctrb_margin"] > 1e-5 and r["obsv_margin"] > 1e-7        # far above rtol 1e-10
    r = lin_stuck.ranks(inputs=["u[*]"], outputs=LEGS)
    assert (r["controllable"], r["observable"]) == (6, 18)
    assert lin_stuck.ranks()["controllable"] == 18                      # + the external wrench


# ----------------------------------------------------------------------------- exports, CLI
def test_exports(lin, tmp_path):
    from scipy.io import loadmat
    p = lin.to_npz(tmp_path / "lin.npz")
    back = LinearModel.from_npz(p)
    for k in ("A", "B", "C", "D", "x0", "u0", "y0", "dx0"):
        assert np.array_equal(getattr(back, k), getattr(lin, k)), k
    assert back.state_names == lin.state_names and back.units == lin.units
    assert back.friction == "slip" and back.parameters == lin.parameters
    m = loadmat(lin.to_mat(tmp_path / "lin.mat"))
    assert np.array_equal(m["A"], lin.A) and np.array_equal(m["B"], lin.B)
    assert m["x0"].shape == (30, 1)
    assert [str(c[0][0]) for c in m["state_names"]] == lin.state_names
    assert [str(c[0][0]) for c in m["output_units"]][:6] == ["m"] * 6


def test_to_control(lin):
    try:
        import control  # noqa: F401
    except ImportError:
        with pytest.raises(ImportError, match="pip install control"):
            lin.to_control()
        return
    s = lin.to_control(inputs=["u[1]"], outputs=["leg[1].d"])
    H = lin.freqresp([1.0, 30.0], ["u[1]"], ["leg[1].d"])[:, 0, 0]
    assert np.allclose([s(1j), s(30j)], H, rtol=1e-10)


def test_cli(tmp_path):
    out = subprocess.run([sys.executable, "-m", "stewartpneumatic.linearize", "--out", str(tmp_path / "l.npz"),
                          "--mat", str(tmp_path / "l.mat")], cwd=ROOT, capture_output=True, text=True,
                         check=True).stdout
    assert "rigid-body mode on the air springs" in out and "30 / 30" in out
    assert (tmp_path / "l.npz").exists() and (tmp_path / "l.mat").exists()
    out = subprocess.run([sys.executable, "-m", "stewartpneumatic.linearize", "--friction", "stuck",
                          "--pose0", "0", "0", "0.62", "0", "0", "0.05", "--outputs", "leg[*].d"],
                         cwd=ROOT, capture_output=True, text=True, check=True).stdout
    assert "frozen piston state" in out and "6 / 30" in out
    bad = subprocess.run([sys.executable, "-m", "stewartpneumatic.linearize", "--outputs", "nope"],
                         cwd=ROOT, capture_output=True, text=True)
    assert bad.returncode == 2 and "nope" in bad.stderr


# ----------------------------------------------------------------------------- linear vs nonlinear
def _step_error(lin, fmu_path, legs, volts, T, start_values):
    t = np.arange(int(round(T / 1e-3)) + 1) * 1e-3
    U = np.zeros((len(t), 12))
    U[:, legs] = volts
    r = simulate_held(t, U, LEGS, start_values=start_values, rtol=1e-9, fmu_path=fmu_path,
                      logging_on=False)
    y_nl = np.column_stack([r[n] for n in LEGS]) - lin.y0[:6]
    _, dy = lin.simulate(t, U)
    return float(np.max(np.abs(y_nl - dy[:, :6])) / np.max(np.abs(y_nl)))


def test_step_response_small_input_matches_nonlinear(lin, fmu_path):
    """The linear model against the nonlinear FMU with the same (sliding) friction, valve steps
    held exactly (ZOH), error = max over time and legs of |d_nl - d_lin| / max |d_nl - d0|.
    0.3 V (3 % of the +-10 V range) on valve 1 for 0.3 s (leg 1 extends 7.6 mm): measured
    0.30 %; on all six valves (heave, 6.9 mm): 0.18 %.  Bound 1 %: the residual is the change
    of the chamber volumes and pressures over the stroke (second-order terms).  That is with the
    paper valve, whose flow is linear in the command.  The physical valve (default) has a kink at
    u = 0 (docs/model.md 8.3): the linearisation's gain is the mean of the one-sided gains, which
    are 0.963 and 1.037 of it at the home pose, so a one-sided step departs by about 3.7 % plus
    the residual above and the flow's pressure dependence: measured +0.3 V: 4.6 % (six valves
    4.3 %), -0.3 V: 2.9 %.  Window 2-6 %: below 2 % would mean the kink is gone, above 6 % a gain
    that is not the derived one."""
    slip = FRICTION_PRESETS["slip"]
    paper = {**slip, "valveModel": 1}
    assert _step_error(lin, fmu_path, [0], 0.3, 0.3, paper) < 0.01
    assert _step_error(lin, fmu_path, list(range(6)), 0.3, 0.3, paper) < 0.01
    for legs, volts in (([0], 0.3), (list(range(6)), 0.3), ([0], -0.3)):
        assert 0.02 < _step_error(lin, fmu_path, legs, volts, 0.3, slip) < 0.06, (legs, volts)


def test_physical_valve_gain_at_home_is_the_paper_gain(lin):
    """docs/model.md 8.3: the default C_v makes the linearised input gain of each p_d equation,
    d p_d_dot / d u_i, equal the paper valve's gamma1 R_g T_s k_v (1/v_p0 + 1/v_n0) at the home
    pose.  C_v is given to 8 significant digits (1e-8 relative) and the central difference of a
    function that is piecewise linear in u over the step is exact to rounding (~1e-10 relative
    at a 1e-6 relative step), so 1e-7 is a bound with margin; a mismatch of the derivation
    (the right or left slope alone) would be 3.7 % off.  No other input enters the p_d rows."""
    P = lin.parameters
    assert P["valveModel"] == 2
    stroke = P["d_max"] - P["d_min"]
    for i in range(6):
        x_pos0 = lin.x0[5 * i + 1]
        v_p0, v_n0 = P["V_0p"] + P["A_pn"] * x_pos0, P["V_0n"] + P["A_pn"] * (stroke - x_pos0)
        want = P["gamma1"] * P["R_g"] * P["T_s"] * P["k_v"] * (1 / v_p0 + 1 / v_n0)
        assert lin.B[5 * i, i] == pytest.approx(want, rel=1e-7)
        assert np.count_nonzero(lin.B[5 * i, :6]) == 1


def test_step_response_large_input_departs(lin, fmu_path):
    """Large steps: 8 V on valve 1 for 0.2 s (leg 1 extends by about a third of the stroke):
    with the paper valve 7.7 % -- the volume/pressure nonlinearity, growing with the amplitude;
    with the physical valve (default) 25 %: its flow also falls as the charging chamber
    approaches p_s and the exhausting one p_atm, the saturation a real valve has.  15 V (beyond
    the 10 V command saturation, which the linear model does not have): 96 %.  And the 'slip'
    model on the real stick-slip plant (default frictionModel 2): a 0.3 V step departs by 95 %
    because the piston stays stuck until the pressure force reaches F_s0 = 30 N -- stiction
    dominates small signals."""
    slip = FRICTION_PRESETS["slip"]
    assert 0.04 < _step_error(lin, fmu_path, [0], 8.0, 0.2, {**slip, "valveModel": 1}) < 0.15
    e8 = _step_error(lin, fmu_path, [0], 8.0, 0.2, slip)
    assert 0.15 < e8 < 0.4
    assert _step_error(lin, fmu_path, [0], 15.0, 0.2, slip) > 0.5
    assert _step_error(lin, fmu_path, [0], 0.3, 0.3, {}) > 0.3


# ----------------------------------------------------------------------------- the LQR example
@pytest.fixture(scope="module")
def lqr_run(fmu_path, tmp_path_factory):
    lqr = importlib.import_module("lqr_tracking")
    out = tmp_path_factory.mktemp("lqr")
    return lqr.run(duration=3.0, out_dir=out, plot=False, fmu_path=fmu_path)


def test_lqr_stabilises_the_nonlinear_plant(lqr_run):
    """The design poles are stable, and on the nonlinear stick-slip FMU the loop stays within
    a fraction of a millimetre of the reference with no saturation (3 s run, measured: leg
    error peak 0.39 mm, x/y 0.034 mm, valve peak 3.42 V)."""
    assert np.all(lqr_run["design"].poles_hz.real < 0)
    m = lqr_run["lqr"]
    assert m["peak_leg_mm"] < 1.0 and m["peak_xy_mm"] < 0.1 and m["peak_yaw_pitch_deg"] < 0.03
    assert m["saturated_fraction"] == 0.0 and m["peak_u_V"] < 6.0
    rec = lqr_run["lqr_result"]
    late = rec["time"] > 2.0
    e = np.abs(rec["pose.z"] - rec["ref.z"])[late]
    assert e.max() < 1e-3
    assert not lqr_run["warnings"]


def test_lqr_beats_the_pid_baseline(lqr_run):
    """Same trajectory, sample time, saturation, plant and duration as the default scenario
    (3 s here), physical valve.  Measured: PID z RMS 0.863 mm (0.683 with the paper valve), LQR
    below a quarter of it; with the paper valve: z RMS 0.0686 mm (PID 0.683), peak 0.348 (1.102); roll RMS 0.0061 deg
    (0.0711), peak 0.0283 (0.151); valve RMS 0.86 V (1.00), peak 3.42 V (2.66)."""
    lqr, pid = lqr_run["lqr"], lqr_run["pid"]
    assert lqr["rms_z_mm"] < 0.15 and lqr["rms_roll_deg"] < 0.015
    assert lqr["rms_z_mm"] < pid["rms_z_mm"] / 4
    assert lqr["rms_roll_deg"] < pid["rms_roll_deg"] / 4
    assert lqr["peak_z_mm"] < pid["peak_z_mm"] and lqr["peak_roll_deg"] < pid["peak_roll_deg"]
    assert lqr["rms_u_V"] < 1.2 * pid["rms_u_V"]
    assert pid["rms_z_mm"] == pytest.approx(0.863, rel=0.05)      # the baseline as documented


def test_lqg_from_leg_lengths_and_pressures(lqr_run):
    """The same gain on a Kalman estimate from the 12 measurable signals (d, p_d) tracks as well
    as the idealised full-state loop (measured z RMS 0.0688 vs 0.0686 mm, roll 0.0061 deg), and
    cancelling the estimated disturbance force (friction) cuts the error by 2.7x (0.0253 mm,
    roll 0.0026 deg) at a valve peak of 6.1 V (no saturation)."""
    v = lqr_run["variants"]
    assert np.all(np.abs(lqr_run["kalman"].poles) < 1)
    assert v["lqg"]["rms_z_mm"] == pytest.approx(v["state"]["rms_z_mm"], rel=0.05)
    assert v["lqg"]["rms_roll_deg"] == pytest.approx(v["state"]["rms_roll_deg"], rel=0.05)
    assert v["lqg+ff"]["rms_z_mm"] < 0.6 * v["state"]["rms_z_mm"]
    assert v["lqg+ff"]["rms_roll_deg"] < 0.6 * v["state"]["rms_roll_deg"]
    assert v["lqg+ff"]["saturated_fraction"] == 0.0 and v["lqg+ff"]["peak_u_V"] < 9.0
    for k in ("lqg", "lqg+ff"):
        assert v[k]["rms_z_mm"] < lqr_run["pid"]["rms_z_mm"] / 4


def test_bode_example(tmp_path):
    bode = importlib.import_module("bode")
    res = bode.main(["--out-dir", str(tmp_path)])
    assert (tmp_path / "bode.png").exists()
    # low-frequency: an integrator of 0.0887 (m/s)/V (leg speed per volt; Kq of the PID)
    assert res["kq"] == pytest.approx(0.0887, rel=5e-3)
    p = res["poles_min"]
    assert np.sum(np.abs(p) < 1e-6) == 1                 # one integrator left in the channel
    assert np.any(np.isclose(res["zeros_min"], -1000.0, rtol=1e-6))   # -k_rod / c_rod


def test_linearize_a_live_plant(lin, fmu_path):
    """linearize_plant: the Jacobians of a running Plant (ME) or CSPlant at its current state,
    inputs and modes -- the same as linearize() at the initial equilibrium."""
    from stewartpneumatic import CSPlant, linearize_plant
    for cls in (Plant, CSPlant):
        with cls(fmu_path, start_values=FRICTION_PRESETS["slip"]) as p:
            live = linearize_plant(p, label="slip")
            assert np.array_equal(live.A, lin.A) and np.array_equal(live.B, lin.B)
            p.set({"u[1]": 1.0})
            p.advance(0.05)
            moved = linearize_plant(p)
            assert moved.x0[1] > lin.x0[1] + 5e-4 and not moved.is_equilibrium   # 0.73 mm
            assert moved.A[0, 0] != 0.0     # moving piston: d(p_d_dot)/d(p_d) no longer 0
