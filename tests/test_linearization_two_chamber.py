"""State-space model of the two-chamber plant (docs/model.md 8.5, docs/state_space.md section 10):
stewartpneumatic.linearize(plant="two") on StewartPneumaticTwoChamber.fmu, against the default
FMU's linearisation and the independent Python reference (reference.two_chamber).

What the equations say at rest (u = 0, every x_pos_dot = 0), per leg (v_p, v_n the chamber
volumes, a, b, c, d the coefficients of eq. 61, docs/state_space.md section 6):

    d/dt dp_p = a dx_pos_dot + c du      a = -gamma1 A_pn p_p / v_p,  c = gamma1 R_g T_s dmdot_p/du / v_p
    d/dt dp_n = b dx_pos_dot + d du      b = +gamma1 A_pn p_n / v_n,  d = gamma1 R_g T_s dmdot_n/du / v_n

(the flows vanish at u = 0 whatever the pressures and the velocity terms carry x_pos_dot = 0, so
no pressure row depends on a pressure or a position), and the pressures act on the mechanics only
through p_d = p_p - p_n (the piston force A_pn p_d).  In the coordinates (p_d = p_p - p_n,
mechanical states, s = p_p + p_n) the two-chamber A is therefore block triangular,

    [ A_default  0 ]        p_d row:  (a - b) on x_pos_dot, (c - d) on u  -- the default model's
    [ A_s        0 ]        s row:    (a + b) on x_pos_dot, (c + d) on u  -- feeds nothing,

with A_default the default FMU's 30x30 matrix, because at the home pose both start from the same
chamber pressures p_m +- p_d0/2 (8.5).  Consequences asserted here: the mechanical rows and
columns are the default model's; the spectrum is the default's 30 eigenvalues plus six zeros (the
sum pressures: 12 conserved chamber air masses, p v^gamma1 per chamber, instead of the default's
6); u -> leg length transfer functions are identical; the six extra modes are neither
controllable (one valve spool per leg sets both chambers' flows) nor observable from leg lengths
or p_d.  The mean pressure does enter the air-spring stiffness (a - b = -gamma1 A_pn (p_p / v_p +
p_n / v_n)): raising both chambers of the two-chamber model by 1 bar is still an equilibrium and
gives the spectrum of the default model with p_m raised by 1 bar, the rigid-body modes ~12 %
higher -- it is at home, where the means agree, that the spectra coincide.

Tolerances: the FMU's directional derivatives are central differences accurate to ~1e-9 of the
row scale (docs/state_space.md section 2); entries that are linear in the seeded known (the
pressure rows at rest, the piston's pressure force) are exact up to the rounding of the function
values, i.e. a few ulp for the pressure rows, eps |F| / (A_pn h) ~ 3e-10 for the piston row's
pressure entries (h = 0.1 Pa, |F| ~ 100 N).  Every bound says which applies.
"""
import subprocess
import sys

import numpy as np
import pytest

from conftest import ROOT

from stewartpneumatic import Plant, linearize, linearize_plant
from stewartpneumatic import paper_models as pm
from stewartpneumatic.linear import FRICTION_PRESETS, INPUT_NAMES, LinearModel
from stewartpneumatic.plant import plant_fmu

FIELDS6 = ("p_p", "p_n", "x_pos", "x_pos_dot", "d", "d_dot")
LEGS = [f"leg[{i}].d" for i in range(1, 7)]
MECH6 = [k for k in range(36) if k % 6 >= 2]       # x_pos, x_pos_dot, d, d_dot of the 36 states
MECH5 = [k for k in range(30) if k % 5 >= 1]       # ... and of the default's 30
DECOUPLED = {"k_rod": 0.0, "c_rod": 0.0, "valveModel": 1}   # the eq. 61 test's parameters


@pytest.fixture(scope="module")
def lin5(fmu_path):
    return linearize(fmu_path=fmu_path)


@pytest.fixture(scope="module")
def lin6(two_chamber_fmu):
    return linearize(fmu_path=two_chamber_fmu)


def to_difference_sum(lin6):
    """(A, B, C) of a two-chamber model in the coordinates z = T x: per leg (p_p - p_n, x_pos,
    x_pos_dot, d, d_dot) in the default model's order (30), then the six sums p_p + p_n."""
    T = np.zeros((36, 36))
    for i in range(6):
        T[5 * i, 6 * i], T[5 * i, 6 * i + 1] = 1.0, -1.0
        for k in range(4):
            T[5 * i + 1 + k, 6 * i + 2 + k] = 1.0
        T[30 + i, 6 * i] = T[30 + i, 6 * i + 1] = 1.0
    Ti = np.linalg.inv(T)       # exact: entries 0, 1, +-1/2
    return T @ lin6.A @ Ti, T @ lin6.B, lin6.C @ Ti


