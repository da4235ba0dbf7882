"""Exact stick-slip friction and end stops as FMI state events (docs/model.md section 7), on
the FMU alone: analytic breakaway, the standard fmpy path, end stops, bounded event counts.
(Hybrid trajectories against the reference: test_fmu_vs_reference_hybrid.py.)"""
import re

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu

from harness import held_input_signal
from stewartpneumatic import simulate_held

DT = 1e-3
# The analytic breakaway staircase integrates the paper valve's pressure rate, which is linear in
# the command (valveModel = 1); the physical valve's breakaway has its own test below.
PAPER_VALVE = {"valveModel": 1}


def _params(fmu_path):
    md = read_model_description(str(fmu_path))
    return {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter"}


def _ramp(t_end=0.6, slope=2.0, t0=0.1, leg=0):
    t = np.round(np.arange(0.0, t_end + DT / 2, DT), 12)
    U = np.zeros((len(t), 12))
    U[:, leg] = np.where(t >= t0, slope * (t - t0), 0.0)
    return t, U


def analytic_breakaway(P, x_pos0, t, V):
    """While every piston is stuck the platform stays at rest, so only p_d of the driven leg
    changes: p_d_dot = gamma1 R_g T_s k_v V (1/v_p + 1/v_n) (eq. 54 - eq. 53 with x_pos_dot = 0)
    and F_app = A_pn (p_d - p_d0). The held input V_k on [t_k, t_k+1) makes int V dt piecewise
    linear: breakaway is where A_pn K int V dt reaches F_s0."""
    A, stroke = P["A_pn"], P["d_max"] - P["d_min"]
    K = P["gamma1"] * P["R_g"] * P["T_s"] * P["k_v"] * (1 / (P["V_0p"] + A * x_pos0) + 1 / (P["V_0n"] + A * (stroke - x_pos0)))
    need = P["F_s0"] / (A * K)  # required int V dt [V s]
    cum = np.concatenate([[0.0], np.cumsum(V[:-1] * np.diff(t))])
    k = np.searchsorted(cum, need) - 1
    return t[k] + (need - cum[k]) / V[k]


def _event_times(events, kind, leg=None):
    out = []
    for e in events:
        m = re.match(r"t = ([-+\d.e]+) s: piston of leg (\d) (.+?) \(", e)
        if m and m.group(3) == kind and (leg is None or int(m.group(2)) == leg):
            out.append(float(m.group(1)))
    return np.array(out)


def test_breakaway_at_exactly_F_s0_matches_the_analytic_time(fmu_path):
    P = _params(fmu_path)
    t, U = _ramp()
    names = ["leg[1].x_pos", "leg[1].x_pos_dot", "leg[1].p_d", "leg[1].F_fr"]
    r = simulate_held(t, U, names, bool_outputs=["leg[1].stuck", "leg[2].stuck"], rtol=1e-8,
                      start_values=PAPER_VALVE)
    tb = _event_times(r["events"], "breaks away", leg=1)
    assert len(tb) == 1, r["events"]
    want = analytic_breakaway(P, r["leg[1].x_pos"][0], t, U[:, 0])
    # CVODE locates the root to ~1e-14 s; the integration error of p_d (rtol 1e-8 on ~2e4 Pa)
    # shifts F_app by < 1e-6 N, i.e. < 2e-9 s at the measured force rate of ~600 N/s.
    assert abs(tb[0] - want) < 1e-8, (tb[0], want)
    before = t < tb[0]
    # stuck: velocity exactly zero, position unchanged, friction = applied force < F_s0
    assert np.all(r["leg[1].x_pos_dot"][before] == 0.0)
    assert np.all(r["leg[1].x_pos"][before] == r["leg[1].x_pos"][0])
    assert np.all(r["leg[1].stuck"][before]) and not np.any(r["leg[1].stuck"][~before])
    assert np.all(np.abs(r["leg[1].F_fr"][before]) < P["F_s0"])
    # it slides away in the direction of the force, against Coulomb + viscous friction
    after = ~before
    assert np.all(r["leg[1].x_pos_dot"][after] > 0)
    v = r["leg[1].x_pos_dot"][after]
    assert np.allclose(r["leg[1].F_fr"][after], P["b"] * v + P["F_c0"], rtol=1e-12, atol=1e-9)
    # the other pistons hold (their applied force stays below F_s0 in this scenario)
    assert np.all(r["leg[2].stuck"])


def test_breakaway_through_fmpy_simulate_fmu(fmu_path):
    """The standard user path: fmpy.simulate_fmu (ME, CVODE with the 18 event indicators). fmpy's
    root function applies the interpolated input at CVODE's trial times, which delays every input
    change by ~1e-7 s (measured, independent of rtol 1e-6..1e-10: a host artefact); 1e-6 s is
    0.1 % of the 1 ms sample, while breaking away at F_c0 instead of F_s0 would be 25 ms early."""
    P = _params(fmu_path)
    t, U = _ramp()
    r = simulate_fmu(str(fmu_path), fmi_type="ModelExchange", stop_time=float(t[-1]), output_interval=DT,
                     input=held_input_signal(t, U), start_values=PAPER_VALVE,
                     relative_tolerance=1e-8, output=["leg[1].stuck", "leg[1].x_pos", "leg[1].x_pos_dot"])
    k = np.argmax(~r["leg[1].stuck"].astype(bool))
    want = analytic_breakaway(P, r["leg[1].x_pos"][0], t, U[:, 0])
    assert abs(r["time"][k] - want) < 1e-6
    assert np.all(r["leg[1].x_pos_dot"][r["time"] < want - 1e-6] == 0.0)


def test_end_stop_holds_the_piston_within_the_penetration_bound(fmu_path):
    """All valves at -3 V for 0.8 s drive every piston into its lower end stop, then close. The
    contact force balances at most the full pressure force A_pn 2 p_m (the physical valve's is
    smaller still, A_pn (p_s - p_atm)) plus the platform weight, so the penetration stays below
    (A_pn 2 p_m + m g) / k_stop = 0.15 mm. The piston touches the
    stop once per leg and the bounce settles: bounded events per second."""
    P = _params(fmu_path)
    t = np.round(np.arange(0.0, 1.4 + DT / 2, DT), 12)
    U = np.zeros((len(t), 12))
    U[t < 0.8, :6] = -3.0
    names = [f"leg[{i}].x_pos" for i in range(1, 7)]
    r = simulate_held(t, U, names, rtol=1e-8)
    bound = (P["A_pn"] * 2 * P["p_m"] + P["m"] * P["g"]) / P["k_stop"]
    xmin = min(r[n].min() for n in names)
    assert -bound < xmin < 0.0, xmin          # it does reach the stop, and stays within the bound
    assert len(_event_times(r["events"], "touches its lower end stop")) >= 6
    # warnings: once per excursion per leg
    warn = [m for m in r["messages"] if m[0] == 1 and "end stop" in m[2]]
    touches = len(_event_times(r["events"], "touches its lower end stop"))
    assert len(warn) == touches
    # no Zeno: measured 110 events in 1.4 s (breakaway of all six, the impact, and a decaying
    # stick-slip bounce at the stop while the valves still push); far below a cascade
    assert r["n_events"] < 300
    # settled at the end: the last 0.4 s has no events
    last = [float(re.match(r"t = ([-+\d.e]+)", e).group(1)) for e in r["events"][1:]]
    assert max(last) < 1.0, max(last)


def test_reversal_with_enough_force_passes_through_zero_velocity(fmu_path):
    """A valve pulse sets the platform oscillating on its air springs. With the default 1 kg
    piston the force at each velocity zero is F_c0 + M_p a < F_s0, so every reversal has a short
    true stick phase (measured ~1 ms). With a 20 kg piston-rod assembly, M_p a at the turning
    points is ~50-90 N > F_s0: the piston must reverse without sticking, no 'sticks' event."""
    t = np.round(np.arange(0.0, 0.5 + DT / 2, DT), 12)
    U = np.zeros((len(t), 12))
    U[t < 0.08, :6] = 4.0
    r = simulate_held(t, U, ["leg[1].x_pos_dot"], start_values={"M_p": 20.0}, rtol=1e-8,
                      bool_outputs=["leg[1].stuck"])
    rev = _event_times(r["events"], "reverses without sticking", leg=1)
    assert len(rev) >= 2, r["events"]
    assert len(_event_times(r["events"], "sticks", leg=1)) == 0
    assert not np.any(r["leg[1].stuck"][t > 0.02])
    v = r["leg[1].x_pos_dot"]
    assert np.count_nonzero(np.diff(np.sign(v[t > 0.02]))) >= 2   # it does change direction
    # and the light piston sticks at its reversals instead (true stiction, not chattering:
    # one stick and one breakaway per reversal)
    r1 = simulate_held(t, U, ["leg[1].x_pos_dot"], rtol=1e-8)
    sticks = _event_times(r1["events"], "sticks", leg=1)
    breaks = _event_times(r1["events"], "breaks away", leg=1)
    assert len(sticks) >= 2 and len(breaks) - len(sticks) in (0, 1)
    assert np.all(np.diff(np.sort(np.r_[sticks, breaks])) > 1e-5)  # no cascades


def test_smooth_model_has_no_friction_events(fmu_path):
    t, U = _ramp(t_end=0.4)
    r = simulate_held(t, U, ["leg[1].x_pos_dot"], start_values={"frictionModel": 1}, rtol=1e-8,
                      bool_outputs=["leg[1].stuck"])
    assert r["n_events"] == 0 and not np.any(r["leg[1].stuck"])
    # and it creeps: the regularised law has no true stiction
    assert r["leg[1].x_pos_dot"][-1] != 0.0
