#!/usr/bin/env python3
"""Generate the C variable table (model_vars.h) from modelDescription.xml.

modelDescription.xml is the one source of truth for value references, names, start values and
nominals. This script maps every variable name to its place in the physics structs
(fmu_src/physics.h) by a fixed naming rule and writes a table the FMI glue uses for get/set. It
fails (non-zero exit) when the XML and the model disagree: an unknown name, a state out of the
required order, a derivative that points at the wrong state, duplicate value references. The
generated header also carries compile-time checks that every field of SP_Params, SP_Inputs and
SP_Outputs has exactly one variable (offsetof into a struct member that does not exist fails to
compile; a struct member without a variable fails the size checks).

Usage: gen_vars.py modelDescription.xml out/model_vars.h
"""
import re
import sys
import xml.etree.ElementTree as ET

# A leg's states: the chamber unit's pneumatic ones (fmu_src/chamber_*/chamber_layout.h), then the
# mechanical ones. Which layout a modelDescription has follows from its Derivatives (main()).
MECHANICAL = ["x_pos", "x_pos_dot", "d", "d_dot"]
LAYOUTS = {"mean": ["p_d"] + MECHANICAL, "two": ["p_p", "p_n"] + MECHANICAL}
STATES = LAYOUTS["mean"]
POSE = ["x", "y", "z", "alpha", "beta", "gamma"]
LEG_OUTPUTS = ["F", "p_p", "p_n", "theta_A", "theta_B", "p_d", "F_fr", "mdot_p", "mdot_n", "M_A", "M_B"]
SCALAR_OUTPUTS = ["mdot_supply"]


def fail(msg):
    sys.exit(f"gen_vars.py: {msg}")


def c_double(x):
    return repr(float(x))


def classify(name, causality, vtype):
    """Return (kind, C expression for the position) of a variable name."""
    if vtype == "Enumeration":
        if name != "cs.method" or causality != "parameter":
            fail(f"Enumeration variable {name}: only the cs.method parameter is supported")
        return "SP_VK_CSMETHOD", "0"
    if vtype == "Integer" and name == "cs.methodNumber" and causality == "parameter":
        return "SP_VK_CSMETHODNUM", "0"
    if vtype == "Integer":
        if causality != "parameter" or not re.fullmatch(r"\w+", name):
            fail(f"Integer variable {name}: only plain Integer parameters are supported")
        return "SP_VK_IPARAM", f"offsetof(SP_IntParams, {name})"
    if vtype == "Boolean":
        m = re.fullmatch(r"leg\[(\d)\]\.stuck", name)
        if not m or causality != "output":
            fail(f"Boolean variable {name}: only the leg[i].stuck outputs are supported")
        return "SP_VK_STUCK", str(int(m.group(1)) - 1)
    if vtype != "Real":
        fail(f"{name}: type {vtype} is not supported")
    m = re.fullmatch(r"der\(leg\[(\d)\]\.(\w+)\)", name)
    if m and m.group(2) in STATES:
        return "SP_VK_DERIV", f"SP_IDX({int(m.group(1)) - 1}, {STATES.index(m.group(2))})"
    m = re.fullmatch(r"leg\[(\d)\]\.(\w+)", name)
    if m and m.group(2) in STATES:
        return "SP_VK_STATE", f"SP_IDX({int(m.group(1)) - 1}, {STATES.index(m.group(2))})"
    if m and m.group(2) in LEG_OUTPUTS and causality == "output":
        return "SP_VK_OUTPUT", f"offsetof(SP_Outputs, {m.group(2)}[{int(m.group(1)) - 1}])"
    if causality == "input":
        m = re.fullmatch(r"(u|F_ext|M_ext)\[(\d)\]", name)
        if not m:
            fail(f"input {name} has no place in SP_Inputs")
        return "SP_VK_INPUT", f"offsetof(SP_Inputs, {m.group(1)}[{int(m.group(2)) - 1}])"
    if causality == "output":
        m = re.fullmatch(r"pose\.(\w+)", name)
        if m and m.group(1) in POSE:
            return "SP_VK_OUTPUT", f"offsetof(SP_Outputs, pose[{POSE.index(m.group(1))}])"
        m = re.fullmatch(r"(vel|omega)\[(\d)\]", name)
        if m:
            return "SP_VK_OUTPUT", f"offsetof(SP_Outputs, {m.group(1)}[{int(m.group(2)) - 1}])"
        if name in SCALAR_OUTPUTS:
            return "SP_VK_OUTPUT", f"offsetof(SP_Outputs, {name})"
        fail(f"output {name} has no place in SP_Outputs")
    if causality == "parameter":
        m = re.fullmatch(r"cs\.(rtol|atol|h_max)", name)
        if m:
            return "SP_VK_SPARAM", f"offsetof(SP_SolverParams, {m.group(1)})"
        m = re.fullmatch(r"pose0\.(\w+)", name)
        if m and m.group(1) in POSE:
            return "SP_VK_PARAM", f"offsetof(SP_Params, pose0[{POSE.index(m.group(1))}])"
        m = re.fullmatch(r"(\w+)\[(\d)\]", name)
        if m:
            return "SP_VK_PARAM", f"offsetof(SP_Params, {m.group(1)}[{int(m.group(2)) - 1}])"
        if re.fullmatch(r"\w+", name):
            return "SP_VK_PARAM", f"offsetof(SP_Params, {name})"
    fail(f"variable {name} (causality {causality}) has no place in the model")


