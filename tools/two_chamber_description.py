#!/usr/bin/env python3
"""Generate the two-chamber plant's modelDescription.xml from the default one (docs/model.md 8.5).

modelDescription/modelDescription.xml stays the one source of truth for the variables; the
two-chamber FMU (StewartPneumaticTwoChamber, the chamber unit fmu_src/chamber_two/) differs from it
only where its state vector does, so this script writes exactly those differences:

- per leg the state leg[i].p_d becomes an output (same value reference, name, unit: p_p - p_n), and
  the outputs leg[i].p_p, leg[i].p_n become the leg's first two continuous states (same value
  references, names, units; still outputs);
- der(leg[i].p_d) becomes der(leg[i].p_p) (same value reference), and der(leg[i].p_n) is added
  right after it (value reference P_N_DERIVATIVE_VR0 + i - 1);
- ModelStructure: Derivatives per leg p_p, p_n, x_pos, x_pos_dot, d, d_dot (36); every dependency
  on leg[i].p_d becomes one on both chamber pressures, except for the quantities of one chamber
  alone (der(p_p), the output p_p and mdot_p depend on p_p, not on p_n; likewise for n: eqs.
  53-54, docs/model.md 8.2); the new outputs leg[i].p_d depend on both; InitialUnknowns follow;
- modelName, modelIdentifier, guid (a UUID derived from the default one), description.

Every input, parameter and output of the default FMU keeps its name, value reference, unit, start
value and meaning, so a user swaps the file and nothing else (tests/test_two_chamber.py checks it).

    python tools/two_chamber_description.py modelDescription/modelDescription.xml OUT.xml
"""
from __future__ import annotations

import re
import sys
import uuid
import xml.etree.ElementTree as ET

MODEL_IDENTIFIER = "StewartPneumaticTwoChamber"
P_N_DERIVATIVE_VR0 = 160   # der(leg[1].p_n) .. der(leg[6].p_n): 160..165 (free in the default)
DESCRIPTION = ("Electro-pneumatic 6-DOF Stewart platform, two-chamber model (both chamber pressures "
               "as states, docs/model.md 8.5): rigid platform on six pneumatic cylinders with compliant "
               "rods, friction and end stops")
LEG = re.compile(r"(der\()?leg\[(\d)\]\.(\w+)\)?")


def fail(msg):
    sys.exit(f"two_chamber_description.py: {msg}")


def convert(src: ET.Element) -> ET.Element:
    root = ET.Element(src.tag, dict(src.attrib))
    root.set("modelName", MODEL_IDENTIFIER)
    root.set("guid", "{%s}" % uuid.uuid5(uuid.NAMESPACE_URL, f"{MODEL_IDENTIFIER}:{src.get('guid')}"))
    root.set("description", DESCRIPTION)
    root.set("generationTool", "tools/two_chamber_description.py from modelDescription/modelDescription.xml")
    old_vars = src.find("ModelVariables").findall("ScalarVariable")
    by_name = {sv.get("name"): k for k, sv in enumerate(old_vars, start=1)}
    for i in range(1, 7):
        for n in ("p_d", "p_p", "p_n", "der(p_d)"):
            name = f"der(leg[{i}].p_d)" if n == "der(p_d)" else f"leg[{i}].{n}"
            if name not in by_name:
                fail(f"the default modelDescription has no {name}")
    used = {int(sv.get("valueReference")) for sv in old_vars}
    if used & set(range(P_N_DERIVATIVE_VR0, P_N_DERIVATIVE_VR0 + 6)):
        fail(f"value references {P_N_DERIVATIVE_VR0}..{P_N_DERIVATIVE_VR0 + 5} are taken")

    # ModelVariables: the new list, and the map old index -> new index
    new_vars, new_index = [], {}
    for k, sv in enumerate(old_vars, start=1):
        name = sv.get("name")
        m = LEG.fullmatch(name)
        sv = _copy(sv)
        if m and m.group(3) == "p_d" and not m.group(1):           # the state p_d -> an output
            sv.set("causality", "output")
            sv.set("description", f"Differential chamber pressure p_p - p_n (eq. 60), leg {m.group(2)}")
        elif m and m.group(3) in ("p_p", "p_n") and not m.group(1):
            c = m.group(3)[-1]
            sv.set("description", f"Pressure in chamber {c}, leg {m.group(2)}: a continuous state "
                                  f"(eq. {53 if c == 'p' else 54})")
            real = sv.find("Real")
            real.set("nominal", "100000.0")   # the states' scale (absolute tolerance, nominals)
        elif name == "p_m":
            sv.set("description", "Initial mean chamber pressure: p_p = p_m + p_d/2, p_n = p_m - p_d/2 at "
                                  "t = 0; afterwards the mean is free (docs/model.md 8.5)")
        new_vars.append(sv)
        new_index[k] = len(new_vars)
        if m and m.group(1) and m.group(3) == "p_d":               # der(p_d) -> der(p_p), der(p_n)
            i = m.group(2)
            sv.set("name", f"der(leg[{i}].p_p)")
            sv.set("description", f"Derivative of leg[{i}].p_p (eq. 53)")
            dn = _copy(sv)
            dn.set("name", f"der(leg[{i}].p_n)")
            dn.set("valueReference", str(P_N_DERIVATIVE_VR0 + int(i) - 1))
            dn.set("description", f"Derivative of leg[{i}].p_n (eq. 54)")
            new_vars.append(dn)
    idx = {sv.get("name"): k for k, sv in enumerate(new_vars, start=1)}
    for sv in new_vars:     # derivative attributes: the states' new indices ...
        real = sv.find("Real")
        if real is not None and real.get("derivative"):
            real.set("derivative", str(new_index[int(real.get("derivative"))]))
    for i in range(1, 7):   # ... and the chamber pressures'
        for c in ("p_p", "p_n"):
            new_vars[idx[f"der(leg[{i}].{c})"] - 1].find("Real").set("derivative", str(idx[f"leg[{i}].{c}"]))

    old_pd = {by_name[f"leg[{i}].p_d"]: i for i in range(1, 7)}

    def deps_of(unknown_name: str, old_deps: list) -> list:
        m = LEG.fullmatch(unknown_name)
        one = None
        if m and (m.group(3) in ("p_p", "p_n") or m.group(3) in ("mdot_p", "mdot_n")):
            one = "p_" + m.group(3)[-1]
        out = []
        for d in old_deps:
            if d in old_pd:
                i = old_pd[d]
                out += [idx[f"leg[{i}].{c}"] for c in ((one,) if one else ("p_p", "p_n"))]
            else:
                out.append(new_index[d])
        return sorted(set(out))

    # the rest of the document, in the default's order
    for child in src:
        if child.tag == "ModelVariables":
            mv = ET.SubElement(root, "ModelVariables")
            for k, sv in enumerate(new_vars, start=1):
                mv.append(ET.Comment(f" index {k} "))
                mv.append(sv)
        elif child.tag == "ModelStructure":
            root.append(_structure(child, old_vars, new_vars, new_index, idx, deps_of))
        else:
            c = _copy(child)
            if c.tag in ("ModelExchange", "CoSimulation"):
                c.set("modelIdentifier", MODEL_IDENTIFIER)
            root.append(c)
    return root