def _row_error(M, Mref, nom_rows, nom_cols):
    """max over rows of max_j |M - Mref|_ij / max_j |Mref_ij| in nominal-scaled variables."""
    S = lambda X: X * nom_cols[None, :] / nom_rows[:, None]  # noqa: E731
    d, r = np.abs(S(M) - S(Mref)), np.abs(S(Mref))
    scale = r.max(axis=1)
    keep = scale > 0
    return float(np.max(d[keep].max(axis=1) / scale[keep]))


def _match(ev_ref, ev):
    """Pair each eigenvalue of ev_ref with the nearest unused one of ev: (max |difference| /
    max(1, |lambda|), the unmatched eigenvalues of ev)."""
    rest = list(ev)
    err = 0.0
    for e in sorted(ev_ref, key=abs):
        j = int(np.argmin(np.abs(np.array(rest) - e)))
        err = max(err, abs(rest.pop(j) - e) / max(1.0, abs(e)))
    return err, np.array(rest)


# ----------------------------------------------------------------------------- the model object
def test_layout_from_the_model_description_and_the_common_operating_point(lin5, lin6, two_chamber_fmu):
    assert lin6.A.shape == (36, 36) and lin6.B.shape == (36, 12)
    assert lin6.C.shape == (12, 36) and lin6.D.shape == (12, 12) and np.all(lin6.D == 0)
    assert lin6.state_names == [f"leg[{i}].{f}" for i in range(1, 7) for f in FIELDS6]
    assert lin6.state_fields == FIELDS6 and lin6.pressure_fields == ("p_p", "p_n")
    assert lin5.state_fields == ("p_d", "x_pos", "x_pos_dot", "d", "d_dot") and lin5.pressure_fields == ("p_d",)
    assert lin6.input_names == INPUT_NAMES and lin6.output_names == lin5.output_names
    assert lin6.units["leg[2].p_n"] == "Pa" and lin6.units["leg[2].x_pos_dot"] == "m/s"
    assert lin6.is_equilibrium and lin6.equilibrium_residual < 1e-9        # measured 6.5e-11 1/s
    # the same initial state (8.5): the mechanical states and outputs are the default's bit for
    # bit (same initialisation code), p_p + p_n = 2 p_m and p_p - p_n = p_d0 to 1 ulp of p_p
    # (p_p0 = p_m + p_d0/2 rounded; measured 0 or 1 ulp)
    assert np.array_equal(lin6.x0[MECH6], lin5.x0[MECH5]) and np.array_equal(lin6.y0, lin5.y0)
    pp, pn = lin6.x0[0::6], lin6.x0[1::6]
    p_m = lin6.parameters["p_m"]
    assert np.all(np.abs(pp + pn - 2 * p_m) <= np.spacing(2 * p_m))
    assert np.all(np.abs((pp - pn) - lin5.x0[0::5]) <= np.spacing(pp))
    # plant="two" finds the same FMU (stewartpneumatic.plant.plant_fmu) and gives the same model
    by_name = linearize(plant="two")
    assert by_name.fmu == str(plant_fmu("two"))
    if plant_fmu("two").resolve() == two_chamber_fmu.resolve():
        assert np.array_equal(by_name.A, lin6.A) and np.array_equal(by_name.B, lin6.B)
    with pytest.raises(ValueError, match="not both"):
        linearize(plant="two", fmu_path=two_chamber_fmu)
    with pytest.raises(ValueError):
        linearize(plant="three")
    # exports keep the layout
    assert LinearModel(**{**lin6.__dict__}).state_fields == FIELDS6


def test_exports_and_live_plant(lin6, two_chamber_fmu, tmp_path):
    back = LinearModel.from_npz(lin6.to_npz(tmp_path / "two.npz"))
    assert np.array_equal(back.A, lin6.A) and back.state_fields == FIELDS6
    assert back.modes_table() == lin6.modes_table()
    with Plant(two_chamber_fmu, start_values=FRICTION_PRESETS["slip"]) as p:
        live = linearize_plant(p, label="slip")
    assert np.array_equal(live.A, lin6.A) and np.array_equal(live.B, lin6.B)


