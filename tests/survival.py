#!/usr/bin/env python3
"""The survival matrix of the physical valve (issue 8, docs/validation.md): valve commands that
controller tests feed a plant -- held saturation, random commands, bang-bang, a sine sweep, a
diverging controller -- with payloads and an external wrench inside the envelope of
docs/model.md 8.4, through plain fmpy.simulate_fmu (CS and ME) and through the project's
Plant/CSPlant drivers.

Each case runs in its own process (tests/test_survival.py starts it with a timeout, so a hang
fails the test instead of freezing CI) and prints one JSON line per run:

    python tests/survival.py [--plant two] CASE [CASE ...]     e.g.  hold_all+ random:cs:1 bang:me:2

A case name is KIND[:DRIVER[:FRICTION[:MASS]]] (defaults: fmpy-cs, 2, 50); see CASES below.
--plant two runs the two-chamber FMU (dist/StewartPneumaticTwoChamber.fmu, docs/model.md 8.5)
instead of the default one.
"""
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests"), str(ROOT / "examples")]

from fmpy import read_model_description, simulate_fmu  # noqa: E402

from harness import held_input_signal  # noqa: E402
from stewartpneumatic import CSPlant, Plant  # noqa: E402
from stewartpneumatic.plant import INPUT_NAMES  # noqa: E402

PLANTS = {"default": ROOT / "dist" / "StewartPneumatic.fmu",
          "two": ROOT / "dist" / "StewartPneumaticTwoChamber.fmu"}
FMU = PLANTS["default"]
DT = 1e-3
U_MAX = 10.0
LEGS = range(1, 7)
PRESSURES = [f"leg[{i}].{c}" for i in LEGS for c in ("p_p", "p_n")]
KINETIC = ["vel[1]", "vel[2]", "vel[3]", "omega[1]", "omega[2]", "omega[3]"] + \
          [f"leg[{i}].x_pos_dot" for i in LEGS] + [f"leg[{i}].x_pos" for i in LEGS]
# the joints and the pose (issue 28): the largest excess beyond a joint limit, the stops' moments,
# and cond1(J) of the leg Jacobian along the run
POSE = [f"pose.{c}" for c in ("x", "y", "z", "alpha", "beta", "gamma")]
JOINTS = [f"leg[{i}].{q}" for i in LEGS for q in ("theta_A", "theta_B", "M_A", "M_B")]
RECORDED = PRESSURES + KINETIC + POSE + JOINTS


def cond1_of_poses(params, poses):
    """cond1(J) = ||J||_1 ||J^-1||_1 of the leg Jacobian (rows [s_i, (R b_i) x s_i], docs/model.md 3)
    at each pose (n x 6), the geometry of docs/model.md 1."""
    import default_scenario as ds
    a, b = ds.geometry(params)
    out = np.empty(len(poses))
    for k, q in enumerate(poses):
        ca, sa, cb, sb, cg, sg = np.cos(q[3]), np.sin(q[3]), np.cos(q[4]), np.sin(q[4]), np.cos(q[5]), np.sin(q[5])
        R = np.array([[ca * cb, ca * sb * sg - sa * cg, ca * sb * cg + sa * sg],
                      [sa * cb, sa * sb * sg + ca * cg, sa * sb * cg - ca * sg],
                      [-sb, cb * sg, cb * cg]])
        Rb = b @ R.T
        D = q[:3] + Rb - a
        s = D / np.linalg.norm(D, axis=1)[:, None]
        J = np.hstack([s, np.cross(Rb, s)])
        out[k] = np.linalg.norm(J, 1) * np.linalg.norm(np.linalg.inv(J), 1)
    return out


def commands(kind, T, seed=1):
    """Valve commands (n x 6) on the 1 ms grid t (n), held on [t_k, t_k+1); wrench (n x 6)."""
    t = np.round(np.arange(0.0, T + DT / 2, DT), 12)
    n = len(t)
    U = np.zeros((n, 6))
    if kind.startswith("hold"):          # hold_all+, hold_all-, hold_3+, ...
        legs, sign = kind[5:-1], 1.0 if kind[-1] == "+" else -1.0
        cols = list(range(6)) if legs == "all" else [int(legs) - 1]
        U[:, cols] = sign * U_MAX
    elif kind == "random":               # uniform in [-u_max, u_max], a new value every 1 ms
        U[:] = np.random.default_rng(seed).uniform(-U_MAX, U_MAX, size=(n, 6))
    elif kind == "bang":                 # +-u_max at 1 kHz, all legs in phase
        U[:] = np.where(np.arange(n) % 2 == 0, U_MAX, -U_MAX)[:, None]
    elif kind == "sweep":                # u_max sin of a log sweep 0.1 -> 100 Hz over T
        f0, f1 = 0.1, 100.0
        k = np.log(f1 / f0) / T
        phase = 2 * np.pi * f0 * (np.exp(k * t) - 1) / k
        U[:] = (U_MAX * np.sin(phase))[:, None]
    else:
        raise ValueError(kind)
    return t, U


