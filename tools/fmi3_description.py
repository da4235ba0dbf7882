#!/usr/bin/env python3
"""Generate an FMU's FMI 3.0 modelDescription.xml from its hand-maintained FMI 2.0 one.

The FMI 2.0 modelDescription.xml stays the one source of truth for the variables: names, value
references, units, start values, descriptions and the model structure are read from it, so nothing
is written twice.

    python tools/fmi3_description.py MD2.xml OUT.xml [--array NAME ...] [--header OUT.h --prefix SP3]

What the conversion does (FMI 3.0.2, docs/2_4_common_schema.adoc of modelica/fmi-standard and
fmpy's schema/fmi3/*.xsd):

- Scalar families NAME[1]..NAME[n] named with --array (convert's `arrays`) become one FMI 3.0
  array variable NAME with <Dimension start="n"/>, the value reference of NAME[1] and the start
  values as a list. The elements must have consecutive value references in index order and agree
  in type, causality, variability, initial, unit and every other attribute but the start value
  and the description (ConversionError otherwise). Every other variable keeps its FMI 2.0 name
  and value reference (leg[1].p_d stays a scalar: FMI 3.0 has no arrays of records).
- Real -> Float64, Integer -> Int32, Boolean, String (<Start value=.../>), Enumeration
  (SimpleType -> Float64Type/Int32Type/BooleanType/StringType/EnumerationType). The FMI 2.0
  `derivative` (a 1-based variable index) becomes the state's value reference; `reinit` is kept on
  continuous states only (the only variables FMI 3.0 allows it on).
- FMI 3.0 needs exactly one variable with causality="independent" ("Exactly one variable of an
  FMU must be defined as independent"); FMI 2.0 has none unless declared. `time` is added
  (value reference 0 when the 2.0 file does not use it; layout["time_vr"]).
- FMI 3.0 event indicators are variables listed in ModelStructure/EventIndicator: the FMI 2.0
  numberOfEventIndicators becomes the local Float64 variables eventIndicator[1]..[N] with value
  references from (the largest FMI 2.0 value reference + 1) on, without dependencies (= may depend
  on everything).
- ModelStructure: the FMI 2.0 Outputs/Derivatives/InitialUnknowns (indices) become Output,
  ContinuousStateDerivative and InitialUnknown elements (value references); an array stands for
  its elements, duplicates are merged (different dependenciesKind of one known: "dependent").
  ContinuousStateDerivative keeps the FMI 2.0 Derivatives order (it is the order of the state
  vector of fmi3GetContinuousStates). Output and InitialUnknown are in ModelVariables order and
  InitialUnknown holds exactly the set of FMI 3.0 section 2.4.8 (outputs with initial approx or
  calculated, calculated parameters, continuous states and state derivatives with initial approx
  or calculated); its dependencies are the FMI 2.0 ones where the 2.0 file lists the variable.
- Capability flags: only those with the same meaning are copied (canGetAndSetFMUstate ->
  canGetAndSetFMUState, ...); FMI 2.0-only ones (canNotUseMemoryManagementFunctions,
  canRunAsynchronuously, canInterpolateInputs) are dropped ("Exporters must not generate
  capability flags without an XML namespace, unless specified by this standard"). SourceFiles is
  dropped (FMI 3.0 has sources/buildDescription.xml; the caller writes it, layout["source_files"]).

c_header(layout, prefix) writes the table of the folded arrays and the event indicator and time
value references as a C header for the FMI 3.0 glue.
"""
from __future__ import annotations

import argparse
import re
import sys
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

GENERATION_TOOL = "tools/fmi3_description.py from the FMI 2.0 modelDescription.xml"

# what the project's FMI 2.0 files fold into FMI 3.0 arrays when the command line names none
# (tests/test_fmi3_description.py checks that each fold is valid). Every plant variant folds the
# same families, chosen here once (issue 27: a variant missing from the table got scalars u[1]..,
# so its FMI 3.0 FMU was no drop-in for the default one): a modelName that is not in the table
# is an error, not "no arrays".
PLANT_ARRAYS = ["u", "F_ext", "M_ext"]
PLANT_VARIANTS = ("StewartPneumatic", "StewartPneumaticTwoChamber")
DEFAULT_ARRAYS = {
    **{variant: PLANT_ARRAYS for variant in PLANT_VARIANTS},
    "StewartController": ["d_meas", "u", "d_ref"],
    "StewartReference": [],
}


