"""examples/valve_saturation.py runs and shows the valve's limits (short version of the example)."""
import importlib
import sys

import numpy as np

from conftest import ROOT

sys.path.insert(0, str(ROOT / "examples"))


def test_valve_saturation_example(tmp_path, fmu_path):
    ex = importlib.import_module("valve_saturation")
    results, par = ex.main(["--duration", "0.5", "--out-dir", str(tmp_path)])
    assert (tmp_path / "valve_saturation.png").stat().st_size > 10_000
    step = results["step"]
    # +u_max on all valves: the pistons reach the upper stop within 0.5 s (measured 0.28 s) and the
    # chambers settle at the supply and the atmosphere (0.2 %: the bounce at the end stop)
    assert step["leg[1].x_pos"][-1] > par["d_max"] - par["d_min"] - 1e-3
    assert abs(step["leg[1].p_p"][-1] / par["p_s"] - 1) < 2e-3
    assert abs(step["leg[1].p_n"][-1] / par["p_atm"] - 1) < 2e-3
    # the settled valve draws no more air: the supply flow falls from its peak (~35 g/s) to ~0
    assert np.max(step["mdot_supply"]) > 0.02 and abs(step["mdot_supply"][-1]) < 1e-4