def test_two_chamber_jacobian_matches_reference(lin6, two_chamber_fmu):
    """[A B] of the two-chamber FMU against a Richardson-extrapolated central difference of
    reference.two_chamber.derivatives (written from docs/model.md alone), as the default
    model's test_directional_derivatives_match_reference_central_differences does: at home and
    at a moving point with open valves, where the chamber rates depend on p_p, p_n and x_pos
    through the orifice flows and p v terms.  Bound 2e-9 of the row (nominal-scaled), the
    default model's; measured 8.3e-11 (home), 2.7e-10 (moving)."""
    import reference as ref
    from reference import two_chamber as tc
    params = ref.load_params(frictionModel=1, F_c0=0.0, F_s0=0.0)      # the 'slip' preset
    nom = np.concatenate([tc.state_nominals(), np.ones(6), np.full(3, 100.0), np.full(3, 10.0)])
    X = lin6.x0.copy().reshape(6, 6)
    rng = np.random.default_rng(2)
    X[:, 0] += rng.uniform(-3e4, 3e4, 6)           # chamber pressures off the equilibrium,
    X[:, 1] += rng.uniform(-3e4, 3e4, 6)           # the mean too
    X[:, 2] += rng.uniform(-1e-4, 1e-4, 6)
    X[:, 3] = rng.uniform(-0.2, 0.2, 6)
    X[:, 5] = X[:, 3] + rng.uniform(-0.01, 0.01, 6)
    moving = dict(state=X.ravel(), inputs={f"u[{i}]": v for i, v in zip(range(1, 7), [1, -2, 0.5, 3, -1, 2])})
    for label, lin in (("home", lin6), ("moving", linearize(fmu_path=two_chamber_fmu, **moving))):
        z0 = np.concatenate([lin.x0, lin.u0])

        def jac(h_rel):
            J = np.empty((36, 48))
            for k in range(48):
                e = np.zeros(48)
                e[k] = h_rel * nom[k]
                fp = tc.derivatives(params, (z0 + e)[:36], (z0 + e)[36:42], (z0 + e)[42:45], (z0 + e)[45:])
                fm = tc.derivatives(params, (z0 - e)[:36], (z0 - e)[36:42], (z0 - e)[42:45], (z0 - e)[45:])
                J[:, k] = (fp - fm) / (2 * e[k])
            return J

        Jref = (4 * jac(5e-4) - jac(1e-3)) / 3
        J = np.hstack([lin.A, lin.B])
        err = _row_error(J, Jref, nom[:36], nom)
        assert err < 2e-9, f"{label}: {err:.3g}"


# ----------------------------------------------------------------------------- vs the default model
def test_mechanical_rows_and_columns_are_the_default_models(lin5, lin6):
    """The x_pos, x_pos_dot, d, d_dot rows and columns of A, the mechanical rows of B and the
    C columns: the same code on the same mechanical states in both FMUs.  Bound 1e-9 of the row
    (the difference-quotient accuracy; the one thing that differs is p_d = p_p - p_n, by 1 ulp,
    which changes only the rounding of the piston's force sum); measured bit-identical."""
    nom6, nom5 = lin6.state_nominals, lin5.state_nominals
    assert np.allclose(nom6[MECH6], nom5[MECH5], rtol=0, atol=0)
    assert _row_error(lin6.A[np.ix_(MECH6, MECH6)], lin5.A[np.ix_(MECH5, MECH5)], nom5[MECH5], nom5[MECH5]) < 1e-9
    assert _row_error(lin6.B[MECH6], lin5.B[MECH5], nom5[MECH5], lin5.input_nominals) < 1e-9
    assert np.max(np.abs(lin6.C[:, MECH6] - lin5.C[:, MECH5])) < 1e-9
    assert np.all(lin6.C[:, 0::6] == 0) and np.all(lin6.C[:, 1::6] == 0)   # no output sees a pressure
    # the pressures load the piston only, through A_pn (p_p - p_n): +-A_pn/M_p = the default's
    # A_pn/M_p to the rounding of the piston row, eps |F| / (A_pn h) (measured 2.8e-10; bound 1e-9)
    for i in range(6):
        ref = lin5.A[5 * i + 2, 5 * i]
        assert lin6.A[6 * i + 3, 6 * i] == pytest.approx(ref, rel=1e-9)
        assert lin6.A[6 * i + 3, 6 * i + 1] == pytest.approx(-ref, rel=1e-9)
        others = np.setdiff1d(np.arange(36), [6 * i + 3])
        assert np.all(lin6.A[others][:, [6 * i, 6 * i + 1]] == 0)