def default_arrays(model_name: str) -> list:
    """The families an FMU of the project folds into FMI 3.0 arrays (DEFAULT_ARRAYS)."""
    if model_name not in DEFAULT_ARRAYS:
        raise ConversionError(f"modelName {model_name!r} has no entry in DEFAULT_ARRAYS (a new plant variant "
                              f"belongs in PLANT_VARIANTS); name the arrays with --array")
    return list(DEFAULT_ARRAYS[model_name])


TYPE_MAP = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String",
            "Enumeration": "Enumeration"}
# attributes of the type element (besides start, derivative, reinit) FMI 3.0 has, in schema order
TYPE_ATTRS = {
    "Real": ["declaredType", "quantity", "unit", "displayUnit", "relativeQuantity", "unbounded",
             "min", "max", "nominal"],
    "Integer": ["declaredType", "quantity", "min", "max"],
    "Boolean": ["declaredType"],
    "String": ["declaredType"],
    "Enumeration": ["declaredType", "quantity", "min", "max"],
}
SIMPLE_TYPE_MAP = {"Real": "Float64Type", "Integer": "Int32Type", "Boolean": "BooleanType",
                   "String": "StringType", "Enumeration": "EnumerationType"}
SIMPLE_TYPE_ATTRS = {
    "Real": ["quantity", "unit", "displayUnit", "relativeQuantity", "unbounded", "min", "max",
             "nominal"],
    "Integer": ["quantity", "min", "max"],
    "Boolean": [],
    "String": [],
    "Enumeration": ["quantity", "min", "max"],
}
# dependenciesKind values FMI 3.0 allows in InitialUnknown (2.4.8: fixed, tunable and discrete are
# "not for InitialUnknown")
INITIAL_KINDS = {"dependent", "constant"}


class ConversionError(ValueError):
    """The FMI 2.0 description cannot be converted as asked (the message says why)."""


class _Var:
    """One FMI 2.0 ScalarVariable."""

    def __init__(self, index: int, sv: ET.Element):
        self.index = index
        self.name = sv.get("name")
        if self.name is None or sv.get("valueReference") is None:
            raise ConversionError(f"ScalarVariable {index} has no name or no valueReference")
        self.vr = int(sv.get("valueReference"))
        self.description = sv.get("description")
        self.causality = sv.get("causality", "local")
        self.variability = sv.get("variability", "continuous")
        self.initial = sv.get("initial")
        self.multiple_set = sv.get("canHandleMultipleSetPerTimeInstant")
        types = [c for c in sv if c.tag in TYPE_MAP]
        if len(types) != 1:
            raise ConversionError(f"variable {self.name}: expected one of "
                                  f"{'/'.join(TYPE_MAP)}, found {[c.tag for c in sv]}")
        self.type = types[0].tag
        self.tattrs = dict(types[0].attrib)

    def signature(self) -> tuple:
        """Everything that must agree between the elements of one array."""
        t = {k: v for k, v in self.tattrs.items() if k != "start"}
        return (self.type, self.causality, self.variability, self.initial, self.multiple_set,
                tuple(sorted(t.items())), "start" in self.tattrs)


def _bool(text, default=False) -> bool:
    if text is None:
        return default
    if text in ("true", "1"):
        return True
    if text in ("false", "0"):
        return False
    raise ConversionError(f"not an xs:boolean: {text!r}")


def _b(value: bool) -> str:
    return "true" if value else "false"


def _index_list(text, what):
    if text is None:
        return None
    try:
        return [int(t) for t in text.split()]
    except ValueError:
        raise ConversionError(f"{what}: not a list of integers: {text!r}") from None


def _array_description(name: str, descriptions: list) -> str | None:
    """One description for NAME[1..n] from the elements' descriptions.

    Equal descriptions are kept; when they differ only by the element index i (as a number of its
    own: "leg 3", "leg[3].d", "component 3"), a trailing ", component i" / " of leg i" is
    stripped ("..., base frame (components 1..3)"), an index elsewhere is written as i ("Element
    i: Valve command voltage of leg i, saturated at u_max"). Otherwise the common leading words."""
    n = len(descriptions)
    if all(d is None for d in descriptions):
        return None
    if any(d is None for d in descriptions):
        descriptions = [d or "" for d in descriptions]
    if len(set(descriptions)) == 1:
        return descriptions[0]
    templates = {re.sub(rf"(?<![\w.]){k}(?![\w]|\.\d)", "{i}", d)
                 for k, d in enumerate(descriptions, start=1)}
    if len(templates) == 1:
        t = templates.pop()
        if "{i}" not in t:      # cannot happen (the descriptions differ), but be safe
            return t
        if t.endswith("{i}") and t.count("{i}") == 1:
            base = t[:-3]
            m = re.fullmatch(r"(.*?\S)(?:\s*[,;:]\s*|\s+)(?:(?:of|for|on|in)\s+)?([A-Za-z]+)\s*", base)
            if m:
                return f"{m.group(1)} ({m.group(2)}s 1..{n})"
            return f"{base.rstrip(' ,;:')} (elements 1..{n})"
        return "Element i: " + t.replace("{i}", "i")
    words = [d.split() for d in descriptions]
    common = []
    for ws in zip(*words):
        if len(set(ws)) != 1:
            break
        common.append(ws[0])
    prefix = " ".join(common).rstrip(" ,;:")
    span = f"{name}[1]..{name}[{n}]"
    return f"{prefix} (the FMI 2.0 {span})" if len(common) >= 2 else f"The FMI 2.0 {span}"


