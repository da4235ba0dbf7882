"""tools/fmi3_description.py: the FMI 3.0 modelDescription.xml generated from the FMI 2.0 one.

Fast, no FMU build: both generated descriptions pass fmpy's schema and model checks, every FMI 2.0
variable is in the FMI 3.0 one exactly once (as itself or as an element of an array) with the same
value reference, unit, causality, variability and start, the derivative attributes point at the
same states, the ModelStructure says what the FMI 2.0 one says, and the C header compiles and
carries the layout. The expectations are computed here from the FMI 2.0 files with this file's
own small parser, not taken from the tool."""
import re
import shutil
import subprocess
import sys
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
import fmi3_description as f3  # noqa: E402

PLANT = ROOT / "modelDescription" / "modelDescription.xml"
CONTROLLER = ROOT / "controller_src" / "modelDescription.xml"
CASES = {
    # the arrays of the brief: the plant's inputs
    "plant": (PLANT, ["u", "F_ext", "M_ext"]),
    # the controller's families of six with consecutive value references (its ref / ref_dot are
    # records ref.x .. ref.gamma, not families)
    "controller": (CONTROLLER, ["d_meas", "u", "d_ref"]),
    "controller_scalar": (CONTROLLER, []),
}
TYPE3 = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String",
         "Enumeration": "Enumeration"}
FMI3_TYPES = {"Float32", "Float64", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32",
              "Int64", "UInt64", "Boolean", "String", "Binary", "Enumeration", "Clock"}


# ---------------------------------------------------------------- independent readers of both files

def read2(path):
    """FMI 2.0: (root, [variable dicts in index order])."""
    root = ET.parse(path).getroot()
    out = []
    for i, sv in enumerate(root.find("ModelVariables").findall("ScalarVariable"), start=1):
        t = [c for c in sv if c.tag in TYPE3][0]
        out.append({"index": i, "name": sv.get("name"), "vr": int(sv.get("valueReference")),
                    "causality": sv.get("causality", "local"),
                    "variability": sv.get("variability", "continuous"),
                    "initial": sv.get("initial"), "type": t.tag, "unit": t.get("unit"),
                    "start": t.get("start"), "derivative": t.get("derivative"),
                    "description": sv.get("description")})
    return root, out


def read3(text):
    """FMI 3.0: (root, {name: variable dict})."""
    root = ET.fromstring(text)
    out = {}
    for el in root.find("ModelVariables"):
        assert el.tag in FMI3_TYPES
        assert el.get("name") not in out, f"duplicate FMI 3.0 name {el.get('name')}"
        dims = el.findall("Dimension")
        start = el.get("start")
        if el.tag == "String" and el.findall("Start"):
            start = [s.get("value") for s in el.findall("Start")]
        elif start is not None:
            start = start.split()
        out[el.get("name")] = {
            "tag": el.tag, "vr": int(el.get("valueReference")),
            "causality": el.get("causality", "local"), "variability": el.get("variability"),
            "initial": el.get("initial"), "unit": el.get("unit"), "start": start,
            "derivative": el.get("derivative"), "description": el.get("description"),
            "n": int(dims[0].get("start")) if dims else None, "ndims": len(dims)}
    return root, out


def structure(root, version):
    """{list name: [(unknown, deps or None, kinds or None)]} of a ModelStructure, unknowns and
    dependencies as FMI 2.0 indices (version 2) or value references (version 3)."""
    ms = root.find("ModelStructure")
    res = {}
    tags = ({"Outputs": "Outputs/Unknown", "Derivatives": "Derivatives/Unknown",
             "InitialUnknowns": "InitialUnknowns/Unknown"} if version == 2 else
            {"Outputs": "Output", "Derivatives": "ContinuousStateDerivative",
             "InitialUnknowns": "InitialUnknown", "EventIndicators": "EventIndicator"})
    for key, path in tags.items():
        lst = []
        for u in ms.findall(path):
            ref = int(u.get("index" if version == 2 else "valueReference"))
            deps = u.get("dependencies")
            kinds = u.get("dependenciesKind")
            lst.append((ref, None if deps is None else [int(d) for d in deps.split()],
                        None if kinds is None else kinds.split()))
        res[key] = lst
    return res


def fold_name(name2, arrays):
    """(FMI 3.0 name, 0-based element) of an FMI 2.0 name."""
    for a in arrays:
        m = re.fullmatch(re.escape(a) + r"\[(\d+)\]", name2)
        if m:
            return a, int(m.group(1)) - 1
    return name2, None


