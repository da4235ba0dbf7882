#!/usr/bin/env python3
"""Generate the controller's C variable table (ct_vars.h) from controller_src/modelDescription.xml.

The controller's modelDescription.xml is the one source of truth for its value references, names,
start values and variabilities, as the plant's is for the plant (fmu_src/gen_vars.py; that
generator's naming rules map onto the plant's structs, so the controller has this small one of its
own with the same approach). Every variable is mapped by name onto a field of CT_Params, CT_Inputs
or CT_Outputs (controller_src/controller.h); the script fails on an unknown name, a duplicate value
reference or a missing start value, and the header checks at compile time that every struct field
has exactly one variable.

Usage: gen_vars.py modelDescription.xml out/ct_vars.h
"""
import re
import sys
import xml.etree.ElementTree as ET

POSE = ["x", "y", "z", "alpha", "beta", "gamma"]


def fail(msg):
    sys.exit(f"controller gen_vars.py: {msg}")


def classify(name, causality, variability):
    if causality == "input":
        m = re.fullmatch(r"(ref|ref_dot)\.(\w+)", name)
        if m and m.group(2) in POSE:
            return "CT_VK_INPUT", f"offsetof(CT_Inputs, {m.group(1)}[{POSE.index(m.group(2))}])"
        m = re.fullmatch(r"d_meas\[(\d)\]", name)
        if m and 1 <= int(m.group(1)) <= 6:
            return "CT_VK_INPUT", f"offsetof(CT_Inputs, d_meas[{int(m.group(1)) - 1}])"
    elif causality == "output":
        m = re.fullmatch(r"(u|d_ref)\[(\d)\]", name)
        if m and 1 <= int(m.group(2)) <= 6:
            return "CT_VK_OUTPUT", f"offsetof(CT_Outputs, {m.group(1)}[{int(m.group(2)) - 1}])"
    elif causality == "parameter" and re.fullmatch(r"\w+", name):
        kind = {"fixed": "CT_VK_PARAM", "tunable": "CT_VK_TPARAM"}.get(variability)
        if kind is None:
            fail(f"parameter {name}: variability must be fixed or tunable")
        return kind, f"offsetof(CT_Params, {name})"
    fail(f"variable {name} (causality {causality}) has no place in the controller")


def main(xml_path, out_path):
    root = ET.parse(xml_path).getroot()
    rows, vrs, counts = [], set(), {}
    for sv in root.find("ModelVariables").findall("ScalarVariable"):
        name, vr = sv.get("name"), int(sv.get("valueReference"))
        real = sv.find("Real")
        if real is None:
            fail(f"{name}: only Real variables are supported")
        if vr in vrs:
            fail(f"duplicate value reference {vr} ({name})")
        vrs.add(vr)
        kind, pos = classify(name, sv.get("causality", "local"), sv.get("variability", "continuous"))
        counts[kind] = counts.get(kind, 0) + 1
        start = real.get("start")
        if kind != "CT_VK_OUTPUT" and start is None:
            fail(f"{name} needs a start value")
        rows.append((vr, kind, pos, name, float(start or 0.0)))
    rows.sort()
    out = ["/* Generated from controller_src/modelDescription.xml by controller_src/gen_vars.py. Do not edit. */",
           "#ifndef CT_VARS_H\n#define CT_VARS_H\n", "#include <stddef.h>\n\n#include \"controller.h\"\n",
           f'#define CT_MODEL_GUID "{root.get("guid")}"',
           f"#define CT_NUMBER_OF_VARIABLES {len(rows)}\n",
           "typedef enum {\n    CT_VK_PARAM,  /* fixed parameter: pos = offset in CT_Params */\n"
           "    CT_VK_TPARAM, /* tunable parameter: pos = offset in CT_Params */\n"
           "    CT_VK_INPUT,  /* input: pos = offset in CT_Inputs */\n"
           "    CT_VK_OUTPUT  /* output: pos = offset in CT_Outputs */\n} CT_VarKind;\n",
           "typedef struct {\n    unsigned vr;\n    CT_VarKind kind;\n    size_t pos;\n    const char *name;\n"
           "    double start;\n} CT_Var;\n",
           "/* Sorted by value reference. */",
           "static const CT_Var CT_VARS[CT_NUMBER_OF_VARIABLES] = {"]
    for vr, kind, pos, name, start in rows:
        out.append(f'    {{{vr}u, {kind}, {pos}, "{name}", {start!r}}},')
    out.append("};\n")
    n_par = counts.get("CT_VK_PARAM", 0) + counts.get("CT_VK_TPARAM", 0)
    for struct, n in (("CT_Params", n_par), ("CT_Inputs", counts.get("CT_VK_INPUT", 0)),
                      ("CT_Outputs", counts.get("CT_VK_OUTPUT", 0))):
        out.append(f"/* every field of {struct} is a variable of modelDescription.xml */")
        out.append(f"typedef char ct_check_{struct}[(sizeof({struct}) == {n} * sizeof(double)) ? 1 : -1];")
    out.append("\n#endif")
    with open(out_path, "w") as f:
        f.write("\n".join(out) + "\n")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
