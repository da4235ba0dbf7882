"""Every file the build writes into dist/ passes both independent validators, and the two plants
of each FMI version have one interface (issue 27).

- Each FMU in dist/ (both FMI versions, every variant and system file, discovered from the folder,
  so a new file is covered without editing this test), and each FMU inside an SSP there, passes
  fmpy's validate_fmu (schema, names, value references, causality/variability/initial, units,
  the ModelStructure sets) with no problem, and fmu-manipulation-toolbox's `fmutool -check`
  (an independent FMI 2.0/3.0 conformity and semantic checker) with exit status 0 and no ERROR
  or WARNING line.
- Between StewartPneumatic and StewartPneumaticTwoChamber of each standard, every input, output
  and parameter (name, value reference, type, array dimensions, unit, causality, variability,
  initial, start, declared type, min, max) is the same in both directions; the only differences
  allowed are the documented ones (docs/model.md 8.5, tools/two_chamber_description.py): the
  state leg[i].p_d of the default plant is an output of the two-chamber one, its chamber outputs
  leg[i].p_p, leg[i].p_n are states there (so they carry the states' nominal 1e5 Pa), and the
  derivatives follow the states. The FMI 3.0 arrays are chosen in one place for every plant
  variant (tools/fmi3_description.py PLANT_ARRAYS).
"""
import re
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

ROOT = Path(__file__).resolve().parents[1]
DIST = ROOT / "dist"
sys.path.insert(0, str(ROOT / "tools"))
import fmi3_description  # noqa: E402

# what the build must have written (a missing one fails here rather than going unchecked)
EXPECTED = {"StewartPneumatic.fmu", "StewartPneumaticTwoChamber.fmu", "StewartController.fmu",
            "StewartReference.fmu", "StewartClosedLoop.fmu", "StewartStudyLoop.fmu",
            "fmi3/StewartPneumatic.fmu", "fmi3/StewartPneumaticTwoChamber.fmu", "fmi3/StewartController.fmu",
            "fmi3/StewartReference.fmu", "StewartClosedLoop.ssp"}


def _discovered():
    """Every .fmu under dist/ and every .fmu inside a .ssp under dist/ (as 'X.ssp!resources/Y.fmu')."""
    if not DIST.is_dir():
        return []
    found = sorted(str(p.relative_to(DIST)) for p in DIST.rglob("*.fmu"))
    for ssp in sorted(DIST.rglob("*.ssp")):
        with zipfile.ZipFile(ssp) as z:
            found += [f"{ssp.relative_to(DIST)}!{n}" for n in sorted(z.namelist()) if n.endswith(".fmu")]
    return found


FILES = _discovered()


@pytest.fixture
def fmu_file(request, fmu_path, tmp_path):
    """The FMU of the parameter as a file (one inside an SSP extracted to tmp_path)."""
    name = request.param
    if "!" not in name:
        return DIST / name
    ssp, member = name.split("!")
    with zipfile.ZipFile(DIST / ssp) as z:
        out = tmp_path / Path(member).name
        out.write_bytes(z.read(member))
    return out


def test_the_build_wrote_every_expected_file(fmu_path):
    have = {str(p.relative_to(DIST)) for p in DIST.rglob("*") if p.suffix in (".fmu", ".ssp")}
    assert EXPECTED <= have, sorted(EXPECTED - have)
    assert FILES, "dist/ held no FMU when the tests were collected: build first (./run.sh test does)"
    assert any("!" in f for f in FILES)   # the SSP's own FMUs are checked too


@pytest.mark.parametrize("fmu_file", FILES, indirect=True)
def test_fmpy_validator_finds_no_problem(fmu_file):
    assert validate_fmu(str(fmu_file)) == []


@pytest.mark.parametrize("fmu_file", FILES, indirect=True)
def test_fmutool_check_finds_no_error_or_warning(fmu_file):
    exe = Path(sys.executable).parent / "fmutool"
    r = subprocess.run([str(exe), "-input", str(fmu_file), "-check"], capture_output=True, text=True, timeout=300)
    out = r.stdout + r.stderr
    version = read_model_description(str(fmu_file), validate=False).fmiVersion
    assert r.returncode == 0, out
    assert f"compliant with FMI-{version[0]}" in out, out
    assert "No semantic error" in out, out
    levels = {line.split("|", 1)[0].strip() for line in out.splitlines() if "|" in line}
    assert levels <= {"INFO"}, out