def _merge(entries, kinds_allowed=None):
    """Merge dependency lists [(deps or None, kinds or None), ...] of unknowns that become one
    FMI 3.0 unknown. deps None = depends on all knowns. Returns (deps, kinds)."""
    if any(d is None for d, _ in entries):
        return None, None
    with_kinds = any(k is not None for _, k in entries)
    merged = {}
    for deps, kinds in entries:
        if kinds is None:
            kinds = ["dependent"] * len(deps)
        for vr, kind in zip(deps, kinds):
            if kinds_allowed is not None and kind not in kinds_allowed:
                kind = "dependent"
            if vr in merged and merged[vr] != kind:
                merged[vr] = "dependent"
            else:
                merged.setdefault(vr, kind)
    vrs = sorted(merged)
    return vrs, ([merged[v] for v in vrs] if with_kinds else None)


def convert(md2_text: str, *, arrays: list[str], source_files: list[str] | None = None,
            provides_directional_derivatives: bool | None = None,
            provides_adjoint_derivatives: bool | None = None,
            needs_completed_integrator_step: bool | None = None,
            has_event_mode: bool | None = None,
            provides_intermediate_update: bool | None = None,
            can_return_early_after_intermediate_update: bool | None = None,
            might_return_early_from_do_step: bool | None = None) -> tuple[str, dict]:
    """The FMI 3.0 modelDescription.xml (text) of the FMI 2.0 one md2_text, and its layout.

    arrays: FMI 2.0 scalar families NAME[1]..NAME[n] to fold into FMI 3.0 arrays.
    source_files: the C files of the FMI 3.0 build, passed through as layout["source_files"]
        (FMI 3.0 lists them in sources/buildDescription.xml, not in modelDescription.xml);
        None: the FMI 2.0 <SourceFiles>.
    Capability flags (None: the rule below):
        provides_directional_derivatives, provides_adjoint_derivatives: the 2.0 file's
            providesDirectionalDerivative (of the same interface type);
        needs_completed_integrator_step (ModelExchange): not completedIntegratorStepNotNeeded;
        has_event_mode, provides_intermediate_update, can_return_early_after_intermediate_update,
            might_return_early_from_do_step (CoSimulation): whether the 2.0 file has a
            ModelExchange element (the model has state events).

    layout: {"arrays": [{"name", "vr", "first_vr2", "n"}, ...], "event_indicator_vr0": int or
    None, "n_event_indicators": int, "n_states": int, "time_vr": int, "source_files": list}.
    """
    root2 = ET.fromstring(md2_text)
    if root2.tag != "fmiModelDescription" or root2.get("fmiVersion") != "2.0":
        raise ConversionError("not an FMI 2.0 modelDescription.xml "
                              f"(<{root2.tag} fmiVersion={root2.get('fmiVersion')!r}>)")
    me2 = root2.find("ModelExchange")
    cs2 = root2.find("CoSimulation")
    if me2 is None and cs2 is None:
        raise ConversionError("neither ModelExchange nor CoSimulation")
    mv2 = root2.find("ModelVariables")
    if mv2 is None:
        raise ConversionError("no ModelVariables")
    vars2 = [_Var(i, sv) for i, sv in enumerate(mv2.findall("ScalarVariable"), start=1)]
    by_index = {v.index: v for v in vars2}
    by_name = {}
    by_vr = {}
    for v in vars2:
        if v.name in by_name:
            raise ConversionError(f"variable name {v.name} is not unique")
        by_name[v.name] = v
        if v.vr in by_vr:
            raise ConversionError(f"value reference {v.vr} of {v.name} is also that of "
                                  f"{by_vr[v.vr].name} (FMI 3.0 needs unique value references)")
        by_vr[v.vr] = v

    def var_at(index, what):
        if index not in by_index:
            raise ConversionError(f"{what}: no variable with index {index}")
        return by_index[index]

    # the continuous states: the targets of derivative attributes
    state_of = {}   # derivative variable index -> state variable
    for v in vars2:
        if "derivative" in v.tattrs:
            if v.type != "Real":
                raise ConversionError(f"{v.name}: derivative on a {v.type} variable")
            state_of[v.index] = var_at(int(v.tattrs["derivative"]), f"{v.name} derivative")
    states = {s.index for s in state_of.values()}

    # fold the arrays
    member_of = {}  # FMI 2.0 index -> array name
    array_info = {}  # name -> dict(members=[...], vr)
    for name in arrays:
        if name in array_info:
            raise ConversionError(f"array {name} named twice")
        if not re.fullmatch(r"[A-Za-z_]\w*", name):
            raise ConversionError(f"array name {name!r}: not a plain identifier")
        pattern = re.compile(re.escape(name) + r"\[(\d+)\]")
        members = {}
        for v in vars2:
            m = pattern.fullmatch(v.name)
            if m:
                members[int(m.group(1))] = v
            elif v.name == name or v.name.startswith(name + "[") or v.name.startswith(name + "."):
                raise ConversionError(
                    f"array {name}: variable {v.name} is not of the form {name}[k] (only families "
                    "of scalars fold into an FMI 3.0 array; records and arrays of records do not)")
        if not members:
            raise ConversionError(f"array {name}: no variables {name}[1], {name}[2], ...")
        n = len(members)
        if sorted(members) != list(range(1, n + 1)):
            raise ConversionError(f"array {name}: the indices are {sorted(members)}, "
                                  f"not 1..{n}")
        ordered = [members[k] for k in range(1, n + 1)]
        first = ordered[0]
        for k, v in enumerate(ordered, start=1):
            if v.vr != first.vr + k - 1:
                raise ConversionError(
                    f"array {name}: the value references of {name}[1..{n}] are not consecutive "
                    f"in index order ({', '.join(f'{x.name}={x.vr}' for x in ordered)})")
            if v.signature() != first.signature():
                diff = [lab for lab, a, b in zip(
                    ("type", "causality", "variability", "initial",
                     "canHandleMultipleSetPerTimeInstant", "attributes", "start present"),
                    v.signature(), first.signature()) if a != b]
                raise ConversionError(f"array {name}: {v.name} differs from {first.name} in "
                                      f"{', '.join(diff)}")
            if "derivative" in v.tattrs or v.index in states:
                raise ConversionError(f"array {name}: {v.name} is a continuous state or a "
                                      "state derivative (not supported in a folded array)")
            member_of[v.index] = name
        array_info[name] = {"members": ordered, "vr": first.vr}

    def vr3(index, what="ModelStructure"):
        """FMI 3.0 value reference of FMI 2.0 variable index."""
        v = var_at(index, what)
        return array_info[member_of[v.index]]["vr"] if v.index in member_of else v.vr

    def key3(v):
        """The FMI 3.0 variable an FMI 2.0 variable becomes (its name)."""
        return member_of.get(v.index, v.name)

    # added variables: the independent variable and the event indicators
    max_vr = max(by_vr) if by_vr else -1
    n_ei = int(root2.get("numberOfEventIndicators", "0"))
    if n_ei < 0:
        raise ConversionError("numberOfEventIndicators < 0")
    ei_vr0 = max_vr + 1 if n_ei else None
    ei_names = [f"eventIndicator[{k}]" for k in range(1, n_ei + 1)]
    for nm in ei_names:
        if nm in by_name:
            raise ConversionError(f"the FMI 2.0 file already has a variable {nm}")
    independents = [v for v in vars2 if v.causality == "independent"]
    if len(independents) > 1:
        raise ConversionError("more than one independent variable")
    if independents:
        time_vr, add_time = independents[0].vr, False
    else:
        if "time" in by_name:
            raise ConversionError("a variable named time that is not the independent variable")
        time_vr = 0 if 0 not in by_vr else max_vr + 1 + n_ei
        add_time = True

    # ---- the FMI 3.0 document
    r = ET.Element("fmiModelDescription")
    r.set("fmiVersion", "3.0")
    r.set("modelName", root2.get("modelName", ""))
    guid = root2.get("guid")
    if not guid:
        raise ConversionError("no guid")
    r.set("instantiationToken", guid)
    for a in ("description", "author", "version", "copyright", "license"):
        if root2.get(a) is not None:
            r.set(a, root2.get(a))
    r.set("generationTool", GENERATION_TOOL)
    if root2.get("variableNamingConvention") is not None:
        r.set("variableNamingConvention", root2.get("variableNamingConvention"))

    def common_flags(el, src):
        el.set("modelIdentifier", src.get("modelIdentifier"))
        for a in ("needsExecutionTool", "canBeInstantiatedOnlyOncePerProcess"):
            if src.get(a) is not None:
                el.set(a, _b(_bool(src.get(a))))
        get_set = _bool(src.get("canGetAndSetFMUstate"))
        serialize = _bool(src.get("canSerializeFMUstate"))
        if serialize and not get_set:
            raise ConversionError("canSerializeFMUstate without canGetAndSetFMUstate "
                                  "(FMI 3.0: canSerializeFMUState needs canGetAndSetFMUState)")
        el.set("canGetAndSetFMUState", _b(get_set))
        el.set("canSerializeFMUState", _b(serialize))
        dd2 = _bool(src.get("providesDirectionalDerivative"))
        el.set("providesDirectionalDerivatives", _b(
            dd2 if provides_directional_derivatives is None else provides_directional_derivatives))
        el.set("providesAdjointDerivatives", _b(
            dd2 if provides_adjoint_derivatives is None else provides_adjoint_derivatives))

    if me2 is not None:
        me = ET.SubElement(r, "ModelExchange")
        common_flags(me, me2)
        ncis = (not _bool(me2.get("completedIntegratorStepNotNeeded"))
                if needs_completed_integrator_step is None else needs_completed_integrator_step)
        me.set("needsCompletedIntegratorStep", _b(ncis))
    if cs2 is not None:
        cs = ET.SubElement(r, "CoSimulation")
        common_flags(cs, cs2)
        cs.set("canHandleVariableCommunicationStepSize",
               _b(_bool(cs2.get("canHandleVariableCommunicationStepSize"))))
        if cs2.get("maxOutputDerivativeOrder") is not None:
            cs.set("maxOutputDerivativeOrder", str(int(cs2.get("maxOutputDerivativeOrder"))))
        events = me2 is not None
        piu = events if provides_intermediate_update is None else provides_intermediate_update
        early_iu = (events if can_return_early_after_intermediate_update is None
                    else can_return_early_after_intermediate_update)
        if early_iu and not piu:
            raise ConversionError("canReturnEarlyAfterIntermediateUpdate needs "
                                  "providesIntermediateUpdate (FMI 3.0 4.4)")
        hem = events if has_event_mode is None else has_event_mode
        mred = ((early_iu or hem) if might_return_early_from_do_step is None
                else might_return_early_from_do_step)
        cs.set("providesIntermediateUpdate", _b(piu))
        cs.set("mightReturnEarlyFromDoStep", _b(mred))
        cs.set("canReturnEarlyAfterIntermediateUpdate", _b(early_iu))
        cs.set("hasEventMode", _b(hem))

    ud2 = root2.find("UnitDefinitions")
    if ud2 is not None and len(ud2):
        ud = ET.SubElement(r, "UnitDefinitions")
        for u2 in ud2.findall("Unit"):
            u = ET.SubElement(ud, "Unit", name=u2.get("name"))
            bu2 = u2.find("BaseUnit")
            if bu2 is not None:
                ET.SubElement(u, "BaseUnit", dict(bu2.attrib))
            for du2 in u2.findall("DisplayUnit"):
                ET.SubElement(u, "DisplayUnit", {k: du2.get(k) for k in ("name", "factor", "offset")
                                                 if du2.get(k) is not None})

    td2 = root2.find("TypeDefinitions")
    enum_types = set()
    if td2 is not None and len(td2):
        td = ET.SubElement(r, "TypeDefinitions")
        for st in td2.findall("SimpleType"):
            kinds = [c for c in st if c.tag in SIMPLE_TYPE_MAP]
            if len(kinds) != 1:
                raise ConversionError(f"SimpleType {st.get('name')}: no type element")
            k = kinds[0]
            t = ET.SubElement(td, SIMPLE_TYPE_MAP[k.tag], name=st.get("name"))
            if st.get("description") is not None:
                t.set("description", st.get("description"))
            for a in SIMPLE_TYPE_ATTRS[k.tag]:
                if k.get(a) is not None:
                    t.set(a, k.get(a))
            if k.tag == "Enumeration":
                enum_types.add(st.get("name"))
                for item in k.findall("Item"):
                    ET.SubElement(t, "Item", {a: item.get(a) for a in ("name", "value", "description")
                                              if item.get(a) is not None})

    lc2 = root2.find("LogCategories")
    if lc2 is not None and len(lc2):
        lc = ET.SubElement(r, "LogCategories")
        for c2 in lc2.findall("Category"):
            ET.SubElement(lc, "Category", {a: c2.get(a) for a in ("name", "description")
                                           if c2.get(a) is not None})

    de2 = root2.find("DefaultExperiment")
    if de2 is not None:
        ET.SubElement(r, "DefaultExperiment", {a: de2.get(a) for a in
                                               ("startTime", "stopTime", "tolerance", "stepSize")
                                               if de2.get(a) is not None})

    mv = ET.SubElement(r, "ModelVariables")
    if add_time:
        ET.SubElement(mv, "Float64", name="time", valueReference=str(time_vr),
                      description="Simulation time", causality="independent",
                      variability="continuous")
    info3 = {}   # FMI 3.0 name -> (causality, variability, initial, is_state, is_derivative)

    def write_var(group):
        v = group[0]
        el = ET.SubElement(mv, TYPE_MAP[v.type])
        name = key3(v)
        el.set("name", name)
        el.set("valueReference", str(v.vr))
        desc = (v.description if len(group) == 1
                else _array_description(name, [g.description for g in group]))
        if desc is not None:
            el.set("description", desc)
        el.set("causality", v.causality)
        el.set("variability", v.variability)
        if v.initial is not None:
            el.set("initial", v.initial)
        if v.multiple_set is not None:
            el.set("canHandleMultipleSetPerTimeInstant", _b(_bool(v.multiple_set)))
        for a in TYPE_ATTRS[v.type]:
            if a in v.tattrs:
                el.set(a, v.tattrs[a])
        if v.type == "Enumeration" and v.tattrs.get("declaredType") not in enum_types:
            raise ConversionError(f"{v.name}: Enumeration without a declared EnumerationType")
        starts = [g.tattrs.get("start") for g in group]
        if v.type == "String":
            pass   # <Start> children after <Dimension>
        elif starts[0] is not None:
            el.set("start", " ".join(starts))
        if v.type == "Real":
            if v.index in state_of:
                el.set("derivative", str(vr3(state_of[v.index].index)))
            if "reinit" in v.tattrs and v.index in states:
                el.set("reinit", _b(_bool(v.tattrs["reinit"])))
        if len(group) > 1:
            ET.SubElement(el, "Dimension", start=str(len(group)))
        if v.type == "String" and starts[0] is not None:
            for s in starts:
                ET.SubElement(el, "Start", value=s)
        initial = v.initial
        if initial is None:   # FMI 3.0 table-definition-initial defaults (as FMI 2.0's)
            initial = {"parameter": "exact", "structuralParameter": "exact",
                       "calculatedParameter": "calculated", "input": "exact",
                       "independent": None}.get(v.causality)
            if v.causality in ("output", "local"):
                initial = "exact" if v.variability == "constant" else "calculated"
        info3[name] = (v.causality, initial, v.index in states, v.index in state_of)

    for v in vars2:
        if v.index in member_of:
            info = array_info[member_of[v.index]]
            if info["members"][0] is v:
                write_var(info["members"])
        else:
            write_var([v])
    for k, nm in enumerate(ei_names):
        ET.SubElement(mv, "Float64", name=nm, valueReference=str(ei_vr0 + k),
                      description=f"State event indicator {k + 1} (the FMI 2.0 FMU's "
                                  f"fmi2GetEventIndicators element {k + 1})",
                      causality="local", variability="continuous")

    # ---- ModelStructure
    ms2 = root2.find("ModelStructure")
    lists2 = {}
    for tag in ("Outputs", "Derivatives", "InitialUnknowns"):
        entries = {}
        order = []
        sec = ms2.find(tag) if ms2 is not None else None
        for u in (sec.findall("Unknown") if sec is not None else []):
            idx = int(u.get("index"))
            v = var_at(idx, f"ModelStructure/{tag}")
            deps = _index_list(u.get("dependencies"), f"{tag} index {idx} dependencies")
            kinds = (u.get("dependenciesKind").split()
                     if u.get("dependenciesKind") is not None else None)
            if kinds is not None and (deps is None or len(kinds) != len(deps)):
                raise ConversionError(f"{tag} index {idx}: dependencies and dependenciesKind "
                                      "differ in length")
            vdeps = None if deps is None else [vr3(d, f"{tag} index {idx}") for d in deps]
            entries.setdefault(key3(v), []).append((vdeps, kinds))
            order.append(v)
        lists2[tag] = (entries, order)

    ms = ET.SubElement(r, "ModelStructure")

    def unknown(tag, name, entries, kinds_allowed=None):
        vr = name_vr[name]
        el = ET.SubElement(ms, tag, valueReference=str(vr))
        if entries is None:
            return
        deps, kinds = _merge(entries, kinds_allowed)
        if deps is not None:
            el.set("dependencies", " ".join(map(str, deps)))
            if kinds is not None:
                el.set("dependenciesKind", " ".join(kinds))

    name_vr = {el.get("name"): int(el.get("valueReference")) for el in mv}
    names3 = [el.get("name") for el in mv]

    # Output: every variable with causality output, ModelVariables order
    out_entries, _ = lists2["Outputs"]
    outputs3 = [nm for nm in names3 if nm in info3 and info3[nm][0] == "output"]
    missing = [nm for nm in outputs3 if nm not in out_entries]
    extra = [nm for nm in out_entries if nm not in outputs3]
    if extra:
        raise ConversionError(f"ModelStructure/Outputs lists non-outputs: {extra}")
    if missing:
        raise ConversionError(f"ModelStructure/Outputs misses the outputs {missing}")
    for nm in outputs3:
        unknown("Output", nm, out_entries[nm])

    # ContinuousStateDerivative: the FMI 2.0 Derivatives order (= the state vector's order)
    der_entries, der_order = lists2["Derivatives"]
    der_names = [key3(v) for v in der_order]
    if len(set(der_names)) != len(der_names):
        raise ConversionError("ModelStructure/Derivatives lists a derivative twice")
    for v in der_order:
        if v.index not in state_of:
            raise ConversionError(f"ModelStructure/Derivatives: {v.name} has no derivative "
                                  "attribute")
        unknown("ContinuousStateDerivative", key3(v), der_entries[key3(v)])
    undeclared = [v.name for v in vars2 if v.index in state_of and key3(v) not in der_names]
    if me2 is not None and undeclared:
        raise ConversionError(f"derivatives not in ModelStructure/Derivatives: {undeclared}")

    # InitialUnknown: the set of FMI 3.0 2.4.8, ModelVariables order
    init_entries, _ = lists2["InitialUnknowns"]
    der_set = set(der_names)
    state_set = {key3(state_of[v.index]) for v in der_order}
    initial3 = []
    for nm in names3:
        if nm not in info3:
            continue
        causality, initial, _is_state, _is_der = info3[nm]
        if ((causality == "output" and initial in ("approx", "calculated"))
                or causality == "calculatedParameter"
                or ((nm in der_set or nm in state_set) and initial in ("approx", "calculated"))):
            initial3.append(nm)
            unknown("InitialUnknown", nm, init_entries.get(nm), INITIAL_KINDS)
    not_in_2 = [nm for nm in initial3 if nm not in init_entries]
    if not_in_2:
        warnings.warn(f"FMI 2.0 InitialUnknowns misses {not_in_2}: listed in FMI 3.0 without "
                      "dependencies (= depending on all knowns)", stacklevel=2)
    dropped = [nm for nm in init_entries if nm not in initial3]
    if dropped:
        warnings.warn(f"FMI 2.0 InitialUnknowns {dropped} are not FMI 3.0 InitialUnknowns "
                      "(section 2.4.8): left out", stacklevel=2)

    for k in range(n_ei):
        ET.SubElement(ms, "EventIndicator", valueReference=str(ei_vr0 + k))

    va2 = root2.find("VendorAnnotations")
    if va2 is not None and len(va2):
        ann = ET.SubElement(r, "Annotations")
        for tool in va2.findall("Tool"):
            a = ET.SubElement(ann, "Annotation", type=tool.get("name"))
            a.text = tool.text
            a.extend(list(tool))

    ET.indent(r, space="  ")
    text = '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(r, encoding="unicode") + "\n"

    if source_files is None:
        source_files = []
        for el in (me2, cs2):
            for f in (el.findall("SourceFiles/File") if el is not None else []):
                if f.get("name") not in source_files:
                    source_files.append(f.get("name"))
    layout = {
        "arrays": [{"name": nm, "vr": info["vr"], "first_vr2": info["members"][0].vr,
                    "n": len(info["members"])} for nm, info in
                   sorted(array_info.items(), key=lambda kv: kv[1]["members"][0].index)],
        "event_indicator_vr0": ei_vr0,
        "n_event_indicators": n_ei,
        "n_states": len(der_order),
        "time_vr": time_vr,
        "source_files": list(source_files),
    }
    return text, layout


