#!/usr/bin/env python3
"""Print the variables table of docs/variables.md from modelDescription.xml (the one source of truth).

    python3 tools/variables_table.py            print the table (Markdown)
    python3 tools/variables_table.py --update   rewrite it in docs/variables.md between the markers

tests/test_docs.py checks that docs/variables.md carries exactly this table.
"""
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BEGIN, END = "<!-- variables:begin -->", "<!-- variables:end -->"
DOC = ROOT / "docs" / "variables.md"


def collapse(rows):
    """Fold leg[1..6].q, u[1..6], c_B[1..3], ... into one row with an index range.
    rows: [name, vr, unit, start, description]."""
    out, groups = [], {}
    for name, vr, unit, start, desc in rows:
        key = (re.sub(r"\[(\d)\]", "[i]", name), unit, start)
        if key not in groups:
            groups[key] = []
            out.append(key)
        groups[key].append((name, int(vr), desc))
    lines = []
    for key in out:
        members = groups[key]
        name, unit, start = key
        desc = members[0][2]
        if len(members) == 1:
            name, vr = members[0][0], str(members[0][1])
        else:
            idx = [int(re.findall(r"\[(\d)\]", m[0])[0]) for m in members]
            name = name.replace("[i]", f"[{min(idx)}..{max(idx)}]", 1)
            vrs = [m[1] for m in members]
            step = vrs[1] - vrs[0]
            vr = f"{vrs[0]}..{vrs[-1]}" if step == 1 else f"{vrs[0]} + {step}(i-1)"
            desc = re.sub(r",? (leg|component) \d$", "", desc)
        desc = desc.replace("|", "\\|")
        lines.append(f"| `{name}` | {vr} | {unit} | {start} | {desc} |")
    return lines


def table(xml_path=ROOT / "modelDescription" / "modelDescription.xml"):
    root = ET.parse(xml_path).getroot()
    groups = {"input": [], "output": [], "state": [], "parameter": []}
    for sv in root.find("ModelVariables").findall("ScalarVariable"):
        name, caus, real = sv.get("name"), sv.get("causality", "local"), next(iter(sv))
        if name.startswith("der("):
            continue
        row = [name, sv.get("valueReference"), real.get("unit", ""), real.get("start", ""),
               sv.get("description", "")]
        if re.fullmatch(r"leg\[\d\]\.(p_d|x_pos|x_pos_dot|d|d_dot)", name):
            groups["state"].append(row)
        else:
            groups[caus].append(row)
    titles = {"input": "Inputs", "output": "Outputs",
              "state": "Continuous states (leg by leg in this order; `leg[i].d` is also an output)",
              "parameter": "Parameters (fixed: set before initialization ends)"}
    lines = []
    for g, rows in groups.items():
        lines += [f"**{titles[g]}**", "", "| name | value reference | unit | start | description |",
                  "|---|---|---|---|---|", *collapse(rows), ""]
    return "\n".join(lines).rstrip() + "\n"


def main():
    t = table()
    if "--update" in sys.argv:
        s = DOC.read_text()
        i, j = s.index(BEGIN) + len(BEGIN), s.index(END)
        DOC.write_text(s[:i] + "\n" + t + s[j:])
    else:
        sys.stdout.write(t)


if __name__ == "__main__":
    main()