def wrench(kind, n):
    W = np.zeros((n, 6))
    if kind == "wrench":                 # inside the envelope (docs/model.md 8.4), see WRENCH
        W[:] = WRENCH
    return W


# A lateral push, a downward load and a pitching moment on the 50 kg platform: static rod forces
# at most 390 N, half the valve's 754 N per leg (checked by test_wrench_is_inside_the_envelope).
WRENCH = np.array([150.0, -100.0, -1500.0, 20.0, 40.0, 0.0])


def _summary(name, res, t_end, T, wall, params, messages=()):
    P = np.array([res[n] for n in PRESSURES])
    allv = np.array([res[n] for n in res if n != "time"], dtype=float)
    m = params["m"]
    vel = np.array([res[f"vel[{k}]"] for k in (1, 2, 3)])
    om = np.array([res[f"omega[{k}]"] for k in (1, 2, 3)])
    xd = np.array([res[f"leg[{i}].x_pos_dot"] for i in LEGS])
    xp = np.array([res[f"leg[{i}].x_pos"] for i in LEGS])
    I_max = max(params["I_xx"], params["I_yy"], params["I_zz"])
    E = 0.5 * m * (vel ** 2).sum(0) + 0.5 * I_max * (om ** 2).sum(0) + 0.5 * params["M_p"] * (xd ** 2).sum(0)
    stroke = params["d_max"] - params["d_min"]
    v_min = min(params["V_0p"] + params["A_pn"] * xp.min(), params["V_0n"] + params["A_pn"] * (stroke - xp.max()))
    tA = np.array([res[f"leg[{i}].theta_A"] for i in LEGS]) - params["theta_A_max"]
    tB = np.array([res[f"leg[{i}].theta_B"] for i in LEGS]) - params["theta_B_max"]
    tau = np.array([res[f"leg[{i}].{q}"] for i in LEGS for q in ("M_A", "M_B")])
    poses = np.array([res[c] for c in POSE]).T
    cond = cond1_of_poses(params, poses[np.isfinite(poses).all(axis=1)])
    return {"case": name, "t_end": float(t_end), "T": T, "wall": wall, "finite": bool(np.all(np.isfinite(allv))),
            "p_min": float(P.min()), "p_max": float(P.max()), "E_max": float(E.max()),
            "p_end_min": float(P[:, -1].min()), "p_end_max": float(P[:, -1].max()),
            "v_min": float(v_min),
            "excess_max": float(max(tA.max(), tB.max())), "tau_max": float(tau.max()),
            "cond_max": float(cond.max()), "theta_max": float(max(tA.max() + params["theta_A_max"],
                                                                   tB.max() + params["theta_B_max"])),
            "messages": [m.decode(errors="replace") if isinstance(m, bytes) else str(m) for m in messages][-5:]}


def diverging_loop(T, start, interface, messages=None, ended=None):
    """The default scenario's controller (examples/default_scenario.py) with the sign of every
    gain flipped: positive feedback, the valves run into saturation and stay there. Returns the
    records up to the end and the time reached; messages (a list) receives the FMU's warnings and
    worse, ended (a dict) the status of the call that ended the run early ("status")."""
    import default_scenario as ds
    g = ds.Gains()
    flipped = ds.Gains(Kp=-g.Kp, Ki=-g.Ki, Kd=-g.Kd, Kff=-g.Kff, Tf=g.Tf, Tt=g.Tt)
    cls = CSPlant if interface == "cs" else Plant
    outputs = RECORDED
    n = int(round(T / ds.TS)) + 1
    res = {k: np.empty(n) for k in outputs}
    with cls(FMU, start_values=start) as plant:
        par = {v.name: float(v.start) for v in plant.md.modelVariables if v.causality == "parameter"}
        a, b = ds.geometry(par)
        pose0 = np.array([par[f"pose0.{c}"] for c in ds.POSE_NAMES])
        legs = [f"leg[{i}].d" for i in LEGS]
        pid = ds.LegPID(flipped, par["u_max"], ds.TS, plant.get(legs))
        from fmpy.fmi1 import FMICallException
        k_done = n
        try:
            for k in range(n):
                if k > 0:
                    plant.advance(k * ds.TS)
                for c, v in zip(outputs, plant.get(outputs)):
                    res[c][k] = v
                q_ref, q_ref_dot = ds.reference_pose(k * ds.TS, pose0)
                u = pid.update(ds.ik(a, b, q_ref)[0], ds.leg_rates(a, b, q_ref, q_ref_dot), plant.get(legs))
                if k < n - 1:
                    plant.set({f"u[{i}]": ui for i, ui in zip(LEGS, u)})
        except FMICallException as e:  # the run ended early: summarised with the FMU's reason
            k_done = k
            if ended is not None:
                ended["status"] = e.status
        except RuntimeError as e:  # Model Exchange: the FMU requested termination (a domain end)
            if "requested termination" not in str(e):
                raise
            k_done = k
            if ended is not None:
                ended["status"] = "terminate"
        if messages is not None:
            messages[:] = [m[2] for m in plant.messages if m[0] >= 1]
        return {c: v[:max(k_done, 1)] for c, v in res.items()}, plant.time