def test_difference_coordinates_give_the_default_model_and_the_sum_feeds_nothing(lin5, lin6):
    """In (p_p - p_n, mechanical, p_p + p_n): the 30x30 block is the default's A (bound 1e-9 of
    the row, nominal-scaled: measured 2.5e-14 -- the piston row's p_d entry differs by 2.8e-10
    of itself, the p_d row's a - b by 1 ulp, all else is bit-identical), B likewise (measured
    1.6e-16), C the default's; the sum columns are zero to the rounding of the piston row
    (measured exactly 0: +-A_pn/M_p cancel), the sum rows depend on x_pos_dot (a + b) and u_i
    (c + d) only, and not on a pressure (structural zeros at rest: exactly 0)."""
    Az, Bz, Cz = to_difference_sum(lin6)
    nom5 = lin5.state_nominals
    assert _row_error(Az[:30, :30], lin5.A, nom5, nom5) < 1e-9
    assert _row_error(Bz[:30], lin5.B, nom5, lin5.input_nominals) < 1e-9
    assert np.max(np.abs(Cz[:, :30] - lin5.C)) < 1e-9 and np.all(Cz[:, 30:] == 0)
    row_scale = np.max(np.abs(lin5.A), axis=1)
    assert np.all(np.abs(Az[:30, 30:]) <= 1e-9 * row_scale[:, None])
    assert np.all(Az[30:, 30:] == 0)
    P = lin6.parameters
    co = pm.pneumatic_coefficients(P, lin6.x0[0::6] - lin6.x0[1::6], lin6.x0[2::6])
    for i in range(6):
        row = Az[30 + i, :30]
        assert np.count_nonzero(row) == 1
        # a + b = -gamma1 A_pn (p_p/v_p - p_n/v_n) = -1.216e6 Pa/m at home: linear in x_pos_dot,
        # exact to a few ulp of a, b (whose sum cancels by 3.3x): bound 1e-14
        assert row[5 * i + 2] == pytest.approx(co["a"][i] + co["b"][i], rel=1e-14)
        assert np.count_nonzero(Bz[30 + i]) == 1 and Bz[30 + i, i] > 0
    # the physical valve's sum gain (c + d of its one-sided mean slopes): 56 838 Pa/(V s), 10 %
    # of its difference gain c - d = 5.688e5; measured, documented in docs/state_space.md
    assert Bz[30, 0] == pytest.approx(5.6838e4, rel=1e-4)
    assert Bz[30, 0] / lin5.B[0, 0] == pytest.approx(0.0999, abs=1e-3)


def test_spectrum_is_the_default_models_plus_six_zeros(lin5, lin6):
    """Block triangular A (above): eig(two) = eig(default) and the six zeros of the sum block.
    Numerically the 30 matched eigenvalues differ by the entries' rounding (<= 2.3e-10 of an
    entry) amplified by their condition numbers (rigid-body modes ~1e2 in scaled variables):
    measured 1.6e-10 relative (rigid-body), 8.7e-13 (piston); bound 1e-8.  Zero eigenvalues are
    |lambda| ~ 1e-12 (bound 1e-9; the next mode is at 9.8 1/s)."""
    ev5, ev6 = np.linalg.eigvals(lin5.A), np.linalg.eigvals(lin6.A)
    err, extra = _match(ev5, ev6)
    assert err < 1e-8
    assert len(extra) == 6 and np.all(np.abs(extra) < 1e-9)
    assert np.sum(np.abs(ev6) < 1e-9) == 12 and np.sum(np.abs(ev5) < 1e-9) == 6
    # the 12 zero modes are the conserved chamber quantities, linearised p v^gamma1 per chamber:
    # d/dt (p_p - a x_pos) = 0 and d/dt (p_n - b x_pos) = 0 (left null vectors of A), exact to
    # the rounding of the pressure rows (a few ulp of a, b): bound 1e-14 of |a|
    P = lin6.parameters
    co = pm.pneumatic_coefficients(P, lin6.x0[0::6] - lin6.x0[1::6], lin6.x0[2::6])
    for i in range(6):
        for k, c in ((0, co["a"][i]), (1, co["b"][i])):
            w = np.zeros(36)
            w[6 * i + k], w[6 * i + 2] = 1.0, -c
            assert np.max(np.abs(w @ lin6.A)) <= 1e-14 * abs(c)
        # the extra right null vector: both chambers raised together moves nothing (the sum
        # columns are zero to the piston row's rounding, above)
        v = np.zeros(36)
        v[6 * i] = v[6 * i + 1] = 1.0
        assert np.max(np.abs(lin6.A @ v)) <= 1e-9 * np.max(np.abs(lin6.A[6 * i + 3]))


