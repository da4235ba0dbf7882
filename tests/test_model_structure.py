"""ModelStructure dependencies are the model's true sparsity: perturb each state and input and
see which derivatives and outputs move. Declared-but-absent dependencies make importers slower;
missing ones make them wrong (a Jacobian entry treated as zero)."""
import numpy as np
import pytest
from fmpy import read_model_description

from harness import INPUT_NAMES, Instance


# the joint stops in contact (docs/model.md 6.1): every joint beyond a 0.3 rad limit at the tilted
# pose below (the home pose's joints lean 0.51 rad), a soft stop so that the rods can hold it, and a
# weak damper so that its moment stays positive at the random leg rates (no clamp: 6.1)
CONTACT = {"theta_A_max": 0.3, "theta_B_max": 0.3, "k_joint": 300.0, "c_joint": 10.0}


@pytest.mark.parametrize("friction_model,contact", [(1, False), (2, False), (1, True)])
def test_declared_dependencies_are_the_observed_ones(fmu_path, friction_model, contact):
    """Smooth friction: declared == observed (but for F_fr, which depends on the applied force
    only while stuck, and for the joint stops' moments M_A, M_B, which depend on the pose and
    twist only in contact: with every joint on its stop they are equal too). Stick-slip, all
    pistons stuck (the initial modes): observed is a subset (a stuck piston's acceleration is
    exactly 0, whatever the states), and the discrete outputs leg[i].stuck depend on no continuous
    variable (they change at events)."""
    md = read_model_description(str(fmu_path))
    inst = Instance(fmu_path)
    # a generic operating point: moving, deflected rods, pressures off equilibrium, tilted
    inst.fmu.setInteger([inst.vr["frictionModel"]], [friction_model])
    inst.initialize(params={"pose0.gamma": 0.1, "pose0.beta": -0.05, "c_B[1]": 0.02, **(CONTACT if contact else {})})
    x0 = inst.states()
    rng = np.random.default_rng(7)
    x0[2::5] += rng.uniform(-0.05, 0.05, 6)
    x0[4::5] += rng.uniform(-0.05, 0.05, 6)
    x0[0::5] += rng.uniform(-1e4, 1e4, 6)
    u0 = np.r_[rng.uniform(-2, 2, 6), rng.uniform(-20, 20, 6)]
    inst.set_named(dict(zip(INPUT_NAMES, u0)))
    inst.set_states(x0)

    states = [d.variable.derivative for d in md.derivatives]
    knowns = states + [v for v in md.modelVariables if v.causality == "input"]
    unknowns = [(u.variable, u.dependencies) for u in md.derivatives + md.outputs if u.variable.type == "Real"]
    stuck = [u for u in md.outputs if u.variable.type == "Boolean"]
    assert len(stuck) == 6 and all(u.dependencies == [] for u in stuck)
    stuck_vrs = [u.variable.valueReference for u in stuck]
    stuck0 = inst.fmu.getBoolean(stuck_vrs)
    names = [u.name for u, _ in unknowns]

    def evaluate():
        return np.array(inst.get(*names))

    def at(x, u):
        inst.set_states(x)
        inst.set_named(dict(zip(INPUT_NAMES, u)))
        return evaluate()

    # Forward kinematics is warm-started from the previous pose and stops at 1e-12 m, so a
    # value carries a little noise from the evaluation history. Measure that floor (base point
    # re-evaluated after every perturbation) and count a dependency only well above it.
    base = at(x0, u0)
    deltas, noise = [], np.zeros_like(base)
    for k, var in enumerate(knowns):
        x, u = x0.copy(), u0.copy()
        if k < 30:
            x[k] += {"p_d": 1e3, "x_pos": 1e-5, "d": 1e-5}.get(var.name.split(".")[-1], 1e-3)
        else:
            u[k - 30] += 0.1
        deltas.append(np.abs(at(x, u) - base))
        assert inst.fmu.getBoolean(stuck_vrs) == stuck0
        noise = np.maximum(noise, np.abs(at(x0, u0) - base))
    floor = 100 * noise + 1e-13 * np.abs(base)
    observed = {n: {var.name for var, dlt in zip(knowns, deltas) if dlt[j] > floor[j]}
                for j, n in enumerate(names)}
    inst.set_states(x0)
    inst.set_named(dict(zip(INPUT_NAMES, u0)))
    for u, deps in unknowns:
        declared = {d.name for d in deps}
        in_contact_only = u.name.endswith((".M_A", ".M_B")) and not contact
        if friction_model == 1 and not u.name.endswith(".F_fr") and not in_contact_only:
            assert observed[u.name] == declared, (u.name, sorted(observed[u.name] ^ declared))
        else:
            assert observed[u.name] <= declared, (u.name, sorted(observed[u.name] - declared))
    if friction_model == 2:
        assert stuck0 == [True] * 6
        # stuck pistons: their velocity and acceleration depend on nothing
        assert all(observed[f"der(leg[{i}].x_pos_dot)"] == set() for i in range(1, 7))
    inst.free()