def c_header(layout: dict, prefix: str, *, source: str = "the FMI 2.0 modelDescription.xml") -> str:
    """C header of layout: <prefix>_Array, <prefix>_ARRAYS[<prefix>_N_ARRAYS] (no table when there
    are no arrays), <prefix>_EVENT_INDICATOR_VR0, <prefix>_N_EVENT_INDICATORS (both 0 without event
    indicators), <prefix>_N_STATES, <prefix>_TIME_VR. source: named in the header comment."""
    if not re.fullmatch(r"[A-Za-z_]\w*", prefix):
        raise ValueError(f"prefix {prefix!r} is not a C identifier")
    P = prefix
    guard = f"{P.upper()}_VARS_H"
    arrays = layout["arrays"]
    ei_vr0 = layout["event_indicator_vr0"]
    n_ei = layout["n_event_indicators"]
    if (ei_vr0 is None) != (n_ei == 0):
        raise ValueError("event_indicator_vr0 must be None exactly when there are no event indicators")
    lines = [
        f"/* Generated by tools/fmi3_description.py from {source.replace('*/', '* /')}.",
        " * Do not edit: change the FMI 2.0 modelDescription.xml and regenerate.",
        " *",
        f" * {P}_ARRAYS: the FMI 2.0 scalar families folded into FMI 3.0 array variables. The array",
        " * variable has value reference vr; its element k (0-based) is the FMI 2.0 variable with",
        " * value reference first_vr2 + k; n elements. */",
        f"#ifndef {guard}",
        f"#define {guard}",
        "",
        f"typedef struct {P}_Array {{",
        "    unsigned vr;",
        "    unsigned first_vr2;",
        "    unsigned n;",
        f"}} {P}_Array;",
        "",
        f"#define {P}_N_ARRAYS {len(arrays)}",
    ]
    if arrays:
        lines.append(f"static const {P}_Array {P}_ARRAYS[{P}_N_ARRAYS] = {{")
        for a in arrays:
            lines.append(f"    {{{int(a['vr'])}u, {int(a['first_vr2'])}u, {int(a['n'])}u}},"
                         f"  /* {a['name']} */")
        lines.append("};")
    lines += [
        "",
        "/* the FMI 3.0 event indicator variables eventIndicator[1..N]: value references",
        f" * {P}_EVENT_INDICATOR_VR0 + k, k = 0..N-1 (0 and 0 when there are none) */",
        f"#define {P}_EVENT_INDICATOR_VR0 {int(ei_vr0 or 0)}u",
        f"#define {P}_N_EVENT_INDICATORS {int(n_ei)}u",
        "/* continuous states (ModelStructure/ContinuousStateDerivative) */",
        f"#define {P}_N_STATES {int(layout['n_states'])}u",
    ]
    if layout.get("time_vr") is not None:
        lines += ["/* the independent variable time */",
                  f"#define {P}_TIME_VR {int(layout['time_vr'])}u"]
    lines += ["", f"#endif /* {guard} */", ""]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("md2", type=Path, help="the FMI 2.0 modelDescription.xml")
    ap.add_argument("out", type=Path, help="the FMI 3.0 modelDescription.xml to write")
    ap.add_argument("--array", nargs="*", metavar="NAME", default=None,
                    help="FMI 2.0 families NAME[1..n] to fold into FMI 3.0 arrays (default: "
                         "DEFAULT_ARRAYS of the model, an error for a model it does not list; --array alone: none)")
    ap.add_argument("--header", type=Path, help="also write the C header of the layout")
    ap.add_argument("--prefix", help="prefix of the header's names (with --header)")
    args = ap.parse_args(argv)
    if (args.header is None) != (args.prefix is None):
        ap.error("--header and --prefix go together")
    text2 = args.md2.read_text(encoding="utf-8")
    try:
        arrays = args.array
        if arrays is None:
            arrays = default_arrays(ET.fromstring(text2).get("modelName"))
        text, layout = convert(text2, arrays=arrays)
    except ConversionError as e:
        print(f"fmi3_description.py: {args.md2}: {e}", file=sys.stderr)
        return 1
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text, encoding="utf-8")
    if args.header is not None:
        args.header.parent.mkdir(parents=True, exist_ok=True)
        args.header.write_text(c_header(layout, args.prefix, source=args.md2.as_posix()),
                               encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