def _structure(ms, old_vars, new_vars, new_index, idx, deps_of) -> ET.Element:
    out = ET.Element("ModelStructure")

    def unknown(parent, index, deps, kinds=True):
        u = ET.SubElement(parent, "Unknown", index=str(index))
        if deps is not None:
            u.set("dependencies", " ".join(map(str, deps)))
            if kinds:
                u.set("dependenciesKind", " ".join(["dependent"] * len(deps)))

    def old_deps(u):
        d = u.get("dependencies")
        return None if d is None else [int(x) for x in d.split()]

    def kinds_are_dependent(u):
        k = u.get("dependenciesKind")
        if k is not None and set(k.split()) - {"dependent"}:
            fail(f"unknown {u.get('index')}: dependenciesKind other than 'dependent' is not converted")
        return k is not None

    for section in ms:
        sec = ET.SubElement(out, section.tag)
        rows = []
        for u in section.findall("Unknown"):
            name = old_vars[int(u.get("index")) - 1].get("name")
            d, kinds = old_deps(u), kinds_are_dependent(u)
            m = LEG.fullmatch(name)
            if m and m.group(1) and m.group(3) == "p_d":          # der(p_d) -> der(p_p), der(p_n)
                i = m.group(2)
                for c in ("p_p", "p_n"):
                    rows.append((idx[f"der(leg[{i}].{c})"],
                                 None if d is None else deps_of(f"leg[{i}].{c}", d), kinds))
            else:
                rows.append((new_index[int(u.get("index"))], None if d is None else deps_of(name, d), kinds))
        if section.tag == "Outputs":                               # the new outputs leg[i].p_d
            for i in range(1, 7):
                rows.append((idx[f"leg[{i}].p_d"], [idx[f"leg[{i}].p_p"], idx[f"leg[{i}].p_n"]], True))
        if section.tag != "Derivatives":                           # in ModelVariables order
            rows.sort()
        if len({r[0] for r in rows}) != len(rows):
            fail(f"{section.tag}: an unknown is listed twice")
        for index, deps, kinds in rows:
            unknown(sec, index, deps, kinds)
    return out


def _copy(e: ET.Element) -> ET.Element:
    c = ET.Element(e.tag, dict(e.attrib))
    c.text, c.tail = e.text, None
    for ch in e:
        c.append(_copy(ch))
    return c


def main(src_path: str, out_path: str) -> None:
    src = ET.parse(src_path).getroot()
    root = convert(src)
    ET.indent(root, space="  ")
    text = ET.tostring(root, encoding="unicode")
    with open(out_path, "w", encoding="utf-8") as f:
        f.write('<?xml version="1.0" encoding="UTF-8"?>\n' + text + "\n")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