def test_modal_table_of_the_two_chamber_model(lin5, lin6):
    """The kinds take p_p and p_n together as the pressure part: the table is the default's
    (same frequencies, damping, shapes; 'p_p+p_n' where the default says 'p_d', with the same
    participation: measured 0.268 vs 0.268 for the 1.56 Hz modes) plus six 'mean chamber
    pressure' zero modes. Shapes and participations describe each group of repeated eigenvalues
    by its eigenspace, not by the eigenvector basis LAPACK picks for it (issue 27; test_linearization.py
    test_modal_table_does_not_depend_on_the_eigenvector_basis), so they compare exactly here."""
    def count(rows, kind):
        return sum(r["count"] * (2 if r["pair"] else 1) for r in rows if r["kind"] == kind)

    r5, r6 = lin5.modes_table("rows"), lin6.modes_table("rows")
    assert {k: count(r6, k) for k in ("integrator", "mean-pressure", "rigid-air", "piston")} == \
        {"integrator": 6, "mean-pressure": 6, "rigid-air": 12, "piston": 12}
    assert sum(r["count"] * (2 if r["pair"] else 1) for r in r6) == 36
    same5 = [r for r in r5 if r["kind"] != "integrator"]
    same6 = [r for r in r6 if r["kind"] not in ("integrator", "mean-pressure")]
    assert len(same5) == len(same6) == 8
    for a, b in zip(same5, same6):
        assert (a["kind"], a["count"], a["shape"]) == (b["kind"], b["count"], b["shape"])
        assert b["freq_hz"] == pytest.approx(a["freq_hz"], rel=1e-8)     # as the spectrum test
        assert b["zeta"] == pytest.approx(a["zeta"], rel=1e-6)
        # the two Jacobians agree to their difference quotients' rounding (~1e-10 of a row): the
        # participations measured 5.4e-12 apart at most (double and simple modes alike, now that
        # a double mode's is its spectral projector's); bound 1e-9
        pa, pb = a["participation"], b["participation"]
        assert pb["p_p"] + pb["p_n"] == pytest.approx(pa["p_d"], abs=1e-9)
        for f in ("x_pos", "x_pos_dot", "d", "d_dot"):
            assert pb[f] == pytest.approx(pa[f], abs=1e-9)
        if a["kind"] == "rigid-air":
            assert b["dominant"] == ["p_p+p_n" if f == "p_d" else f for f in a["dominant"]]
    mean = [r for r in r6 if r["kind"] == "mean-pressure"][0]
    assert mean["dominant"] == ["p_p", "p_n"] and mean["participation"]["x_pos"] < 1e-6
    integ = [r for r in r6 if r["kind"] == "integrator"][0]
    assert integ["dominant"] == ["x_pos"]
    text = lin6.modes_table()
    assert "mean chamber pressure (moves nothing)" in text and "valve integrator" in text


def test_mean_pressure_sets_the_air_spring_stiffness(lin5, lin6, two_chamber_fmu, fmu_path):
    """Both chambers raised by 1 bar (mean 4 -> 5 bar) is again an equilibrium of the two-chamber
    model (the force depends on p_p - p_n only), and its spectrum is the default model's with
    p_m = 5 bar (bound 1e-8 as above; measured 1.6e-10): the mean pressure is a parameter of the
    default model and a state of the two-chamber model.  The rigid-body modes rise by 12-13 %
    (1.560 -> 1.768 Hz, heave 4.267 -> 4.767 Hz), the piston modes (on the stiff rod) by 0.05 %."""
    dp = 1e5
    x = lin6.x0.copy()
    x[0::6] += dp
    x[1::6] += dp
    up6 = linearize(fmu_path=two_chamber_fmu, state=x)
    assert up6.is_equilibrium
    up5 = linearize(fmu_path=fmu_path, params={"p_m": lin5.parameters["p_m"] + dp})
    err, extra = _match(np.linalg.eigvals(up5.A), np.linalg.eigvals(up6.A))
    assert err < 1e-8 and np.all(np.abs(extra) < 1e-9)
    f0 = [r["freq_hz"] for r in lin6.modes_table("rows") if r["kind"] == "rigid-air"]
    f1 = [r["freq_hz"] for r in up6.modes_table("rows") if r["kind"] == "rigid-air"]
    assert f0[0] == pytest.approx(1.560, abs=2e-3) and f1[0] == pytest.approx(1.768, abs=2e-3)
    assert f0[2] == pytest.approx(4.267, abs=2e-3) and f1[2] == pytest.approx(4.767, abs=2e-3)
    assert np.all(np.array(f1) / np.array(f0) > 1.10)


