"""The README's default scenario (examples/default_scenario.py): closed-loop heave + roll tracking
of the FMU with a per-leg PID (+ rate feed-forward) at 1 kHz, driven from fmpy.

One 3 s run (module fixture, ~2-3 s wall) covers the 0.5 s fade-in and 1.25 periods of the
0.5 Hz reference.  The bounds are about 2x the figures measured for this run (FMU 0.1.0, fmpy
0.3.32, Co-Simulation with the FMU's default cs.method (docs/model.md 13) at cs.rtol 1e-6, stick-slip friction, physical valve, gains Kp 20, Ki 20, Kd 40, Tf 1 ms, Kff 11.2, Tt 0.1); the run is
deterministic, so the margin is for legitimate model/solver changes, not for noise.  A loop that
has lost its rate feedback (Kd = 0: RMS z ~3 mm, roll ~0.23 deg) or gone unstable in sway
(x/y tens of mm) fails them.
"""
import csv
import importlib
import math
import sys

import numpy as np
import pytest

from conftest import ROOT

sys.path.insert(0, str(ROOT / "examples"))
ds = importlib.import_module("default_scenario")

DURATION = 3.0


@pytest.fixture(scope="module")
def scenario(fmu_path, tmp_path_factory):
    out = tmp_path_factory.mktemp("default_scenario")
    res = ds.run(duration=DURATION, out_dir=out, plot=False, fmu_path=fmu_path)
    return res


def test_heave_tracking(scenario):
    # measured (t >= 0.5 s): RMS 0.863 mm, peak 1.805 mm on a 30 mm amplitude (paper valve:
    # 0.683, 1.102; the physical valve's gain differs by +-3.7 % between charging and exhausting)
    assert scenario["rms_z_mm"] < 1.4
    assert scenario["peak_z_mm"] < 2.6


def test_roll_tracking(scenario):
    # measured (t >= 0.5 s): RMS 0.0813 deg, peak 0.177 deg on a 3 deg amplitude (mostly the
    # lightly damped ~9 Hz tilt mode ringing, which a leg-length PID cannot damp)
    assert scenario["rms_roll_deg"] < 0.17
    assert scenario["peak_roll_deg"] < 0.33


def test_leg_and_off_axis_errors(scenario):
    # measured: leg errors RMS 0.819 mm, peak 2.20 mm; x/y (reference 0) peak 0.508 mm,
    # yaw/pitch (reference 0) peak 0.085 deg.  The sway mode (1.56 Hz, zeta 0.03) is the one a
    # too-high Kp destabilises: it shows up here first.
    assert scenario["rms_leg_mm"] < 1.5
    assert scenario["peak_leg_mm"] < 4.5
    assert scenario["peak_xy_mm"] < 1.4
    assert scenario["peak_yaw_pitch_deg"] < 0.4


def test_valve_voltages_within_saturation(scenario):
    rec = scenario["result"]
    U = np.stack([rec[f"u[{i}]"] for i in range(1, 7)])
    assert np.all(np.isfinite(U))
    assert np.max(np.abs(U)) <= scenario["u_max_V"] == 10.0
    # measured peak 2.66 V: the loop never saturates, anti-windup stays idle
    assert scenario["peak_u_V"] < 7.0
    assert scenario["saturated_fraction"] == 0.0


def test_no_fmu_warnings(scenario):
    # no joint-angle limit or end-stop excursion in this scenario (measured: none logged)
    assert scenario["warnings"] == []


def test_starts_at_rest_on_the_reference(scenario):
    rec = scenario["result"]
    for i in range(1, 7):
        # IK of pose0 in the script == the FMU's initial leg lengths (docs/model.md s. 10)
        assert rec[f"leg[{i}].d"][0] == pytest.approx(rec[f"d_ref[{i}]"][0], abs=1e-12)
        assert abs(rec[f"u[{i}]"][0]) < 1e-9        # e = rounding of IK vs FMU, d_ref_dot = 0
    for n in ds.POSE_NAMES:
        assert rec[f"pose.{n}"][0] == pytest.approx(rec[f"ref.{n}"][0], abs=1e-12)


def test_csv_written_with_expected_columns(scenario):
    expected = (["time"] + [f"ref.{n}" for n in ds.POSE_NAMES] + [f"pose.{n}" for n in ds.POSE_NAMES]
                + [f"d_ref[{i}]" for i in range(1, 7)] + [f"leg[{i}].d" for i in range(1, 7)]
                + [f"u[{i}]" for i in range(1, 7)] + [f"leg[{i}].F" for i in range(1, 7)])
    assert scenario["png"] is None
    with open(scenario["csv"], newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == expected
    data = np.array(rows[1:], dtype=float)
    n = int(round(DURATION / ds.TS)) + 1
    assert data.shape == (n, len(expected))
    assert np.allclose(data[:, 0], np.arange(n) * ds.TS, atol=1e-12)
    rec = scenario["result"]
    for j, name in enumerate(expected):
        assert np.allclose(data[:, j], rec[name], rtol=1e-10, atol=1e-12), name
    # the reference is the documented one: 30 mm heave and 3 deg roll at 0.5 Hz after the fade-in
    t = data[:, 0]
    m = t >= ds.T_FADE
    z0 = data[0, expected.index("ref.z")]
    w = 2 * math.pi * 0.5
    assert np.allclose(data[m, expected.index("ref.z")], z0 + 0.03 * np.sin(w * t[m]), atol=1e-12)
    assert np.allclose(data[m, expected.index("ref.gamma")], math.radians(3) * np.sin(w * t[m]), atol=1e-12)


def test_ik_matches_reference_package():
    reference = pytest.importorskip("reference")
    params = reference.load_params()
    a, b = ds.geometry(params)
    for pose in ([0, 0, 0.6, 0, 0, 0], [0.01, -0.02, 0.63, 0.05, -0.04, math.radians(3)]):
        d, s, Rb = ds.ik(a, b, np.array(pose, dtype=float))
        d_r, s_r, Rb_r = reference.ik(params, np.array(pose, dtype=float))
        assert np.allclose(d, d_r, rtol=0, atol=1e-14)
        assert np.allclose(s, s_r, rtol=0, atol=1e-14)
        # leg rates from the Jacobian (model.md s. 3) vs a central difference of the IK
        qd = np.array([0.02, -0.01, 0.09, 0.1, -0.05, 0.1])
        h = 1e-6
        fd = (ds.ik(a, b, np.array(pose) + h * qd)[0] - ds.ik(a, b, np.array(pose) - h * qd)[0]) / (2 * h)
        assert np.allclose(ds.leg_rates(a, b, np.array(pose, dtype=float), qd), fd, rtol=0, atol=1e-9)


def test_pid_saturates_and_does_not_wind_up():
    g = ds.Gains()
    pid = ds.LegPID(g, u_max=10.0, ts=ds.TS, y0=np.zeros(6))
    r = np.full(6, 0.1)                     # a 100 mm step: Kp e alone is 2 V, I ramps up
    us = [pid.update(r, np.zeros(6), np.zeros(6)) for _ in range(20000)]   # 20 s, plant frozen
    assert np.max(np.abs(us)) <= 10.0
    assert np.allclose(us[-1], 10.0)
    # back-calculation holds the integral near u_max - Kp e (+ Tt Ki e) instead of ~Ki e t = 40 V
    assert np.all(pid.i_term < 10.0 - g.Kp * 0.1 + g.Tt * g.Ki * 0.1 + 1e-6)
    # so the output leaves saturation immediately when the error reverses
    u = pid.update(-r, np.zeros(6), np.zeros(6))
    assert np.all(u < 10.0)
