"""Display units where users think in them: every angle in deg, every pressure in bar, every
length in mm (<DisplayUnit> in UnitDefinitions, displayUnit on the variables), values staying SI.
Angles, pressures and lengths are recognised by their SI base-unit exponents, not by the unit's
name, so a variable added later with such a unit is covered too."""
import math
import xml.etree.ElementTree as ET
import zipfile

import pytest
from fmpy import read_model_description

from conftest import ROOT

ANGLE = {"rad": 1}
PRESSURE = {"kg": 1, "m": -1, "s": -2}
LENGTH = {"m": 1}
EXPECTED = {"angle": ("deg", 180 / math.pi), "pressure": ("bar", 1e-5), "length": ("mm", 1e3)}


def kind(base):
    exps = {k: int(v) for k, v in base.attrib.items() if k not in ("factor", "offset") and int(v) != 0}
    if float(base.get("factor", 1)) != 1 or float(base.get("offset", 0)) != 0:
        return None  # a scaled unit (none today) would need its own display factor
    return {tuple(sorted(ANGLE.items())): "angle", tuple(sorted(PRESSURE.items())): "pressure",
            tuple(sorted(LENGTH.items())): "length"}.get(tuple(sorted(exps.items())))


@pytest.fixture(scope="module", params=["repository", "fmu"])
def root(request, fmu_path):
    if request.param == "repository":
        return ET.parse(ROOT / "modelDescription" / "modelDescription.xml").getroot()
    with zipfile.ZipFile(fmu_path) as z:
        return ET.fromstring(z.read("modelDescription.xml"))


def test_display_units_are_defined_with_the_right_factor(root):
    units = {u.get("name"): u for u in root.find("UnitDefinitions")}
    kinds = {}
    for name, u in units.items():
        k = kind(u.find("BaseUnit"))
        if k:
            kinds[name] = k
            du = {d.get("name"): d for d in u.findall("DisplayUnit")}
            want, factor = EXPECTED[k]
            assert want in du, f"unit {name} ({k}) has no DisplayUnit {want}"
            assert float(du[want].get("factor")) == pytest.approx(factor, rel=1e-15)
            assert float(du[want].get("offset", 0)) == 0
    assert set(kinds.values()) == {"angle", "pressure", "length"}


def test_every_angle_pressure_and_length_variable_has_its_display_unit(root):
    units = {u.get("name"): kind(u.find("BaseUnit")) for u in root.find("UnitDefinitions")}
    counts = {"angle": 0, "pressure": 0, "length": 0}
    for sv in root.find("ModelVariables"):
        real = sv.find("Real")
        if real is None or real.get("unit") is None:
            continue
        k = units[real.get("unit")]
        if k:
            counts[k] += 1
            assert real.get("displayUnit") == EXPECTED[k][0], sv.get("name")
        else:
            assert real.get("displayUnit") is None, sv.get("name")
    # the model's legs, pose, pressures and geometry: many of each
    assert counts["angle"] >= 10 and counts["pressure"] >= 10 and counts["length"] >= 10, counts


def test_fmpy_reads_the_display_units(fmu_path):
    md = read_model_description(str(fmu_path))
    byname = {v.name: v for v in md.modelVariables}
    assert byname["pose.gamma"].displayUnit == "deg"
    assert byname["leg[1].d"].displayUnit == "mm"
    assert byname["leg[1].p_p"].displayUnit == "bar"
    deg = next(d for u in md.unitDefinitions if u.name == "rad" for d in u.displayUnits if d.name == "deg")
    assert deg.factor == pytest.approx(180 / math.pi, rel=1e-15)