def test_leg_length_transfer_functions_are_the_default_models(lin5, lin6):
    """The sum pressures are unobservable from the leg lengths and the pose, so every input ->
    output frequency response is the default model's: relative to the largest entry measured
    9.9e-10 (bound 1e-8, as the eigenvalues).  Entry by entry the error grows near a lightly
    damped mode: 4.6e-9 at 10 rad/s next to the 9.80 rad/s rigid-body pole, whose eigenvalue
    differs by 1.6e-9 (spectrum test), i.e. |d lambda| / |j w - lambda| = 4.2e-9; bound 1e-7
    (the eigenvalue bound 1e-8 |lambda| over that distance is 2.6e-7)."""
    w = np.array([0.3, 3.0, 10.0, 30.0, 300.0, 3000.0])
    H5, H6 = lin5.freqresp(w), lin6.freqresp(w)
    assert np.max(np.abs(H6 - H5)) <= 1e-8 * np.max(np.abs(H5))
    for i in range(6):        # each leg's own valve channel, entry by entry
        assert np.allclose(H6[:, i, i], H5[:, i, i], rtol=1e-7, atol=0)


def test_ranks_of_the_two_chamber_model(two_chamber_fmu):
    """Modal PBH test.  The zero eigenvalue has 12 conserved chamber quantities but only 6 valve
    inputs reach it (each spool sets both chambers' flows), the wrench none: 30 / 36
    controllable from the valves and from all inputs.  The sum pressures feed nothing: 30 / 36
    observable from the leg lengths (and with p_d added); measuring one chamber pressure per leg
    makes all 36 observable.  Stuck: 12 frozen piston states, 12 chamber-pressure integrators,
    6 of them controllable from the valves."""
    outs = LEGS + [f"leg[{i}].p_d" for i in range(1, 7)] + [f"leg[{i}].p_p" for i in range(1, 7)]
    lin = linearize(fmu_path=two_chamber_fmu, outputs=outs)
    r = lin.ranks(inputs=["u[*]"], outputs=LEGS)
    assert (r["n"], r["controllable"], r["observable"]) == (36, 30, 30)
    assert r["ctrb_margin"] > 1e-5 and r["obsv_margin"] > 1e-7       # as the default model's
    assert lin.ranks()["controllable"] == 30
    assert lin.ranks(outputs=LEGS + [f"leg[{i}].p_d" for i in range(1, 7)])["observable"] == 30
    assert lin.ranks(outputs=LEGS + [f"leg[{i}].p_p" for i in range(1, 7)])["observable"] == 36
    # what the valves cannot change, per leg: d (p_p - a x_pos) - c (p_n - b x_pos) (the chamber
    # rows d/dt p_p = a x_pos_dot + c u_i, d/dt p_n = b x_pos_dot + d u_i, d/dt x_pos = x_pos_dot):
    # a left null vector of A orthogonal to B, to rounding (measured exactly 0)
    for i in range(6):
        a, b = lin.A[6 * i, 6 * i + 3], lin.A[6 * i + 1, 6 * i + 3]
        c, d = lin.B[6 * i, i], lin.B[6 * i + 1, i]
        w = np.zeros(36)
        w[6 * i], w[6 * i + 1], w[6 * i + 2] = d, -c, -(d * a - c * b)
        assert np.max(np.abs(w @ lin.A)) <= 1e-14 * abs(d * a)
        assert np.max(np.abs(w @ lin.B)) <= 1e-14 * abs(d * c)
    stuck = linearize(fmu_path=two_chamber_fmu, friction="stuck")
    k = {r["kind"]: r["count"] for r in stuck.modes_table("rows") if r["kind"] in ("frozen", "pressure")}
    assert k == {"frozen": 12, "pressure": 12}
    assert "pressure integrator (valve -> p_p, p_n only)" in stuck.modes_table()
    assert stuck.ranks(inputs=["u[*]"], outputs=LEGS)["controllable"] == 6
    rb = [r["freq_hz"] for r in stuck.modes_table("rows") if r["kind"] == "rigid-rod"]
    assert 25 < min(rb) and max(rb) < 75                   # the default's 25.7-72.7 Hz


