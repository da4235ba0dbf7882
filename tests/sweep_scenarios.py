"""A user scenario for stewartpneumatic.sweep's tests, as a user would write one: a callable
(fmu, start_values, options) -> result.  This module is NOT on the external test workers'
path: the study ships it to them by value (cloudpickle)."""
import numpy as np

from stewartpneumatic import CSPlant


def open_loop_valve_step(fmu, start_values, options):
    """Valve 1 at options['u1'] V from t = 0 (the others closed), Ts = 1 ms, for options['duration'] s:
    returns the columns the sweep's metrics know (time, u[i], pose.*) as a dict of arrays."""
    n = int(round(options["duration"] / 1e-3)) + 1
    names = ["pose.x", "pose.y", "pose.z", "pose.alpha", "pose.beta", "pose.gamma"]
    out = {k: np.empty(n) for k in ["time"] + names + [f"u[{i}]" for i in range(1, 7)]}
    u = [options["u1"], 0, 0, 0, 0, 0]
    with CSPlant(fmu, start_values=start_values, instance_name="user") as p:
        p.set({f"u[{i}]": u[i - 1] for i in range(1, 7)})
        for k in range(n):
            if k:
                p.advance(k * 1e-3)
            for name, v in zip(names, p.get(names)):
                out[name][k] = v
            out["time"][k] = k * 1e-3
            for i in range(1, 7):
                out[f"u[{i}]"][k] = u[i - 1]
    return out