def run_case(name):
    parts = name.split(":")
    kind = parts[0]
    driver = parts[1] if len(parts) > 1 else "fmpy-cs"
    friction = int(parts[2]) if len(parts) > 2 else 2
    mass = float(parts[3]) if len(parts) > 3 else 50.0
    md = read_model_description(str(FMU))
    params = {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter"}
    start = {"frictionModel": friction, "m": mass}
    params.update(start)
    # Held commands run 10 s with plain default arguments (cheap). Commands that change every
    # 1 ms restart the solver at each step: SP_SURVIVAL_T seconds (default 2; the full matrix is
    # SP_SURVIVAL_T=10, docs/validation.md), a quarter of that through Model Exchange.
    T = 10.0 if kind.startswith("hold") else float(os.environ.get("SP_SURVIVAL_T", "2"))
    if driver in ("fmpy-me", "plant") and not kind.startswith("hold"):
        T /= 4
    t0 = time.perf_counter()
    messages = []
    if kind == "diverge":
        res, t_end = diverging_loop(T, start, "me" if driver in ("plant", "fmpy-me") else "cs", messages)
        return _summary(name, res, t_end, T, time.perf_counter() - t0, params, messages)
    base = kind.split("+")[0] if kind in ("wrench",) else kind
    t, U = commands("random" if base == "wrench" else base, T)
    W = wrench(kind, len(t))
    inputs = np.hstack([U, W])
    outputs = RECORDED
    if driver in ("fmpy-cs", "fmpy-me"):
        held = kind.startswith("hold") and not W.any()
        sig = held_input_signal(t, inputs)
        kw = {} if held else {"output_interval": DT}   # held: plain default arguments
        r = simulate_fmu(str(FMU), stop_time=T, input=sig, start_values=start, output=outputs,
                         fmi_type="CoSimulation" if driver == "fmpy-cs" else "ModelExchange",
                         logger=lambda *a: messages.append(a[-1]), **kw)
        res = {n: r[n] for n in outputs}
        return _summary(name, res, r["time"][-1], T, time.perf_counter() - t0, params, messages)
    from fmpy.fmi1 import FMICallException
    cls = CSPlant if driver == "csplant" else Plant
    res = {n: np.empty(len(t)) for n in outputs}
    inputs0 = dict(zip(INPUT_NAMES, inputs[0]))
    with cls(FMU, start_values=start, inputs0=inputs0) as p:
        k_done = len(t)
        try:
            for k in range(len(t)):
                if k > 0:
                    p.advance(t[k])
                for n, v in zip(outputs, p.get(outputs)):
                    res[n][k] = v
                if k < len(t) - 1 and (k == 0 or np.any(inputs[k] != inputs[k - 1])):
                    p.set(dict(zip(INPUT_NAMES, inputs[k])))
        except FMICallException:  # the run ended early: summarised with the FMU's reason
            k_done = k
        res = {n: v[:max(k_done, 1)] for n, v in res.items()}
        t_end = p.time
        msgs = [m[2] for m in p.messages if m[0] >= 1]
    return _summary(name, res, t_end, T, time.perf_counter() - t0, params, msgs)


if __name__ == "__main__":
    args = sys.argv[1:]
    if args[:1] == ["--plant"]:
        FMU, args = PLANTS[args[1]], args[2:]
    for case in args:
        print(json.dumps(run_case(case)), flush=True)