# --------------------------------------------------------------------------- one plant interface
# the documented differences of the two-chamber plant (tools/two_chamber_description.py)
ALLOWED = {
    # the default plant's state p_d is an output of the two-chamber one
    **{f"leg[{i}].p_d": {"causality": ("local", "output")} for i in range(1, 7)},
    # the chamber outputs are states there: the states' nominal
    **{f"leg[{i}].{c}": {"nominal": (None, "100000.0")} for i in range(1, 7) for c in ("p_p", "p_n")},
}
ATTRS = ("valueReference", "type", "dimensions", "unit", "causality", "variability", "initial", "start",
         "declaredType", "min", "max", "nominal")


def _attrs(v):
    out = {a: getattr(v, a, None) for a in ATTRS}
    out["dimensions"] = tuple((d.start, d.valueReference) for d in (v.dimensions or []))
    out["declaredType"] = v.declaredType.name if v.declaredType is not None else None
    return out


@pytest.mark.parametrize("standard", ["", "fmi3/"])
def test_both_plants_have_one_interface(fmu_path, two_chamber_fmu, standard):
    one = read_model_description(str(DIST / f"{standard}StewartPneumatic.fmu"))
    two = read_model_description(str(DIST / f"{standard}StewartPneumaticTwoChamber.fmu"))
    assert one.fmiVersion == two.fmiVersion == ("3.0" if standard else "2.0")
    a = {v.name: v for v in one.modelVariables}
    b = {v.name: v for v in two.modelVariables}
    user = lambda vs: {n for n, v in vs.items() if v.causality in ("input", "output", "parameter",  # noqa: E731
                                                                    "calculatedParameter", "structuralParameter")}
    # every variable a user sees in either plant is in both; the only ones of one plant alone are
    # derivatives (der(leg[i].p_d) vs der(leg[i].p_p), der(leg[i].p_n)): locals
    assert user(a) | user(b) <= set(a) & set(b), sorted((user(a) | user(b)) - (set(a) & set(b)))
    alone = (set(a) ^ set(b))
    assert all(re.fullmatch(r"der\(leg\[\d\]\.p_[dpn]\)", n) for n in alone), sorted(alone)
    assert len(user(a)) > (60 if standard else 100)
    for n in sorted((user(a) | user(b)) | set(ALLOWED)):
        got = {k: (x, y) for k, x, y in ((k, _attrs(a[n])[k], _attrs(b[n])[k]) for k in ATTRS) if x != y}
        assert got == ALLOWED.get(n, {}), n
    # FMI 3.0: the inputs are the same arrays (one fold for every plant variant)
    if standard:
        for n in fmi3_description.PLANT_ARRAYS:
            assert len(a[n].dimensions) == len(b[n].dimensions) == 1 and a[n].dimensions[0].start == b[n].dimensions[0].start
    # the states: the two-chamber plant's per leg p_p, p_n, x_pos, x_pos_dot, d, d_dot (36)
    states = lambda md: [d.variable.derivative.name for d in md.derivatives]  # noqa: E731
    assert states(one) == [f"leg[{i}].{q}" for i in range(1, 7) for q in ("p_d", "x_pos", "x_pos_dot", "d", "d_dot")]
    assert states(two) == [f"leg[{i}].{q}" for i in range(1, 7) for q in ("p_p", "p_n", "x_pos", "x_pos_dot", "d", "d_dot")]


def test_every_plant_variant_folds_the_same_arrays():
    """One place for the FMI 3.0 arrays of every plant (tools/fmi3_description.py): both plants'
    modelNames are plant variants, and a model the table does not know is an error, not silently
    'no arrays' (what left the two-chamber plant with scalars u[1]..u[6])."""
    sys.path.insert(0, str(ROOT))
    import build_fmu
    assert {build_fmu.MODEL_IDENTIFIER, build_fmu.TWO_CHAMBER} == set(fmi3_description.PLANT_VARIANTS)
    for v in fmi3_description.PLANT_VARIANTS:
        assert fmi3_description.default_arrays(v) == fmi3_description.PLANT_ARRAYS
    with pytest.raises(fmi3_description.ConversionError, match="PLANT_VARIANTS"):
        fmi3_description.default_arrays("StewartPneumaticThreeChamber")
    with tempfile.TemporaryDirectory() as d:
        md = Path(d) / "md.xml"
        text = (ROOT / "modelDescription" / "modelDescription.xml").read_text()
        md.write_text(text.replace('modelName="StewartPneumatic"', 'modelName="SomethingElse"', 1))
        r = subprocess.run([sys.executable, str(ROOT / "tools" / "fmi3_description.py"), str(md), str(Path(d) / "o.xml")],
                           capture_output=True, text=True)
        assert r.returncode == 1 and "DEFAULT_ARRAYS" in r.stderr, r.stderr
