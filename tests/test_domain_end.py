"""Beyond the envelope (docs/model.md 8.4, 11): a load large enough to empty a chamber with the
valves closed. Plain fmpy.simulate_fmu must return, in both interfaces, within a bounded wall time,
with the reason in the log and the results up to the last good time -- not loop or hang. Run in a
subprocess with a timeout, so that a hang fails the test."""
import json
import subprocess
import sys

import pytest

from conftest import ROOT

SCRIPT = r'''
import json, sys, time
import numpy as np
import fmpy
fmu, ftype = sys.argv[1], sys.argv[2]
# -8 kN on the 50 kg platform from t = 0.5 s: about 1.3 kN per leg, beyond what the closed
# chambers carry (2 A_pn p_m = 1005 N), with the valves closed (u = 0)
sig = np.array([(0.0, 0.0), (0.5, 0.0), (0.5, -8000.0), (3.0, -8000.0)],
               dtype=[("time", float), ("F_ext[3]", float)])
msgs = []
t0 = time.perf_counter()
r = fmpy.simulate_fmu(fmu, stop_time=3.0, input=sig, fmi_type=ftype,
                      output=[f"leg[{i}].{c}" for i in range(1, 7) for c in ("p_p", "p_n")],
                      logger=lambda *a: msgs.append(a[-1].decode()))
wall = time.perf_counter() - t0
P = np.array([r[n] for n in r.dtype.names if n != "time"])
print(json.dumps({"wall": wall, "t_end": float(r["time"][-1]), "n": len(r), "p_last_min": float(P[:, -1].min()),
                  "finite": bool(np.all(np.isfinite(P))), "messages": msgs}))
'''


@pytest.mark.parametrize("ftype", ["CoSimulation", "ModelExchange"])
def test_load_beyond_the_envelope_ends_the_simulation_cleanly(fmu_path, ftype):
    r = subprocess.run([sys.executable, "-c", SCRIPT, str(fmu_path), ftype], capture_output=True,
                       text=True, timeout=120, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-2000:]
    x = json.loads(r.stdout.strip().splitlines()[-1])
    # returned, quickly: measured 0.65 s (CS) and 0.75 s (ME); 60 s is a hang
    assert x["wall"] < 60, x["wall"]
    # results up to the last good time: after the load step, before the stop time
    assert 0.5 < x["t_end"] < 1.0 and x["n"] > 10, x
    assert x["finite"] and x["p_last_min"] > 0, x
    reason = [m for m in x["messages"] if "end of the model's domain" in m]
    assert len(reason) == 1, x["messages"][-5:]     # reported once
    m = reason[0]
    assert "chamber pressure p_n fell to 1000 Pa" in m and "Reduce the payload or the external wrench" in m, m
    assert ("fmi2Terminated is true" in m) if ftype == "CoSimulation" else ("terminateSimulation" in m), m


DIVERGE = r"""
import json, sys
sys.path[:0] = [sys.argv[1] + "/tests", sys.argv[1], sys.argv[1] + "/examples"]
import survival
msgs, ended = [], {}
res, t_end = survival.diverging_loop(2.0, {"frictionModel": 2, "m": 100.0}, "cs", messages=msgs, ended=ended)
print(json.dumps({"ended": ended.get("status"), "t_end": t_end, "last": msgs[-1] if msgs else ""}))
"""


def test_diverging_controller_with_a_payload_ends_cleanly(fmu_path):
    """The default PID with its gains' sign flipped drives the 100 kg platform (50 kg payload)
    down at full valve opening. The air cushion that stops the falling platform compresses a
    chamber far beyond p_s (measured 7.9 bar with 200 kg), and with the fixed mean pressure the
    other chamber is pulled to p_floor: a dynamic leg force beyond 2 A_pn p_m, outside the
    envelope of docs/model.md 8.4 (measured: the bare 50 kg platform survives, test_survival.py;
    75, 100 and 250 kg end at t = 0.90, 0.37 and 0.34 s). The run must end with fmi2Discard,
    fmi2Terminated and the domain reason, quickly, not hang."""
    r = subprocess.run([sys.executable, "-c", DIVERGE, str(ROOT)], capture_output=True, text=True,
                       timeout=300, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-2000:]
    x = json.loads(r.stdout.strip().splitlines()[-1])
    assert x["ended"] == 2 and x["t_end"] < 2.0, x  # fmi2Discard before the stop time
    assert "fmi2Terminated is true" in x["last"] and "end of the model's domain" in x["last"], x
