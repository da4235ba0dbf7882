"""Issue 8's survival matrix: the plant takes every valve command in its declared range, for any
duration, with payloads and a wrench inside the envelope (docs/model.md 8.4), through plain
fmpy.simulate_fmu (both interfaces) and the Plant/CSPlant drivers, with both friction models.
Each group runs in its own process with a timeout (tests/survival.py), so a hang fails the test.

Asserted for every run: it reaches its stop time (no domain error, no termination), every
recorded output is finite, and every chamber pressure lies within [p_atm - delta, p_s + delta],
where delta = sqrt(2 gamma1 p_s E_max / v_min) is the isentropic overshoot bound of
docs/model.md 8.4: a chamber can be pushed beyond the valve's source pressure only by the
kinetic energy E of the moving masses (platform and pistons, the largest seen in the run)
compressing a gas volume (at least v_min, the smallest chamber volume seen); for small runs it is
tight, for the violent resonant ones (the sine sweep) loose. Held saturation is checked tighter:
after 10 s the pressures have settled at p_s and p_atm (within 0.2 %).

Both plant FMUs run the matrix: the default one and the two-chamber one (docs/model.md 8.5).
With SP_SURVIVAL_T=10 the runs listed in ENDS end early instead, cleanly, at their documented
reason (docs/validation.md): on the default FMU the pressure floor of its fixed mean, on the
two-chamber FMU none (the joint stops, issue 28, keep the platform inside its workspace). Every
run, to its end: no joint beyond its limit by more than the stop's deflection under the largest
load (deflection_bound), cond1(J) below COND1_BOUND."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest
from fmpy import read_model_description

from conftest import ROOT

import survival  # tests/survival.py (conftest puts tests/ on the path)

SURVIVAL = ROOT / "tests" / "survival.py"
HOLDS = [f"hold_{leg}{s}" for leg in ("all", 1, 2, 3, 4, 5, 6) for s in "+-"]

GROUPS = {
    # plain fmpy.simulate_fmu, Co-Simulation (fmpy's default), held saturation with default arguments
    "cs-hold-stickslip": [f"{h}:fmpy-cs:2" for h in HOLDS],
    "cs-hold-smooth": ["hold_all+:fmpy-cs:1", "hold_all-:fmpy-cs:1", "hold_1+:fmpy-cs:1", "hold_4-:fmpy-cs:1"],
    # plain fmpy.simulate_fmu, Model Exchange (fmpy's CVODE)
    "me-hold": ["hold_all+:fmpy-me:2", "hold_all-:fmpy-me:2", "hold_1+:fmpy-me:2", "hold_1-:fmpy-me:2",
                "hold_all+:fmpy-me:1", "hold_all-:fmpy-me:1"],
    # commands changing every 1 ms, Co-Simulation: fmpy at a 1 ms output interval and CSPlant
    "cs-1khz-stickslip": ["random:fmpy-cs:2", "bang:csplant:2", "sweep:csplant:2", "diverge:csplant:2",
                          "wrench:fmpy-cs:2"],
    "cs-1khz-smooth": ["random:csplant:1", "bang:fmpy-cs:1", "sweep:csplant:1", "diverge:csplant:1",
                       "wrench:csplant:1"],
    # payloads 0, 50 and 200 kg on the 50 kg platform (m = 50 is every other case)
    "cs-payload": ["hold_all+:fmpy-cs:2:100", "hold_all-:fmpy-cs:2:250", "hold_all+:fmpy-cs:1:250",
                   "random:csplant:2:100", "random:csplant:2:250", "random:csplant:1:250"],
    # commands changing every 1 ms through Model Exchange: fmpy.simulate_fmu and the Plant driver
    "me-1khz": ["random:fmpy-me:2", "bang:plant:2", "sweep:plant:1", "diverge:plant:2", "random:plant:1:250"],
    # the diverging PID with payloads of 25, 50 and 200 kg (issue 20): the default FMU ends at the
    # dynamic overload of its fixed mean pressure (docs/model.md 8.4), the two-chamber one later
    "cs-diverge-payload": ["diverge:csplant:2:75", "diverge:csplant:2:100", "diverge:csplant:2:250"],
}


@pytest.fixture(scope="module")
def params(fmu_path):
    md = read_model_description(str(fmu_path))
    return {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter"}


def _run(cases, timeout, plant="default"):
    env = dict(os.environ)
    r = subprocess.run([sys.executable, str(SURVIVAL), "--plant", plant, *cases], capture_output=True, text=True,
                       timeout=timeout, env=env, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-3000:]
    rows = [json.loads(line) for line in r.stdout.splitlines() if line.startswith("{")]
    assert [x["case"] for x in rows] == cases
    return rows


# Runs that end before SP_SURVIVAL_T = 10 s, cleanly, at a documented reason (docs/validation.md):
# plant -> case -> what the FMU's last message must say (every string). The default FMU: the dynamic
# overload of its fixed mean pressure (docs/model.md 8.4). The two-chamber FMU carries every run to
# its end: before the joint stops (issue 28) its runs past the overload walked the platform to the
# edge of its workspace (joints far beyond their limits, the leg Jacobian near-singular) and ended
# there; the stops hold the platform inside its workspace (every run reaches 10 s).
PRESSURE = ("chamber pressure p_",)                          # the domain end at p_floor (model.md 11)
ENDS = {
    # (measured at SP_SURVIVAL_T=10: the diverging PID at 2.40 s (smooth), 2.45 s (stick-slip, CS and
    # ME), with 25 / 50 / 200 kg at 0.90 / 0.36 / 0.41 s; the random runs with the wrench, which
    # ended at the pressure floor or a singular pose before the joint stops, reach 10 s)
    "default": {"diverge:csplant:1": PRESSURE, "diverge:csplant:2": PRESSURE, "diverge:csplant:2:75": PRESSURE,
                "diverge:csplant:2:100": PRESSURE, "diverge:csplant:2:250": PRESSURE,
                "diverge:plant:2": PRESSURE},
    "two": {},
}

# cond1(J) of the leg Jacobian: no pose the joint stops allow (every joint within its limit plus
# 0.03 rad, more than any run's deflection below; every leg length within [d_lo, d_hi]) has it
# above 43.5 (the largest of 200 constrained maximisations from fixed-seed starts,
# tests/test_joint_stops.py::test_the_stops_keep_the_mechanism_away_from_singular_poses, which
# asserts that it stays below this bound); 21.7 at pose0. Without the stops the runs ended at
# 1.8e3 to 1.2e5.
COND1_BOUND = 50.0


def deflection_bound(params, x):
    """The most a joint may be beyond its limit in run x (docs/model.md 6.1): the stop's deflection
    under the largest load the legs can exert, statically e_stat = (6 F_leg,max + m g + |F_ext| +
    |M_ext| / r_B) d_hi / k_joint (every leg at its largest force A_pn max(p_s - p_atm, 2 p_m) +
    F_s0, the weight, the wrench, at the largest lever d_hi), doubled for a load that comes
    suddenly (a spring's peak under a step load), plus what an impact adds: the run's largest
    kinetic energy E_max (x["E_max"]) absorbed by one stop alone, sqrt(2 E_max / k_joint)."""
    P = params
    stroke = P["d_max"] - P["d_min"]
    d_hi = P["d_max"] + 0.05 * stroke
    F_leg = P["A_pn"] * max(P["p_s"] - P["p_atm"], 2 * P["p_m"]) + P["F_s0"]
    W = survival.WRENCH if x["case"].startswith("wrench") else np.zeros(6)
    m = float(x["case"].split(":")[3]) if len(x["case"].split(":")) > 3 else 50.0
    e_stat = (6 * F_leg + m * P["g"] + np.linalg.norm(W[:3]) + np.linalg.norm(W[3:]) / P["r_B"]) * d_hi / P["k_joint"]
    return 2 * e_stat + np.sqrt(2 * x["E_max"] / P["k_joint"])


def check_clean_end(x, plant):
    """An early end as the termination rule asks (docs/model.md 11): the FMU said why, once, and
    that the simulation ends (Co-Simulation: fmi2Terminated; Model Exchange: terminateSimulation
    from fmi2NewDiscreteStates); the run returned promptly with the results so far."""
    why = ENDS[plant].get(x["case"])
    assert why is not None, x
    last = x["messages"][-1]
    said = ("fmi2Terminated is true", "the FMU requests the end of the simulation")
    assert any(s in last for s in said) and all(w in last for w in why), x
    assert sum(any(s in m for s in said) for m in x["messages"]) == 1, x
    assert x["wall"] < 120, x


@pytest.mark.parametrize("plant", ["default", "two"])
@pytest.mark.parametrize("group", list(GROUPS))
def test_survival_matrix(group, plant, params, fmu_path):
    """The matrix on the default FMU and on the two-chamber FMU (docs/model.md 8.5): what the
    module docstring says, for both; with SP_SURVIVAL_T=10 the runs of ENDS end cleanly instead."""
    T_fast = float(os.environ.get("SP_SURVIVAL_T", "2"))
    # a bound on the group's wall time so that a hang fails: generous against the measured
    # cost (~3 s a held 10 s run, ~3 ms a 1 kHz step on a loaded 2-core machine)
    timeout = 120 + len(GROUPS[group]) * (60 + 6 * T_fast * 10)
    rows = _run(GROUPS[group], timeout, plant)
    out = ROOT / "results" / "survival"
    out.mkdir(parents=True, exist_ok=True)
    name = group if plant == "default" else f"two-{group}"
    (out / f"{name}.json").write_text(json.dumps(rows, indent=1))   # the figures of docs/validation.md
    g, p_s, p_atm = params["gamma1"], params["p_s"], params["p_atm"]
    for x in rows:
        # the pressures up to the end, for the runs that end early too
        assert x["finite"], x
        # the joints (issue 28): no joint further beyond its limit than its stop yields under the
        # largest load (deflection_bound), the mechanism well conditioned throughout
        assert x["excess_max"] <= deflection_bound(params, x), (x["case"], x["excess_max"], deflection_bound(params, x))
        assert x["cond_max"] <= COND1_BOUND, (x["case"], x["cond_max"])
        delta = np.sqrt(2 * g * p_s * x["E_max"] / x["v_min"])
        assert p_atm - delta < x["p_min"] and x["p_max"] < p_s + delta, (x, delta)
        assert x["p_min"] > 0
        if x["t_end"] < x["T"] - 1e-9:
            check_clean_end(x, plant)
            continue
        assert x["t_end"] == pytest.approx(x["T"], abs=1e-9), x
        assert not any("Discard" in m or "domain" in m for m in x["messages"]), x
        if x["case"].startswith("hold_all"):
            # saturated and settled against the end stops after 10 s: every chamber at p_s or
            # p_atm (within 0.2 %: the valve's laminar region holds the last of the drop)
            assert abs(x["p_end_max"] / p_s - 1) < 2e-3 and abs(x["p_end_min"] / p_atm - 1) < 2e-3, x


def test_wrench_is_inside_the_envelope(fmu_path):
    """The survival wrench (on the 50 kg platform) and the heaviest payload (m = 250 kg, no
    wrench) load no leg beyond 3/4 of the valve's A_pn (p_s - p_atm): static rod forces of the
    initial equilibrium."""
    sys.path.insert(0, str(ROOT / "tests"))
    import survival
    from stewartpneumatic import CSPlant
    from stewartpneumatic.plant import INPUT_NAMES
    md = read_model_description(str(fmu_path))
    P = {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter"}
    cap = P["A_pn"] * (P["p_s"] - P["p_atm"])
    for m, W in ((50.0, survival.WRENCH), (250.0, np.zeros(6))):
        w = dict(zip(INPUT_NAMES[6:], W))
        with CSPlant(fmu_path, start_values={"m": m}, inputs0=w) as p:
            F = p.get([f"leg[{i}].F" for i in range(1, 7)])
        assert np.max(np.abs(F)) < 0.75 * cap, (m, F, cap)


def test_workspace_edge_reason_names_the_joints_and_since_when(monkeypatch):
    """Without the joint stops (jointModel = 1, the limits only warned about: the model of earlier
    versions) the two-chamber FMU's diverging PID (stick-slip, 50 kg) ends at the edge of the workspace
    (docs/model.md 11): the reason gives the last accepted pose's cond1(J), far above its value at
    pose0 (measured 2.29e4 against 21.7), and each joint beyond its limit with the time it was
    first seen there, which is the time of that leg's last joint-limit warning (the warnings come
    from the same accepted states)."""
    import re
    sys.path.insert(0, str(ROOT / "tests"))
    import survival
    monkeypatch.setattr(survival, "FMU", survival.PLANTS["two"])
    messages, ended = [], {}
    _, t_end = survival.diverging_loop(4.0, {"frictionModel": 2, "m": 50.0, "jointModel": 1}, "cs", messages,
                                          ended)
    assert t_end < 4.0 and ended, t_end
    last = messages[-1]
    assert "fmi2Terminated is true" in last and "forward kinematics did not converge" in last, last
    cond, cond0 = (float(v) for v in re.search(r"has cond1\(J\) = (\S+) \((\S+) at pose0\)", last).groups())
    assert cond > 100 * cond0, last
    since = {int(leg): float(t) for leg, t in re.findall(r"(\d) \(since t = (\S+) s\)", last)}
    assert since, last
    warned = {}
    for m in messages[:-1]:
        w = re.match(r"t = (\S+) s: leg (\d) joint angle beyond its limit", m)
        if w:
            warned[int(w.group(2))] = float(w.group(1))
    for leg, t in since.items():
        assert leg in warned and t == pytest.approx(warned[leg], rel=1e-3), (leg, t, warned)
    assert max(since.values()) < t_end