@pytest.fixture(scope="module", params=sorted(CASES))
def case(request, tmp_path_factory):
    path, arrays = CASES[request.param]
    with warnings.catch_warnings():
        warnings.simplefilter("error")   # neither project file needs a warning
        text, layout = f3.convert(path.read_text(encoding="utf-8"), arrays=arrays)
    d = tmp_path_factory.mktemp(request.param)
    (d / "modelDescription.xml").write_text(text, encoding="utf-8")
    root2, vars2 = read2(path)
    root3, vars3 = read3(text)
    return {"name": request.param, "path": path, "arrays": arrays, "text": text,
            "layout": layout, "dir": d, "root2": root2, "vars2": vars2, "root3": root3,
            "vars3": vars3}


# ---------------------------------------------------------------- fmpy's validation

def test_fmpy_validates(case):
    from fmpy.model_description import read_model_description
    from fmpy.validation import validate_fmu
    md = read_model_description(str(case["dir"] / "modelDescription.xml"), validate=True,
                                validate_variable_names=True, validate_model_structure=True)
    assert md.fmiVersion == "3.0"
    assert validate_fmu(str(case["dir"])) == []


def test_fmpy_sees_a_broken_description(case, tmp_path):
    """The validation above can fail: an output left out of ModelStructure is reported."""
    from fmpy.validation import validate_fmu
    text = re.sub(r'\s*<Output valueReference="\d+"[^>]*/>', "", case["text"], count=1)
    assert text != case["text"]
    (tmp_path / "modelDescription.xml").write_text(text, encoding="utf-8")
    assert any("Outputs" in p for p in validate_fmu(str(tmp_path)))


# ---------------------------------------------------------------- variables

def test_every_fmi2_variable_once(case):
    vars3, arrays = case["vars3"], case["arrays"]
    seen = {}
    for v in case["vars2"]:
        name3, k = fold_name(v["name"], arrays)
        w = vars3[name3]
        assert w["tag"] == TYPE3[v["type"]], v["name"]
        for a in ("causality", "variability", "initial", "unit"):
            assert w[a] == v[a], (v["name"], a, w[a], v[a])
        if k is None:
            assert w["n"] is None and w["vr"] == v["vr"], v["name"]
            assert w["start"] == (None if v["start"] is None else [v["start"]]), v["name"]
            assert w["description"] == v["description"], v["name"]
        else:
            assert w["ndims"] == 1 and 0 <= k < w["n"], v["name"]
            assert w["vr"] + k == v["vr"], v["name"]   # the vr of element k
            if v["start"] is None:
                assert w["start"] is None
            else:
                assert len(w["start"]) == w["n"] and w["start"][k] == v["start"], v["name"]
        assert (name3, k) not in seen, f"{v['name']} and {seen.get((name3, k))}"
        seen[(name3, k)] = v["name"]
    # nothing else: the arrays have exactly their elements, the only additions are time and the
    # event indicators
    for name3, w in vars3.items():
        if w["n"] is not None:
            assert {k for (nm, k) in seen if nm == name3} == set(range(w["n"])), name3
    added = set(vars3) - {nm for nm, _ in seen}
    n_ei = int(case["root2"].get("numberOfEventIndicators", "0"))
    assert added == {"time"} | {f"eventIndicator[{k}]" for k in range(1, n_ei + 1)}


def test_value_references_unique_element_by_element(case):
    """No two FMI 3.0 variables (an array counted by each element's FMI 2.0 vr) share a value
    reference: the glue can map any vr to one variable."""
    used = {}
    for name, w in case["vars3"].items():
        for vr in range(w["vr"], w["vr"] + (w["n"] or 1)):
            assert vr not in used, f"{name} and {used.get(vr)} at vr {vr}"
            used[vr] = name


def test_time_is_the_independent_variable(case):
    indep = [n for n, w in case["vars3"].items() if w["causality"] == "independent"]
    assert indep == ["time"]
    t = case["vars3"]["time"]
    assert t["tag"] == "Float64" and t["start"] is None and t["initial"] is None
    assert t["vr"] == case["layout"]["time_vr"]
    assert t["vr"] not in {v["vr"] for v in case["vars2"]}