def layout_of(root):
    """The state layout of a modelDescription: the names of leg 1's derivatives in order."""
    global STATES
    svs = root.find("ModelVariables").findall("ScalarVariable")
    ders = root.find("ModelStructure").find("Derivatives").findall("Unknown")
    names = []
    for u in ders:
        m = re.fullmatch(r"der\(leg\[1\]\.(\w+)\)", svs[int(u.get("index")) - 1].get("name"))
        if m:
            names.append(m.group(1))
    for key, states in LAYOUTS.items():
        if names == states:
            STATES = states
            return key
    fail(f"leg 1's states {names} are none of the chamber units' layouts {LAYOUTS}")


def main(xml_path, out_path):
    root = ET.parse(xml_path).getroot()
    layout = layout_of(root)
    npl = len(STATES)
    guid = root.get("guid")
    rows, vrs, counts = [], set(), {}
    state_index_of_var, derivs = {}, []
    svs = root.find("ModelVariables").findall("ScalarVariable")
    for index, sv in enumerate(svs, start=1):
        name, vr = sv.get("name"), int(sv.get("valueReference"))
        causality = sv.get("causality", "local")
        real = next(iter(sv), None)  # the type element: Real, Integer or Boolean
        if real is None:
            fail(f"{name}: no type element")
        if vr in vrs:
            fail(f"duplicate value reference {vr} ({name})")
        vrs.add(vr)
        kind, pos = classify(name, causality, real.tag)
        counts[kind] = counts.get(kind, 0) + 1
        start = real.get("start")
        nominal = real.get("nominal", "1.0")
        if kind in ("SP_VK_PARAM", "SP_VK_IPARAM", "SP_VK_SPARAM", "SP_VK_CSMETHOD", "SP_VK_CSMETHODNUM", "SP_VK_INPUT") and start is None:
            fail(f"{name} needs a start value")
        if kind == "SP_VK_STATE":
            state_index_of_var[index] = pos
        if kind == "SP_VK_DERIV":
            derivs.append((name, real.get("derivative"), pos))
        rows.append((vr, kind, pos, name, start or "0.0", nominal, causality, sv.get("variability")))
    for name, target, pos in derivs:   # (a state may come after its derivative)
        if target is None or state_index_of_var.get(int(target)) != pos:
            fail(f"{name}: derivative attribute does not point at its state")

    # The state vector is the order of ModelStructure/Derivatives; it must be SP_IDX order.
    ders = root.find("ModelStructure").find("Derivatives").findall("Unknown")
    if len(ders) != 6 * npl:
        fail(f"expected {6 * npl} derivatives, found {len(ders)}")
    for k, u in enumerate(ders):
        sv = svs[int(u.get("index")) - 1]
        want = f"der(leg[{k // npl + 1}].{STATES[k % npl]})"
        if sv.get("name") != want:
            fail(f"state {k} must be {want}, found {sv.get('name')}")
    nominals = {}
    for vr, kind, pos, name, start, nominal, _, _ in rows:
        if kind == "SP_VK_STATE":
            m = re.fullmatch(r"leg\[(\d)\]\.(\w+)", name)
            nominals[npl * (int(m.group(1)) - 1) + STATES.index(m.group(2))] = nominal

    rows.sort()
    out = []
    w = out.append
    w("/* Generated from modelDescription.xml by fmu_src/gen_vars.py. Do not edit. */")
    w("#ifndef SP_MODEL_VARS_H\n#define SP_MODEL_VARS_H\n")
    w("#include <stddef.h>\n\n#include \"integrator.h\"\n#include \"physics.h\"\n")
    w(f'#define SP_MODEL_GUID "{guid}"')
    w(f'#define SP_MODEL_IDENTIFIER "{root.find("ModelExchange").get("modelIdentifier")}"')
    w(f"#define SP_NUMBER_OF_VARIABLES {len(rows)}\n")
    w("typedef enum {\n    SP_VK_PARAM,  /* Real parameter: pos = offset in SP_Params */\n"
      "    SP_VK_IPARAM, /* Integer parameter: pos = offset in SP_IntParams */\n"
      "    SP_VK_SPARAM, /* tunable solver parameter (Co-Simulation): pos = offset in SP_SolverParams */\n"
      "    SP_VK_INPUT,  /* Real input: pos = offset in SP_Inputs */\n"
      "    SP_VK_STATE,  /* continuous state: pos = state index */\n"
      "    SP_VK_DERIV,  /* state derivative: pos = state index */\n"
      "    SP_VK_OUTPUT, /* Real output: pos = offset in SP_Outputs */\n"
      "    SP_VK_STUCK,  /* Boolean output leg[i].stuck: pos = leg index */\n"
      "    SP_VK_CSMETHOD, /* Enumeration parameter cs.method (Co-Simulation integrator), SP_CSMethod */\n"
      "    SP_VK_CSMETHODNUM /* Integer parameter cs.methodNumber: the same value as an Integer */\n} SP_VarKind;\n")
    w("typedef struct {\n    unsigned vr;\n    SP_VarKind kind;\n    size_t pos;\n    const char *name;\n"
      "    double start;\n    double nominal; /* of a Real variable (1 if not given) */\n} SP_Var;\n")
    w("/* Sorted by value reference. */")
    w("static const SP_Var SP_VARS[SP_NUMBER_OF_VARIABLES] = {")
    for vr, kind, pos, name, start, nominal, _, _ in rows:
        w(f'    {{{vr}u, {kind}, {pos}, "{name}", {c_double(start)}, {c_double(nominal)}}},')
    w("};\n")
    w("static const double SP_STATE_NOMINALS[SP_NSTATES] = {")
    w("    " + ", ".join(c_double(nominals[k]) for k in range(6 * npl)))
    w("};\n")
    # the states that are also fields of SP_Outputs (p_d in the default layout, p_p and p_n in the
    # two-chamber one): read as states, one variable each
    shadow = 6 * sum(s in LEG_OUTPUTS for s in STATES)
    checks = [("SP_Params", "SP_VK_PARAM", 0), ("SP_Inputs", "SP_VK_INPUT", 0), ("SP_Outputs", "SP_VK_OUTPUT", shadow)]
    for struct, kind, extra in checks:
        w(f"/* every field of {struct} is a variable of modelDescription.xml" + (" (or a state)" if extra else "") + " */")
        w(f"typedef char sp_check_{struct}[(sizeof({struct}) == ({counts.get(kind, 0)} + {extra}) * sizeof(double)) ? 1 : -1];")
    w(f"typedef char sp_check_SP_SolverParams[(sizeof(SP_SolverParams) == {counts.get('SP_VK_SPARAM', 0)} * sizeof(double)) ? 1 : -1];")
    w("/* every field of SP_IntParams is an Integer parameter */")
    w(f"typedef char sp_check_SP_IntParams[(sizeof(SP_IntParams) == {counts.get('SP_VK_IPARAM', 0)} * sizeof(int)) ? 1 : -1];")
    # the items of the cs.method enumeration are the values of SP_CSMethod (integrator.h)
    items = root.findall("TypeDefinitions/SimpleType[@name='CSMethod']/Enumeration/Item")
    if sorted(i.get("name") for i in items) != ["auto", "bdf", "explicit", "implicit"]:
        fail("TypeDefinitions: CSMethod must have the items auto, explicit, implicit, bdf")
    for i in items:
        w(f"typedef char sp_check_csmethod_{i.get('name')}[(SP_CS_{i.get('name').upper()} == {int(i.get('value'))}) ? 1 : -1];")
    w(f"typedef char sp_check_csmethod[({counts.get('SP_VK_CSMETHOD', 0)} == 1) ? 1 : -1];")
    # cs.methodNumber: the Integer view of cs.method (at most one), with the same start value
    starts = {k: st for _, k, _, _, st, _, _, _ in rows if k in ("SP_VK_CSMETHOD", "SP_VK_CSMETHODNUM")}
    if counts.get("SP_VK_CSMETHODNUM", 0) > 1 or (
            "SP_VK_CSMETHODNUM" in starts and float(starts["SP_VK_CSMETHODNUM"]) != float(starts["SP_VK_CSMETHOD"])):
        fail("cs.methodNumber: at most one, with the start value of cs.method")
    w(f"typedef char sp_check_stuck[({counts.get('SP_VK_STUCK', 0)} == SP_NLEGS) ? 1 : -1];")
    w(f"typedef char sp_check_events[({root.get('numberOfEventIndicators', '0')} == SP_NEVENTS) ? 1 : -1];")
    w(f"typedef char sp_check_states[({counts.get('SP_VK_STATE', 0)} == SP_NSTATES) ? 1 : -1];")
    w(f"/* the chamber unit compiled in has this modelDescription's layout ({layout}) */")
    w(f"typedef char sp_check_layout[(SP_NPNEU == {npl - 4}) ? 1 : -1];")

    w("\n#endif")
    with open(out_path, "w") as f:
        f.write("\n".join(out) + "\n")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
