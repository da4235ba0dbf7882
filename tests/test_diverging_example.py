"""examples/diverging_controller.py (short version): the default scenario's PID with every gain's
sign flipped, a 25 kg payload, on both plant FMUs through CSPlant.

2 s is enough to show the difference: the default FMU ends early and cleanly at the dynamic
overload of its fixed mean pressure (measured 0.896 s), a chamber at p_floor (docs/model.md 8.4,
11: the reason logged once, fmi2Terminated); the two-chamber FMU (8.5) reaches the stop time with
every recorded output finite and every chamber pressure within [p_atm - delta, p_s + delta], delta
the isentropic overshoot bound of docs/model.md 8.4 as tests/test_survival.py computes it
(tests/survival.py's _summary: the largest kinetic energy seen, the smallest chamber volume seen);
its legs reach their joint stops (first contact measured at 1.2–1.5 s; without the stops the run
ended at 1.823 s at the edge of the workspace) and no joint goes further beyond its limit than
tests/test_survival.py's deflection bound, cond1(J) below its bound.
"""
import csv
import importlib
import sys

import numpy as np
import pytest

from conftest import ROOT

sys.path.insert(0, str(ROOT / "examples"))

DURATION = 2.0
PRESSURE = "chamber pressure p_"       # the domain end at p_floor (docs/model.md 11)


@pytest.fixture(scope="module")
def example(fmu_path, two_chamber_fmu, tmp_path_factory):
    ex = importlib.import_module("diverging_controller")
    out = tmp_path_factory.mktemp("diverging")
    res = ex.main(["--duration", str(DURATION), "--out-dir", str(out)])
    return ex, res, out


def test_default_fmu_ends_early_at_the_pressure_floor(example):
    ex, res, _ = example
    r = res["runs"]["default"]
    assert r["ended_early"] and r["status"] == "terminated", r["reason"]
    assert 0.8 < r["end_time"] < 1.0                          # measured 0.896 s
    assert ex.END_MARK in r["reason"] and PRESSURE in r["reason"] and "p_floor" in r["reason"], r["reason"]
    assert sum(ex.END_MARK in m for m in r["messages"]) == 1   # said once
    assert r["rec"]["time"][-1] == pytest.approx(r["end_time"], abs=1e-12)
    assert np.all(np.isfinite(ex.pressures(r)))


def test_two_chamber_fmu_carries_on_within_the_pressure_bound(example):
    import survival
    ex, res, _ = example
    r = res["runs"]["two"]
    assert not r["ended_early"] and r["reason"] == "", r["reason"]
    assert r["end_time"] == pytest.approx(DURATION, abs=1e-9)
    rec, par = r["rec"], r["par"]
    assert par["m"] == 75.0                                    # the 50 kg platform + 25 kg
    assert not any("Discard" in m or "domain" in m for m in r["messages"])
    x = survival._summary("diverge", {c: rec[c] for c in rec.dtype.names}, r["end_time"], DURATION, 0.0, par)
    assert x["finite"]
    from test_survival import COND1_BOUND, deflection_bound
    assert x["tau_max"] > 0 and 0 < x["excess_max"] <= deflection_bound(par, {**x, "case": "diverge:csplant:2:75"})
    assert x["cond_max"] <= COND1_BOUND
    delta = np.sqrt(2 * par["gamma1"] * par["p_s"] * x["E_max"] / x["v_min"])
    assert par["p_atm"] - delta < x["p_min"] and x["p_max"] < par["p_s"] + delta, (x, delta)
    assert x["p_min"] > 0


def test_files_written(example):
    ex, res, out = example
    assert res["png"] == out / "diverging_controller.png" and res["png"].stat().st_size > 20_000
    with np.load(res["npz"]) as z:
        for p, r in res["runs"].items():
            assert np.array_equal(z[f"{p}/time"], r["rec"]["time"])
            assert np.array_equal(z[f"{p}/mdot_supply"], r["rec"]["mdot_supply"])
    with open(res["csv"], newline="") as f:
        rows = list(csv.DictReader(f))
    assert [row["plant"] for row in rows] == ["default", "two"]
    assert float(rows[0]["end_time_s"]) < DURATION and float(rows[1]["end_time_s"]) == pytest.approx(DURATION)