def test_array_layout(case):
    vars2 = {v["name"]: v for v in case["vars2"]}
    layout = case["layout"]["arrays"]
    assert [a["name"] for a in layout] == case["arrays"]   # the file's order, as asked here
    for a in layout:
        n2 = len([nm for nm in vars2 if re.fullmatch(re.escape(a["name"]) + r"\[\d+\]", nm)])
        assert a["n"] == n2 == case["vars3"][a["name"]]["n"]
        assert a["first_vr2"] == vars2[f"{a['name']}[1]"]["vr"]
        assert a["vr"] == case["vars3"][a["name"]]["vr"] == a["first_vr2"]
        # the array's description carries no element's own text
        desc = case["vars3"][a["name"]]["description"]
        assert desc and desc not in {vars2[f"{a['name']}[{k}]"]["description"]
                                     for k in range(1, a["n"] + 1)}
        assert not re.search(r"\b(component|leg) 1\b", desc), desc
    if case["name"] == "plant":
        # spot check of the brief's plant arrays: six valve commands, three force and three
        # moment components
        assert [(a["name"], a["n"]) for a in layout] == [("u", 6), ("F_ext", 3), ("M_ext", 3)]


def test_derivatives_point_at_the_same_states(case):
    vars2 = case["vars2"]
    by_index = {v["index"]: v for v in vars2}
    vars3 = case["vars3"]
    n = 0
    for v in vars2:
        if v["derivative"] is not None:
            state2 = by_index[int(v["derivative"])]
            name3, k = fold_name(state2["name"], case["arrays"])
            assert k is None
            assert int(vars3[v["name"]]["derivative"]) == vars3[name3]["vr"] == state2["vr"]
            n += 1
    assert sum(w["derivative"] is not None for w in vars3.values()) == n
    # the state vector: ContinuousStateDerivative in the FMI 2.0 Derivatives order
    s2 = structure(case["root2"], 2)["Derivatives"]
    s3 = structure(case["root3"], 3)["Derivatives"]
    assert [by_index[i]["vr"] for i, _, _ in s2] == [vr for vr, _, _ in s3]
    assert case["layout"]["n_states"] == len(s3) == len(s2)


def test_event_indicators(case):
    n_ei = int(case["root2"].get("numberOfEventIndicators", "0"))
    lay = case["layout"]
    ei = structure(case["root3"], 3)["EventIndicators"]
    assert len(ei) == n_ei == lay["n_event_indicators"]
    if case["name"] == "plant":
        assert n_ei == 31   # the plant's stick-slip, end-stop, domain and joint-stop events
    if n_ei == 0:
        assert lay["event_indicator_vr0"] is None
        return
    vr0 = max(v["vr"] for v in case["vars2"]) + 1
    assert lay["event_indicator_vr0"] == vr0
    assert [vr for vr, _, _ in ei] == list(range(vr0, vr0 + n_ei))
    by_vr = {w["vr"]: (n, w) for n, w in case["vars3"].items()}
    for k, (vr, deps, kinds) in enumerate(ei, start=1):
        name, w = by_vr[vr]
        assert name == f"eventIndicator[{k}]"
        assert (w["tag"], w["causality"], w["variability"]) == ("Float64", "local", "continuous")
        assert deps is None and kinds is None


# ---------------------------------------------------------------- ModelStructure

def _expected(case, key):
    """The FMI 2.0 list `key` translated here: {FMI 3.0 vr: (deps set or None, {dep: kind})}."""
    by_index = {v["index"]: v for v in case["vars2"]}
    vr3 = {}
    for v in case["vars2"]:
        name3, _ = fold_name(v["name"], case["arrays"])
        vr3[v["index"]] = case["vars3"][name3]["vr"]
    exp = {}
    for idx, deps, kinds in structure(case["root2"], 2)[key]:
        assert idx in by_index
        u = vr3[idx]
        if deps is None:
            exp[u] = (None, {})
            continue
        kinds = kinds or ["dependent"] * len(deps)
        old = exp.setdefault(u, (set(), {}))
        if old[0] is None:
            continue
        for d, kd in zip(deps, kinds):
            old[0].add(vr3[d])
            prev = old[1].get(vr3[d])
            old[1][vr3[d]] = kd if prev in (None, kd) else "dependent"
    return exp


def _actual(case, key):
    act = {}
    for vr, deps, kinds in structure(case["root3"], 3)[key]:
        assert vr not in act, f"{key}: vr {vr} twice"
        if kinds is not None:
            assert deps is not None and len(kinds) == len(deps)
            assert len(set(deps)) == len(deps)
        act[vr] = (None if deps is None else set(deps),
                   {} if deps is None else dict(zip(deps, kinds or ["dependent"] * len(deps))))
    return act


