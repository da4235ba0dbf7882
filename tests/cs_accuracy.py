"""Scenarios for the accuracy of the Co-Simulation integrators (issue 9), shared by
tests/test_cs_methods.py and the command that measured the baselines:

    .venv/bin/python tests/cs_accuracy.py [fmu]      # prints every scenario's error per method

Each scenario is a run of 1 ms fmi2DoStep calls with inputs held over each step; its error is
the largest deviation, over all communication points, of the positions (pose.x/y/z and the six
leg lengths leg[i].d, in m) from a tight reference run (cs.method = bdf, cs.rtol = cs.atol =
1e-10)."""
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
for p in (ROOT, ROOT / "tests", ROOT / "examples"):
    if str(p) not in sys.path:
        sys.path.insert(0, str(p))

from harness import INPUT_NAMES, CSInstance  # noqa: E402

H = 1e-3
POS = ["pose.x", "pose.y", "pose.z"] + [f"leg[{i}].d" for i in range(1, 7)]
METHODS = {"auto": 1, "explicit": 2, "implicit": 3, "bdf": 4}


def _reversal(t):
    """Valve 1 by a 1 V, 1 Hz sine (examples/stick_slip_cycle.py): the piston sticks at each
    reversal and breaks away again."""
    U = np.zeros((len(t), 12))
    U[:, 0] = np.sin(2 * np.pi * t)
    return U


def _end_stop(t):
    """All valves at -3 V for 0.6 s: every piston runs into its lower end stop, bounces and
    settles (tests/test_stick_slip.py)."""
    U = np.zeros((len(t), 12))
    U[t < 0.6, :6] = -3.0
    return U


OPEN_LOOP = {"reversal": (_reversal, 1.5), "end_stop": (_end_stop, 1.2)}


def run_open_loop(fmu_path, scenario, method=None, rtol=1e-6, extra=None, int_params=None):
    """Positions at every communication point, the instance's messages, and the instance."""
    U_fn, T = OPEN_LOOP[scenario]
    inst = CSInstance(fmu_path)
    ip = dict(int_params or {})
    if method is not None:
        ip["cs.method"] = METHODS[method]
    inst.initialize(params={"cs.rtol": rtol, "cs.atol": rtol, **(extra or {})}, int_params=ip or None)
    n = int(round(T / H))
    t = np.arange(n + 1) * H
    U = U_fn(t)
    rows = [inst.get(*POS)]
    for k in range(n):
        inst.set_named(dict(zip(INPUT_NAMES, U[k])))
        inst.step(H)
        rows.append(inst.get(*POS))
    inst.free()
    return t, np.array(rows), inst


def run_default(fmu_path, method=None, rtol=1e-6, duration=2.0):
    """The default closed-loop scenario (examples/default_scenario.py), first `duration` s."""
    import default_scenario as ds
    from stewartpneumatic import CSPlant

    orig = CSPlant.__init__

    def init(self, *a, **kw):  # the scenario's plant, with the method chosen
        if method is not None:
            kw["start_values"] = {**(kw.get("start_values") or {}), "cs.method": METHODS[method]}
        orig(self, *a, **kw)

    CSPlant.__init__ = init
    try:
        rec, _, _ = ds.simulate_closed_loop(duration=duration, fmu_path=fmu_path, rtol=rtol)
    finally:
        CSPlant.__init__ = orig
    cols = [f"pose.{n}" for n in "xyz"] + [f"leg[{i}].d" for i in range(1, 7)]
    return rec["time"], np.column_stack([rec[c] for c in cols])


def error(rows, ref):
    return float(np.max(np.abs(rows - ref)))


if __name__ == "__main__":
    fmu = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "dist" / "StewartPneumatic.fmu"
    methods = sys.argv[2].split(",") if len(sys.argv) > 2 else [None]
    for sc in ["default", *OPEN_LOOP]:
        if sc == "default":
            _, ref = run_default(fmu, method=None if methods == [None] else "bdf", rtol=1e-10)
        else:
            _, ref, _ = run_open_loop(fmu, sc, method=None if methods == [None] else "bdf", rtol=1e-10)
        for m in methods:
            if sc == "default":
                _, rows = run_default(fmu, method=m)
            else:
                _, rows, _ = run_open_loop(fmu, sc, method=m)
            print(f"{sc:9s} {str(m):9s} rtol 1e-6: max position error vs bdf 1e-10 = {error(rows, ref):.3e} m")