# ----------------------------------------------------------------------------- eq. 61
def test_decoupled_chambers_are_eq53_54_and_their_difference_eq61(fmu_path, two_chamber_fmu):
    """k_rod = c_rod = 0, paper valve, at rest (as test_decoupled_pneumatic_block_is_eq61): each
    chamber row has one entry on x_pos_dot and one on its valve, the paper's per-chamber
    coefficients a, b (x_pos_dot) and c, d (u) evaluated at the FMU's chamber pressures and
    x_pos; so d/dt(p_p - p_n) has eq. 61's gains a - b and c - d.  These entries are linear in
    the seeded known: a, b, c, d to 1 ulp (measured <= 1.7e-16), a - b and c - d against the
    default FMU's p_d row to 2 ulp (measured 2.7e-16 and 0): bounds 4e-16 and 6e-16.  The
    piston row: A_pn/M_p, -A_pn/M_p, -b/M_p to its rounding (measured 2.3e-10, 3.2e-10; the
    default's test bound 1e-9)."""
    l5 = linearize(params=DECOUPLED, fmu_path=fmu_path)
    l6 = linearize(params=DECOUPLED, fmu_path=two_chamber_fmu)
    assert not l6.is_equilibrium                    # the platform falls: no rod to hold it
    P = l6.parameters
    co = pm.pneumatic_coefficients(P, l6.x0[0::6] - l6.x0[1::6], l6.x0[2::6])
    for i in range(6):
        pp, pn, xd = 6 * i, 6 * i + 1, 6 * i + 3
        a, b = l6.A[pp, xd], l6.A[pn, xd]
        c, d = l6.B[pp, i], l6.B[pn, i]
        assert np.count_nonzero(l6.A[pp]) == np.count_nonzero(l6.A[pn]) == 1
        assert np.count_nonzero(l6.B[pp]) == np.count_nonzero(l6.B[pn]) == 1
        for got, key in ((a, "a"), (b, "b"), (c, "c"), (d, "d")):
            assert got == pytest.approx(co[key][i], rel=4e-16), key
        # eq. 61 of the default FMU's p_d row (the existing eq. 61 test checks that against the paper)
        assert a - b == pytest.approx(l5.A[5 * i, 5 * i + 2], rel=6e-16)
        assert c - d == pytest.approx(l5.B[5 * i, i], rel=6e-16)
        A3, B3, _, _ = pm.eq61(P, l5.x0[5 * i], l5.x0[5 * i + 1])
        assert a - b == pytest.approx(A3[0, 2], rel=6e-16) and c - d == pytest.approx(B3[0, 0], rel=6e-16)
        assert l6.A[xd, pp] == pytest.approx(P["A_pn"] / P["M_p"], rel=1e-9)
        assert l6.A[xd, pn] == pytest.approx(-P["A_pn"] / P["M_p"], rel=1e-9)
        assert l6.A[xd, xd] == pytest.approx(-P["b"] / P["M_p"], rel=1e-9)
        assert np.count_nonzero(l6.A[xd]) == 3


# ----------------------------------------------------------------------------- CLI
def test_cli_plant_option(tmp_path):
    out = subprocess.run([sys.executable, "-m", "stewartpneumatic.linearize", "--plant", "two",
                          "--out", str(tmp_path / "two.npz")], cwd=ROOT, capture_output=True, text=True,
                         check=True).stdout
    assert "StewartPneumaticTwoChamber.fmu: 36 states" in out and "mean chamber pressure" in out
    assert "30 / 36" in out and "n = 36" in out
    assert LinearModel.from_npz(tmp_path / "two.npz").A.shape == (36, 36)
    bad = subprocess.run([sys.executable, "-m", "stewartpneumatic.linearize", "--plant", "two",
                          "--fmu", "x.fmu"], cwd=ROOT, capture_output=True, text=True)
    assert bad.returncode == 2 and "not allowed" in bad.stderr