@pytest.mark.parametrize("key", ["Outputs", "Derivatives"])
def test_model_structure_translated(case, key):
    assert _actual(case, key) == _expected(case, key)


def test_outputs_in_model_variable_order(case):
    order = [w["vr"] for w in case["vars3"].values() if w["causality"] == "output"]
    assert [vr for vr, _, _ in structure(case["root3"], 3)["Outputs"]] == order


def test_initial_unknowns(case):
    """FMI 3.0 2.4.8: outputs with initial approx/calculated, calculated parameters, continuous
    states and state derivatives with initial approx/calculated; ModelVariables order; where the
    FMI 2.0 file lists the unknown, its dependencies."""
    vars3 = case["vars3"]
    ders = {w["vr"] for w in vars3.values() if w["derivative"] is not None}
    states = {int(w["derivative"]) for w in vars3.values() if w["derivative"] is not None}

    def initial(w):
        if w["initial"] is not None:
            return w["initial"]
        return {"parameter": "exact", "input": "exact", "calculatedParameter": "calculated",
                "output": "calculated", "local": "calculated"}.get(w["causality"])

    want = [w["vr"] for w in vars3.values()
            if (w["causality"] == "output" and initial(w) in ("approx", "calculated"))
            or w["causality"] == "calculatedParameter"
            or ((w["vr"] in ders or w["vr"] in states) and initial(w) in ("approx", "calculated"))]
    got = structure(case["root3"], 3)["InitialUnknowns"]
    assert [vr for vr, _, _ in got] == want
    assert _actual(case, "InitialUnknowns") == _expected(case, "InitialUnknowns")


# ---------------------------------------------------------------- root, interfaces

def test_root_and_capabilities(case):
    r2, r3 = case["root2"], case["root3"]
    assert r3.get("fmiVersion") == "3.0"
    assert r3.get("instantiationToken") == r2.get("guid")
    assert r3.get("generationTool") == f3.GENERATION_TOOL
    assert r3.get("numberOfEventIndicators") is None
    for a in ("modelName", "description", "author", "version", "license", "copyright",
              "variableNamingConvention"):
        assert r3.get(a) == r2.get(a), a
    me2, cs2 = r2.find("ModelExchange"), r2.find("CoSimulation")
    me3, cs3 = r3.find("ModelExchange"), r3.find("CoSimulation")
    assert (me3 is None) == (me2 is None) and (cs3 is None) == (cs2 is None)
    assert not r3.findall(".//SourceFiles")
    for e2, e3 in ((me2, me3), (cs2, cs3)):
        if e2 is None:
            continue
        assert e3.get("modelIdentifier") == e2.get("modelIdentifier")
        assert e3.get("canGetAndSetFMUState") == e2.get("canGetAndSetFMUstate", "false")
        assert e3.get("canSerializeFMUState") == e2.get("canSerializeFMUstate", "false")
        dd = e2.get("providesDirectionalDerivative", "false")
        assert e3.get("providesDirectionalDerivatives") == e3.get("providesAdjointDerivatives") == dd
        for gone in ("canNotUseMemoryManagementFunctions", "canRunAsynchronuously",
                     "canInterpolateInputs", "canGetAndSetFMUstate", "providesDirectionalDerivative"):
            assert e3.get(gone) is None, gone
    if me3 is not None:
        assert me3.get("needsCompletedIntegratorStep") == "true"
    events = "true" if me2 is not None else "false"
    for a in ("hasEventMode", "providesIntermediateUpdate", "canReturnEarlyAfterIntermediateUpdate"):
        assert cs3.get(a) == events, a
    assert cs3.get("canHandleVariableCommunicationStepSize") == \
        cs2.get("canHandleVariableCommunicationStepSize")
    de2, de3 = r2.find("DefaultExperiment"), r3.find("DefaultExperiment")
    assert de3.attrib == de2.attrib
    assert [(u.get("name"), u.find("BaseUnit").attrib) for u in r3.find("UnitDefinitions")] == \
        [(u.get("name"), u.find("BaseUnit").attrib) for u in r2.find("UnitDefinitions")]
    assert [c.attrib for c in r3.find("LogCategories")] == [c.attrib for c in r2.find("LogCategories")]


def test_flags_can_be_overridden():
    text, _ = f3.convert(PLANT.read_text(encoding="utf-8"), arrays=[], has_event_mode=False,
                         provides_adjoint_derivatives=False)
    cs = ET.fromstring(text).find("CoSimulation")
    assert cs.get("hasEventMode") == "false" and cs.get("providesAdjointDerivatives") == "false"
    with pytest.raises(f3.ConversionError, match="providesIntermediateUpdate"):
        f3.convert(PLANT.read_text(encoding="utf-8"), arrays=[], provides_intermediate_update=False)


def test_enumeration_type():
    r2 = ET.parse(PLANT).getroot()
    text, _ = f3.convert(PLANT.read_text(encoding="utf-8"), arrays=[])
    r3 = ET.fromstring(text)
    for st in r2.find("TypeDefinitions").findall("SimpleType"):
        e = st.find("Enumeration")
        t = r3.find(f"TypeDefinitions/EnumerationType[@name='{st.get('name')}']")
        assert [i.attrib for i in t.findall("Item")] == [i.attrib for i in e.findall("Item")]
    for sv in r2.find("ModelVariables").findall("ScalarVariable[Enumeration]"):
        el = r3.find(f"ModelVariables/Enumeration[@name='{sv.get('name')}']")
        assert el.get("declaredType") == sv.find("Enumeration").get("declaredType")


# ---------------------------------------------------------------- folding rules on small files

def _md2(variables, outputs="", derivatives="", initial=""):
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="T" guid="{{0}}" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="T"/>
  <UnitDefinitions><Unit name="V"/><Unit name="m"/></UnitDefinitions>
  <ModelVariables>{variables}</ModelVariables>
  <ModelStructure><Outputs>{outputs}</Outputs><Derivatives>{derivatives}</Derivatives>
  <InitialUnknowns>{initial}</InitialUnknowns></ModelStructure>
</fmiModelDescription>"""


def _sv(name, vr, causality="input", unit="V", extra='start="0"', variability="continuous"):
    tag = "".join(c for c in name if c.isdigit()) or name
    return (f'<ScalarVariable name="{name}" valueReference="{vr}" causality="{causality}" '
            f'variability="{variability}" description="Thing {tag}">'
            f'<Real unit="{unit}" {extra}/></ScalarVariable>')


def test_refuses_non_consecutive_value_references():
    text = _md2(_sv("a[1]", 1) + _sv("a[2]", 3))
    with pytest.raises(f3.ConversionError, match="not consecutive"):
        f3.convert(text, arrays=["a"])


def test_refuses_differing_elements():
    text = _md2(_sv("a[1]", 1) + _sv("a[2]", 2, unit="m"))
    with pytest.raises(f3.ConversionError, match="differs"):
        f3.convert(text, arrays=["a"])
    with pytest.raises(f3.ConversionError, match="no variables"):
        f3.convert(text, arrays=["b"])


def test_folded_outputs_merge_dependencies():
    """Two output elements depending on the two input elements with different kinds: one Output
    for the array, one dependency on the input array, kind "dependent"."""
    calc = 'initial="calculated"'
    variables = (_sv("x[1]", 1) + _sv("x[2]", 2) + _sv("p", 5, causality="parameter",
                                                          variability="fixed")
                 + _sv("y[1]", 10, causality="output", extra="", variability="discrete").replace(
                     'variability="discrete"', f'variability="discrete" {calc}')
                 + _sv("y[2]", 11, causality="output", extra="", variability="discrete").replace(
                     'variability="discrete"', f'variability="discrete" {calc}'))
    outputs = ('<Unknown index="4" dependencies="1" dependenciesKind="constant"/>'
               '<Unknown index="5" dependencies="2" dependenciesKind="dependent"/>')
    initial = '<Unknown index="4" dependencies="3"/><Unknown index="5" dependencies="1 3"/>'
    text, layout = f3.convert(_md2(variables, outputs=outputs, initial=initial),
                              arrays=["x", "y"])
    r3 = ET.fromstring(text)
    outs = r3.findall("ModelStructure/Output")
    assert [(o.get("valueReference"), o.get("dependencies"), o.get("dependenciesKind"))
            for o in outs] == [("10", "1", "dependent")]
    inits = r3.findall("ModelStructure/InitialUnknown")
    assert [(o.get("valueReference"), o.get("dependencies"), o.get("dependenciesKind"))
            for o in inits] == [("10", "1 5", None)]
    assert layout["arrays"] == [{"name": "x", "vr": 1, "first_vr2": 1, "n": 2},
                                {"name": "y", "vr": 10, "first_vr2": 10, "n": 2}]
    assert r3.find("ModelVariables/Float64[@name='y']").get("description") == "Thing (elements 1..2)"


# ---------------------------------------------------------------- the C header

def _gcc():
    gcc = shutil.which("gcc")
    if gcc is None:
        pytest.skip("gcc not installed")
    return gcc


def test_header_compiles_and_matches_layout(case, tmp_path):
    gcc = _gcc()
    layout = case["layout"]
    h = tmp_path / "vars3.h"
    h.write_text(f3.c_header(layout, "SP3", source=str(case["path"].relative_to(ROOT))))
    text = h.read_text()
    assert "#ifndef SP3_VARS_H" in text and "do not edit" in text.lower()
    assert str(case["path"].relative_to(ROOT)) in text
    # included twice (the guard), nothing used: no warning about the table either
    (tmp_path / "only.c").write_text('#include "vars3.h"\n#include "vars3.h"\n'
                                     'int main(void) { return 0; }\n')
    for std in ("-std=c99", "-std=c11"):
        subprocess.run([gcc, std, "-pedantic", "-Wall", "-Wextra", "-Werror", "-fsyntax-only",
                        str(tmp_path / "only.c")], check=True, cwd=tmp_path)
    table = ("for (unsigned i = 0; i < SP3_N_ARRAYS; i++)\n"
             '    printf("%u %u %u\\n", SP3_ARRAYS[i].vr, SP3_ARRAYS[i].first_vr2, SP3_ARRAYS[i].n);\n'
             if layout["arrays"] else "")
    (tmp_path / "dump.c").write_text(
        '#include <stdio.h>\n#include "vars3.h"\nint main(void) {\n'
        'printf("%d\\n", (int)SP3_N_ARRAYS);\n' + table +
        'printf("%u %u %u %u\\n", SP3_EVENT_INDICATOR_VR0, SP3_N_EVENT_INDICATORS, SP3_N_STATES,'
        ' SP3_TIME_VR);\nreturn 0;\n}\n')
    exe = tmp_path / "dump"
    subprocess.run([gcc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-o", str(exe),
                    str(tmp_path / "dump.c")], check=True, cwd=tmp_path)
    lines = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout.split("\n")
    assert int(lines[0]) == len(layout["arrays"])
    rows = [tuple(map(int, ln.split())) for ln in lines[1:1 + len(layout["arrays"])]]
    assert rows == [(a["vr"], a["first_vr2"], a["n"]) for a in layout["arrays"]]
    assert tuple(map(int, lines[1 + len(layout["arrays"])].split())) == (
        layout["event_indicator_vr0"] or 0, layout["n_event_indicators"], layout["n_states"],
        layout["time_vr"])


def test_header_without_arrays_has_no_table():
    _, layout = f3.convert(CONTROLLER.read_text(encoding="utf-8"), arrays=[])
    text = f3.c_header(layout, "SC3")
    assert "#define SC3_N_ARRAYS 0" in text and "SC3_ARRAYS[" not in text
    assert "#define SC3_EVENT_INDICATOR_VR0 0u" in text and "#define SC3_N_EVENT_INDICATORS 0u" in text


# ---------------------------------------------------------------- command line

def test_cli_writes_what_convert_returns(tmp_path):
    out, hdr = tmp_path / "md3.xml", tmp_path / "sp3_vars.h"
    subprocess.run([sys.executable, str(ROOT / "tools" / "fmi3_description.py"), str(PLANT),
                    str(out), "--array", "u", "F_ext", "M_ext", "--header", str(hdr),
                    "--prefix", "SP3"], check=True)
    text, layout = f3.convert(PLANT.read_text(encoding="utf-8"), arrays=["u", "F_ext", "M_ext"])
    assert out.read_text(encoding="utf-8") == text
    assert hdr.read_text() == f3.c_header(layout, "SP3", source=PLANT.as_posix())
    # without --array: the model's DEFAULT_ARRAYS, the ones tested valid above
    for path, key in ((PLANT, "plant"), (CONTROLLER, "controller")):
        out2 = tmp_path / f"{key}.xml"
        subprocess.run([sys.executable, str(ROOT / "tools" / "fmi3_description.py"), str(path),
                        str(out2)], check=True)
        assert out2.read_text(encoding="utf-8") == f3.convert(
            path.read_text(encoding="utf-8"), arrays=CASES[key][1])[0]
    bad = subprocess.run([sys.executable, str(ROOT / "tools" / "fmi3_description.py"), str(PLANT),
                          str(tmp_path / "x.xml"), "--array", "leg"], capture_output=True, text=True)
    assert bad.returncode == 1 and "leg[1].p_d" in bad.stderr
